"""One atomic writer for every file hybridstab writes: a temporary file in the destination's
folder, renamed into place, so a reader (or a crash) never sees a half-written file under the
final name; the file gets the permissions ``open()`` would give (0o666 less the umask).
"""

from __future__ import annotations

import os
import stat
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Iterator

if TYPE_CHECKING:
    import h5py


class ResultExistsError(FileExistsError):
    """The destination exists and overwriting was not asked for."""


def file_mode() -> int:
    """0o666 less the umask: what ``open()`` would give (``mkstemp`` makes files 0600)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


#: what an existing path other than a regular file or a symlink is, by its ``stat`` type
_SPECIAL_KINDS = ((stat.S_ISDIR, "directory"), (stat.S_ISFIFO, "named pipe (FIFO)"),
                  (stat.S_ISCHR, "character device"), (stat.S_ISBLK, "block device"), (stat.S_ISSOCK, "socket"))


def refuse_unreplaceable(path: str | Path) -> None:
    """:class:`ResultExistsError` when ``path``, a file about to be written, exists as anything but
    a regular file or a symlink (a directory, a FIFO, a device, a socket): hybridstab replaces only
    those two, whatever ``--force`` says, and a symlink is replaced itself (its target is never
    followed or touched). Called before the work that produces the file."""
    try:
        mode = os.lstat(path).st_mode
    except OSError:                       # nothing there (or an unreachable folder: the write says why)
        return
    if stat.S_ISREG(mode) or stat.S_ISLNK(mode):
        return
    kind = next((name for test, name in _SPECIAL_KINDS if test(mode)), "special file")
    raise ResultExistsError(f"{path} is a {kind}, not a regular file; hybridstab replaces only regular files "
                            "(and symlinks, never their targets), not even with --force. Remove it, or write "
                            "elsewhere or under another name.")


def refuse_existing(path: str | Path, *, force: bool) -> None:
    """The checks of a file about to be written, before any work: :func:`refuse_unreplaceable`,
    and without ``force`` :class:`ResultExistsError` when ``path`` exists (a dangling symlink
    included)."""
    refuse_unreplaceable(path)
    if not force and os.path.lexists(path):
        raise ResultExistsError(f"{path} already exists; pass --force to overwrite it.")


@contextmanager
def atomic_path(path: str | Path, *, force: bool = True, suffix: str = ".tmp") -> Iterator[Path]:
    """Yield a temporary path next to ``path`` to write; on success it is renamed to ``path``,
    on any exception removed. Before anything is written, :func:`refuse_existing`: an existing
    ``path`` raises :class:`ResultExistsError` without ``force``, and one that is not a regular
    file or a symlink (a directory, FIFO, device) even with it."""
    path = Path(path)
    refuse_existing(path, force=force)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        os.chmod(tmp, file_mode())
        yield tmp
        refuse_unreplaceable(path)        # again: something else may have appeared there meanwhile
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


@contextmanager
def atomic_hdf5(path: str | Path, *, force: bool = True, edit: bool = False) -> Iterator["h5py.File"]:
    """Yield a new HDF5 file to fill (with ``edit``, a copy of the file ``path`` to change), built
    in memory; when the block ends it is closed and its bytes are written to ``path`` through
    :func:`atomic_path` (one ordinary write, then the rename); on any exception nothing is
    written. :func:`refuse_existing` runs first.

    HDF5 never writes to the disk itself: it cannot fail half-way through a file (HDF5 2.0 crashes
    the interpreter when it cannot flush a dataset it is closing, e.g. on a full disk). A failed
    write of the bytes raises an ``OSError`` naming ``path``, the file already closed. The whole
    file is held in memory while it is written.
    """
    import io

    import h5py

    refuse_existing(path, force=force)
    with io.BytesIO(Path(path).read_bytes() if edit else b"") as buffer:
        with h5py.File(buffer, "r+" if edit else "w") as f:
            yield f
        with atomic_path(path, force=force) as tmp, buffer.getbuffer() as data:
            _write_bytes(tmp, data, shown=path)


def _write_bytes(tmp: Path, data, *, shown: str | Path) -> None:
    """Write ``data`` to the temporary ``tmp``; a failure (a full disk) is an ``OSError`` naming
    ``shown``, the file it stands for."""
    try:
        with open(tmp, "wb") as fh:
            fh.write(data)
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror or str(exc), str(shown)) from exc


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
