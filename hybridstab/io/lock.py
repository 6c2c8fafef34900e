"""The lock a run holds on its output for its whole life, so that no other process (not even one
with ``--force``) removes or rewrites a live run's partial file; ``verify`` holds it too while it
reads a result and stores its report into it (:func:`hybridstab.workflows.verify.verify_file`).

The lock is ``flock(LOCK_EX | LOCK_NB)`` on ``DIR/<name>.h5.lock``, which holds the owner's pid.
An attempt while another process holds it fails at once with :class:`RunLockedError` naming that
pid. The kernel drops the lock when its holder dies (kill -9 included), so a crashed run never
leaves a stale lock. The file is removed when the run ends; a process that opened it just before
that would lock a deleted inode, so after locking the path is checked to still name the locked
file, and the attempt is repeated if not.
"""

from __future__ import annotations

import errno
import fcntl
import os
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from ..errors import RunLockedError
from .atomic import refuse_unreplaceable

LOCK_SUFFIX = ".lock"


def lock_path(output: str | Path) -> Path:
    """``DIR/<name>.h5`` -> ``DIR/<name>.h5.lock``."""
    output = Path(output)
    return output.with_name(output.name + LOCK_SUFFIX)


def _holder(path: Path) -> str:
    try:
        text = path.read_text().strip()
    except OSError:
        return "unknown"
    return text if text.isdigit() else "unknown"


@contextmanager
def run_lock(output: str | Path) -> Iterator[Path]:
    """Hold the lock of ``output`` (see the module doc) for the ``with`` block."""
    path = lock_path(output)
    refuse_unreplaceable(path)            # a FIFO or device there is neither locked nor removed
    path.parent.mkdir(parents=True, exist_ok=True)
    for _ in range(100):
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(fd)
            if exc.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise
            raise RunLockedError(
                f"{Path(output)} is in use by another live hybridstab run or verify (pid {_holder(path)}, lock "
                f"{path}); its files are left alone, even with --force. Wait for it to end or stop it, then "
                "try again.") from None
        try:
            same = os.fstat(fd).st_ino == os.stat(path).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)                      # locked a file its previous holder had just removed
    else:
        raise RunLockedError(f"{path}: could not take the run lock (the lock file keeps being replaced).")
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        yield path
    finally:
        try:
            path.unlink(missing_ok=True)
        finally:
            os.close(fd)


def remove_stale_temporaries(*paths: str | Path) -> list[Path]:
    """Remove the temporaries an interrupted atomic write of ``paths`` left (``.<name>.*.tmp`` in
    their folder, see :func:`hybridstab.io.atomic.atomic_path`); call it only under the run lock,
    which no other writer of these names can hold at the same time."""
    removed = []
    for p in map(Path, paths):
        if not p.parent.is_dir():
            continue
        for tmp in p.parent.glob(f".{p.name}.*.tmp"):
            tmp.unlink(missing_ok=True)
            removed.append(tmp)
    return removed
