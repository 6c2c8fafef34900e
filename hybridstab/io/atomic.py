"""One atomic writer for every file hybridstab writes: a temporary file in the destination's
folder, renamed into place, so a reader (or a crash) never sees a half-written file under the
final name; the file gets the permissions ``open()`` would give (0o666 less the umask).
"""

from __future__ import annotations

import errno
import os
import stat
import tempfile
from abc import ABC, abstractmethod
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Iterator

import numpy as np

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
    """Yield a new HDF5 file to fill (with ``edit``, a copy of the file ``path`` to change), written
    to the temporary file of :func:`atomic_path` through a :class:`_DiskImage`; when the block
    ends it is closed and renamed to ``path``; on any exception the temporary is removed and
    nothing is written under ``path``. :func:`refuse_existing` runs first.

    HDF5 never writes to the disk itself and never sees a write fail: it writes through the image,
    which keeps in memory whatever the disk refuses (HDF5 2.0 crashes the interpreter when it
    cannot flush a dataset it is closing, e.g. on a full disk). Once HDF5 has closed the file, a
    refused write raises an ``OSError`` naming ``path``. So the file takes the memory of HDF5's
    chunk cache while it is written, whatever its size, unless the disk fills.
    """
    import shutil

    import h5py

    refuse_existing(path, force=force)
    with atomic_path(path, force=force) as tmp:
        try:
            if edit:
                shutil.copyfile(path, tmp)
            fh = open(tmp, "r+b" if edit else "w+b", buffering=0)
        except OSError as exc:
            raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from exc
        with fh:
            image = _DiskImage(fh)
            with h5py.File(image, "r+" if edit else "w") as f:
                yield f
            image.raise_refused(shown=path)


class _FileImage(ABC):
    """What HDF5's file-object driver calls, over an image of ``size`` bytes whose reads
    :meth:`_fill` provides: a position, ``seek``, ``tell``, ``read`` and ``readinto``."""

    def __init__(self, size: int = 0):
        self.position = 0
        self.size = size

    def seek(self, offset: int, whence: int = os.SEEK_SET) -> int:
        self.position = offset + (self.position if whence == os.SEEK_CUR else self.size if whence == os.SEEK_END else 0)
        return self.position

    def tell(self) -> int:
        return self.position

    def readinto(self, buffer) -> int:
        view = memoryview(buffer).cast("B")
        start, end = self.position, min(self.position + len(view), self.size)
        if end <= start:
            return 0
        self._fill(view[:end - start], start)
        self.position = end
        return end - start

    def read(self, size: int = -1) -> bytes:
        out = bytearray(max(0, (self.size - self.position) if size < 0 else size))
        return bytes(out[:self.readinto(out)])

    @abstractmethod
    def _fill(self, view: memoryview, start: int) -> None:
        """Put the image's bytes from ``start`` into ``view``."""


def _lay_runs(view: memoryview, start: int, runs: list[tuple[int, bytes]]) -> None:
    """Copy into ``view`` (the image's bytes from ``start``) the parts of the byte runs
    ``(offset, bytes)`` it covers, later runs over earlier ones."""
    end = start + len(view)
    for offset, data in runs:
        lo, hi = max(start, offset), min(end, offset + len(data))
        if lo < hi:
            view[lo - start:hi - start] = data[lo - offset:hi - offset]


class _MetadataImage(_FileImage):
    """A file object holding an HDF5 file's image in memory as the byte runs written to it (reads
    see zeros between them): for a file whose large datasets are allocated but not written, the
    image is its metadata, a few kilobytes, whatever the size of the file."""

    def __init__(self):
        super().__init__()
        self.runs: list[tuple[int, bytes]] = []          # (offset, bytes), later runs over earlier ones

    def write(self, data) -> int:
        data = bytes(data)
        self.runs.append((self.position, data))
        self.position += len(data)
        self.size = max(self.size, self.position)
        return len(data)

    def _fill(self, view: memoryview, start: int) -> None:
        view[:] = bytes(len(view))
        _lay_runs(view, start, self.runs)

    def truncate(self, size: int | None = None) -> int:
        self.size = self.position if size is None else size
        self.runs = [(o, d[:max(0, self.size - o)]) for o, d in self.runs if o < self.size]
        return self.size

    def flush(self) -> None:
        """Nothing to flush: the runs are the image."""


