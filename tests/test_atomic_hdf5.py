"""The atomic HDF5 writer streams the file to its temporary on disk (the file is never held in
memory whole), and a write the disk refuses is kept in memory so HDF5 reads back what it wrote,
then raised, naming the destination, once HDF5 has closed the file."""

from __future__ import annotations

import errno
import io
from pathlib import Path

import h5py
import numpy as np
import pytest

from hybridstab.io.atomic import _DiskImage, atomic_hdf5


def _temporaries(folder: Path) -> list[Path]:
    return sorted(folder.glob(".*.tmp"))


def test_the_file_is_written_to_its_temporary_while_it_is_built(tmp_path):
    out = tmp_path / "r.h5"
    values = np.random.default_rng(0).random(1 << 20)          # 8 MiB that do not compress
    with atomic_hdf5(out) as f:
        f.create_dataset("x", data=values, chunks=(1 << 16,), compression="gzip", shuffle=True)
        f.flush()
        (tmp,) = _temporaries(tmp_path)
        assert tmp.stat().st_size >= values.nbytes * 0.8            # on the disk already
        assert not out.exists()
    assert not _temporaries(tmp_path)
    with h5py.File(out, "r") as f:
        np.testing.assert_array_equal(f["x"][...], values)


def test_an_edit_copies_the_file_and_replaces_it_only_at_the_end(tmp_path):
    out = tmp_path / "r.h5"
    with atomic_hdf5(out) as f:
        f["a"] = np.arange(5)
    before = out.read_bytes()
    with pytest.raises(RuntimeError):
        with atomic_hdf5(out, edit=True) as f:
            f["b"] = np.arange(3)
            raise RuntimeError("stop")
    assert out.read_bytes() == before and not _temporaries(tmp_path)
    with atomic_hdf5(out, edit=True) as f:
        f["b"] = np.arange(3)
    with h5py.File(out, "r") as f:
        assert sorted(f) == ["a", "b"]
        np.testing.assert_array_equal(f["a"][...], np.arange(5))


class _SmallDisk(io.FileIO):
    """An unbuffered file on a disk that takes ``free`` more bytes."""

    def __init__(self, path, free: int):
        super().__init__(path, "w+")
        self.free = free

    def write(self, data):
        data = memoryview(data).cast("B")
        if len(data) > self.free:
            n, self.free = self.free, 0
            super().write(data[:n])                           # what fitted, as a real disk writes it
            raise OSError(errno.ENOSPC, "No space left on device")
        self.free -= len(data)
        return super().write(data)


def test_a_refused_write_is_kept_so_reads_see_it_and_is_raised_after(tmp_path):
    rng = np.random.default_rng(1)
    with _SmallDisk(tmp_path / "t", free=3000) as fh:
        image = _DiskImage(fh)
        written = {}
        for offset in (0, 2000, 2500, 9000, 100):              # the third and later ones are refused
            data = rng.integers(0, 256, 1000, dtype=np.uint8).tobytes()
            image.seek(offset)
            assert image.write(data) == len(data)
            written[offset] = data
        expected = bytearray(10000)
        for offset, data in written.items():                   # later writes over earlier ones
            expected[offset:offset + len(data)] = data
        image.seek(0)
        assert image.read() == bytes(expected)
        assert image.refused is not None and image.refused.errno == errno.ENOSPC
        with pytest.raises(OSError, match="No space left") as caught:
            image.raise_refused(shown=tmp_path / "r.h5")
        assert caught.value.filename == str(tmp_path / "r.h5")


def test_hdf5_closes_cleanly_over_a_full_disk_and_nothing_is_published(tmp_path, monkeypatch):

    import hybridstab.io.atomic as atomic

    monkeypatch.setattr(atomic, "open", lambda path, mode, buffering=-1: _SmallDisk(path, free=50000),
                        raising=False)
    out = tmp_path / "r.h5"
    with pytest.raises(OSError, match="No space left") as caught:
        with atomic_hdf5(out) as f:
            f.create_dataset("x", data=np.random.default_rng(2).random(100000), chunks=(4096,),
                             compression="gzip")
    assert caught.value.filename == str(out)
    assert not out.exists() and not _temporaries(tmp_path)
