"""One atomic writer for every file hybridstab writes: a temporary file in the destination's
folder, renamed into place, so a reader (or a crash) never sees a half-written file under the
final name; the file gets the permissions ``open()`` would give (0o666 less the umask).
"""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator


class ResultExistsError(FileExistsError):
    """The destination exists and overwriting was not asked for."""


def file_mode() -> int:
    """0o666 less the umask: what ``open()`` would give (``mkstemp`` makes files 0600)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def refuse_directory(path: str | Path) -> None:
    """:class:`ResultExistsError` when ``path``, a file about to be written, is a directory (a
    rename onto it would fail, and only after the work that produced the file)."""
    if Path(path).is_dir():
        raise ResultExistsError(f"{path} is a directory, not a file hybridstab can replace (not even with "
                                "--force); remove it, or write elsewhere (--out) or under another name.")


@contextmanager
def atomic_path(path: str | Path, *, force: bool = True, suffix: str = ".tmp") -> Iterator[Path]:
    """Yield a temporary path next to ``path`` to write; on success it is renamed to ``path``,
    on any exception removed. With ``force=False`` an existing ``path`` raises
    :class:`ResultExistsError` before anything is written."""
    path = Path(path)
    refuse_directory(path)
    if not force and path.exists():
        raise ResultExistsError(f"{path} already exists; pass --force to overwrite it.")
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        os.chmod(tmp, file_mode())
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | Path, text: str, *, fsync: bool = False) -> Path:
    """Write ``text`` (UTF-8, newlines as given) to ``path`` atomically; ``fsync`` also forces
    the data to disk before the rename (for files other processes may read at once)."""
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)
            if fsync:
                fh.flush()
                os.fsync(fh.fileno())
    return Path(path)