class _DiskImage(_FileImage):
    """A file object for HDF5 over the unbuffered file ``fh``: reads and writes go to the disk
    until the disk refuses a write (a full disk); from then on every write is kept in memory
    instead (byte runs laid over the disk's bytes), so HDF5 never sees an error and reads back
    what it wrote. :meth:`raise_refused` raises the first refusal, after HDF5 has closed the file."""

    def __init__(self, fh):
        super().__init__(os.fstat(fh.fileno()).st_size)
        self.fh = fh
        self.refused: OSError | None = None
        self.kept = _MetadataImage()

    def write(self, data) -> int:
        view = memoryview(data).cast("B")
        if self.refused is None:
            try:
                self.fh.seek(self.position)
                done = 0
                while done < len(view):
                    written = self.fh.write(view[done:])
                    if not written:
                        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
                    done += written
            except OSError as exc:
                self.refused = exc
        if self.refused is not None:
            self.kept.seek(self.position)
            self.kept.write(view)
        self.position += len(view)
        self.size = max(self.size, self.position)
        return len(view)

    def _fill(self, view: memoryview, start: int) -> None:
        self.fh.seek(start)
        got = 0
        while got < len(view):
            n = self.fh.readinto(view[got:])
            if not n:
                break
            got += n
        view[got:] = bytes(len(view) - got)                  # beyond what the disk holds: zeros
        _lay_runs(view, start, self.kept.runs)

    def truncate(self, size: int | None = None) -> int:
        self.size = self.position if size is None else size
        self.kept.truncate(self.size)
        if self.refused is None:
            try:
                self.fh.truncate(self.size)
            except OSError as exc:
                self.refused = exc
        return self.size

    def flush(self) -> None:
        """Nothing to flush: ``fh`` is unbuffered."""

    def raise_refused(self, *, shown: str | Path) -> None:
        """The disk's first refusal as an ``OSError`` naming ``shown``, the file it stands for."""
        if self.refused is not None:
            exc = self.refused
            raise OSError(exc.errno, exc.strerror or str(exc), str(shown)) from exc


@contextmanager
def atomic_hdf5_allocated(path: str | Path, fill, *, force: bool = True) -> Iterator["h5py.File"]:
    """As :func:`atomic_hdf5`, for a file whose large datasets are created allocated but unwritten
    (:func:`allocated_dataset`): only the metadata is built in memory; when the block ends the file
    is closed, the metadata written to the temporary file, and ``fill(put)`` writes the datasets'
    values there, ``put(offset, array)`` writing an array's raw bytes at a file offset (a
    dataset's ``id.get_offset()`` plus the bytes of the elements before), in blocks as small as
    the caller makes them. Then the rename. So the memory a file takes to write stays that of a
    block, whatever its size; HDF5 never writes to the disk itself."""
    import h5py

    refuse_existing(path, force=force)
    image = _MetadataImage()
    with h5py.File(image, "w") as f:
        yield f
    with atomic_path(path, force=force) as tmp:
        try:
            with open(tmp, "wb") as fh:
                for offset, data in image.runs:
                    fh.seek(offset)
                    fh.write(data)
                fh.truncate(image.size)

                def put(offset: int, array) -> None:
                    fh.seek(offset)
                    fh.write(memoryview(np.ascontiguousarray(array)).cast("B"))

                fill(put)
        except OSError as exc:
            raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from exc


def allocated_dataset(group: "h5py.Group", name: str, shape: tuple[int, ...], dtype) -> "h5py.Dataset":
    """A contiguous dataset whose storage is allocated at creation and left unwritten (its values
    are written by the ``fill`` of :func:`atomic_hdf5_allocated`)."""
    import h5py

    dcpl = h5py.h5p.create(h5py.h5p.DATASET_CREATE)
    dcpl.set_alloc_time(h5py.h5d.ALLOC_TIME_EARLY)
    return group.create_dataset(name, shape=shape, dtype=dtype, dcpl=dcpl, fill_time="never")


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
