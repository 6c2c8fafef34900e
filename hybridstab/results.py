"""HDF5 result files (layout in README.md, "Results (HDF5)"), written atomically.

    /basin/outcome            int8, grid shape (axis order as in the config); attr names
    /basin/time_to_capture    float64, NaN where not captured
    /basin/final_state        float64, grid shape + (n_states,); attr state_names
    /basin/final_mode         int32 (barrier patch index, K = linear patch, -1 open loop)
    /basin/switches           int32, number of mode changes
    /basin/steps              int64, RK4 steps taken
    /basin/target             int8, index of the capturing target (-1 none); attr names
    /axes/<name>              float64 1-D per swept axis, attached as dimension scales
    /controller/gains, /controller/normal   resolved values actually run (when present)
    /  attrs: config, config_sha256, hybridstab_version, created, wall_seconds, summary, ...

A file is written to a temporary name in the destination folder and renamed into place, so a
crash never leaves a half-written result under the final name.

``hybridstab run`` first computes into a *partial* result ``<name>.h5.partial`` (flat per-point
datasets and a ``/progress/done`` mask, written tile by tile; see "partial results" below and
:mod:`hybridstab.resume`) and then writes the finished file with :func:`write_result`.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from . import __version__
from .config import ConfigError
from .kernel import OUTCOME_NAMES
from .points import POINT_FIELDS, PointResults
from .survey import SurveyResult


class ResultExistsError(FileExistsError):
    """The destination exists and overwriting was not asked for."""


def _atomic_target(path: Path, force: bool) -> Path:
    if path.exists() and not force:
        raise ResultExistsError(f"{path} already exists; pass --force to overwrite it.")
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    os.chmod(tmp, _file_mode())
    return Path(tmp)


def _file_mode() -> int:
    """0o666 less the umask: what ``open()`` would give (``mkstemp`` makes files 0600)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file in the same folder and a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)
        os.chmod(tmp, _file_mode())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_result(path: str | Path, result: SurveyResult, *, force: bool = False,
                 extra_summary: dict | None = None) -> Path:
    """Write ``result`` to ``path`` (temporary file, then rename). Refuses to overwrite unless ``force``."""
    path = Path(path)
    tmp = _atomic_target(path, force)
    summary = result.summary() | (extra_summary or {})
    try:
        with h5py.File(tmp, "w") as f:
            basin = f.create_group("basin")
            point_sets = []
            for fld, array in result.points.items():
                compression = "gzip" if fld.name == "outcome" else None
                ds = basin.create_dataset(fld.name, data=array.astype(fld.dtype), compression=compression)
                ds.attrs["long_name"] = fld.long_name
                point_sets.append(ds)
            basin["outcome"].attrs["names"] = list(OUTCOME_NAMES)
            basin["outcome"].attrs["codes"] = np.arange(len(OUTCOME_NAMES), dtype=np.int8)
            basin["time_to_capture"].attrs["units"] = "time units of the plant (g = 1 for the pendulum)"
            basin["final_state"].attrs["state_names"] = list(result.state_names)
            basin["target"].attrs["names"] = list(result.target_names)
            if result.targets is not None:
                basin["target"].attrs["states"] = np.asarray(result.targets, dtype=np.float64)
            axes = f.create_group("axes")
            for i, (name, values) in enumerate(zip(result.grid.names, result.grid.values)):
                ds_ax = axes.create_dataset(name, data=np.asarray(values, dtype=np.float64))
                ds_ax.make_scale(name)
                ds_ax.attrs["units"] = result.grid.units[i]
                if result.grid.axis_index[i] < 0:
                    ds_ax.attrs["along"] = result.grid.directions[i]
                    ds_ax.attrs["along_state_names"] = list(result.state_names)
                for ds in point_sets:
                    ds.dims[i].attach_scale(ds_ax)
                    ds.dims[i].label = name
            ctrl = f.create_group("controller")
            if result.gains is not None:
                ctrl.create_dataset("gains", data=result.gains)
            if result.normal is not None:
                ctrl.create_dataset("normal", data=result.normal)
            f.attrs["config"] = result.config_yaml
            f.attrs["config_sha256"] = result.config_sha256
            f.attrs["hybridstab_version"] = __version__
            f.attrs["created"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
            f.attrs["wall_seconds"] = float(result.wall_seconds)
            f.attrs["summary"] = json.dumps(summary)
            f.attrs["name"] = result.name
            f.attrs["state_names"] = list(result.state_names)
            f.attrs["state_units"] = list(result.state_units)
            f.attrs["target"] = np.asarray(result.target, dtype=np.float64)
            f.attrs["threads"] = int(result.threads)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


@dataclass(frozen=True)
class StoredResult:
    """What ``show`` and later tools read back from a result file."""

    path: Path
    summary: dict
    config_yaml: str
    config_sha256: str
    version: str
    created: str
    axes: dict[str, np.ndarray]
    outcome: np.ndarray
    time_to_capture: np.ndarray
    attrs: dict


def read_result(path: str | Path) -> StoredResult:
    """Read a result file written by :func:`write_result` (OSError / KeyError if it is not one)."""
    path = Path(path)
    with h5py.File(path, "r") as f:
        labels = [d.label for d in f["basin/outcome"].dims]
        axes = {name: f["axes"][name][()] for name in labels}
        return StoredResult(
            path=path,
            summary=json.loads(f.attrs["summary"]),
            config_yaml=str(f.attrs["config"]),
            config_sha256=str(f.attrs["config_sha256"]),
            version=str(f.attrs["hybridstab_version"]),
            created=str(f.attrs["created"]),
            axes=axes,
            outcome=f["basin/outcome"][()],
            time_to_capture=f["basin/time_to_capture"][()],
            attrs={k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in f.attrs.items()},
        )


# ----------------------------------------------------------------------------- partial results
#
# ``hybridstab run`` writes its result incrementally to ``DIR/<name>.h5.partial`` so that a run
# stopped at any moment (Ctrl-C, SIGTERM, kill -9, power aside) can be resumed. Robustness rests
# on one invariant: **after the file is set up, its HDF5 metadata is never modified again**.
#
# * The partial file is built complete (every dataset, attribute and group) under a temporary
#   name, closed, and renamed into place: under its own name it is always a well-formed file.
# * Every dataset is contiguous (no chunking, no compression, no resizable shapes) and is
#   written in full with fill values at creation, so its storage is allocated up front. Writing a
#   tile later is a plain in-place write of raw bytes at fixed file offsets; no object header, B-tree,
#   heap or free-space record changes (tests/test_resume.py checks this byte for byte; the only
#   other byte HDF5 touches is the superblock's "open for writing" flag, which the library ignores
#   for this superblock version when the file is opened again).
# * Per-point arrays are stored flat (C order over the grid), so a tile of consecutive points is
#   one contiguous byte range per dataset.
# * ``/progress/done`` (uint8 per point) says which points hold final values. A tile's data are
#   written and flushed first; only then are its done flags set and flushed. A kill at any moment
#   leaves some prefix of this order on disk: data without flags (recomputed on resume) or flags
#   over data already on disk, never a flag over missing data. Flags of different points are
#   independent bytes, so even a torn flag write is consistent.
#
# The finished result is not made by editing the partial file: it is read back and written fresh
# by :func:`write_result` (temporary name + rename) in the contract layout, and the partial file
# is deleted afterwards. A kill during that step leaves the partial file intact (all done), and
# resuming just writes the result again.

PARTIAL_SUFFIX = ".partial"
PARTIAL_FORMAT = "hybridstab-partial/1"


class PartialResultError(ConfigError):
    """A partial result that cannot be used as asked (other config, other version, unreadable, busy)."""


def partial_path(path: str | Path) -> Path:
    """``DIR/<name>.h5`` -> ``DIR/<name>.h5.partial``."""
    path = Path(path)
    return path.with_name(path.name + PARTIAL_SUFFIX)


def is_partial_file(path: str | Path) -> bool:
    """Whether ``path`` is a hybridstab partial result (False for other or unreadable files)."""
    try:
        with h5py.File(path, "r", locking=False) as f:
            return str(f.attrs.get("format", "")) == PARTIAL_FORMAT
    except (OSError, KeyError):
        return False


def _open_h5(path: Path, mode: str, *, locking: bool = True) -> h5py.File:
    try:
        return h5py.File(path, mode, locking=locking)
    except BlockingIOError:
        raise PartialResultError(
            f"{path} is locked by another process (is a hybridstab run on it still going?). Wait for "
            "it to end or stop it, then try again.") from None
    except OSError as exc:
        raise PartialResultError(
            f"{path}: cannot read this partial result ({exc}). Pass --force to discard it and "
            "start over.") from None


class PartialFile:
    """An open partial result: flat per-point datasets, written tile by tile, and the done mask."""

    def __init__(self, path: Path, f: h5py.File):
        self.path = path
        self.f = f
        self.n_points = int(f.attrs["n_points"])
        self.config_sha256 = str(f.attrs["config_sha256"])
        self.version = str(f.attrs["hybridstab_version"])
        self.done = f["progress/done"][()].astype(bool)
        self.compute_seconds = float(f["progress/compute_seconds"][0])

    # -- creation / opening

    @classmethod
    def create(cls, path: str | Path, *, name: str, config_yaml: str, config_sha256: str,
               grid_shape: tuple[int, ...], axes: dict[str, np.ndarray], state_names, state_units,
               target, gains=None, normal=None, tile_size: int) -> "PartialFile":
        """Set up ``path`` (replacing any file there) with every dataset allocated, and open it."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        n = int(np.prod(grid_shape))
        dim = len(state_names)
        tmp = _atomic_target(path, force=True)
        try:
            with h5py.File(tmp, "w") as f:
                # data= makes HDF5 allocate and write each (contiguous) dataset now
                basin = f.create_group("basin")
                for fld, array in PointResults.empty(n, dim).items():
                    basin.create_dataset(fld.name, data=array)
                basin["outcome"].attrs["names"] = list(OUTCOME_NAMES)
                prog = f.create_group("progress")
                prog.create_dataset("done", data=np.zeros(n, dtype=np.uint8))
                prog.create_dataset("compute_seconds", data=np.zeros(1))
                ax = f.create_group("axes")
                for axis, values in axes.items():
                    ax.create_dataset(axis, data=np.asarray(values, dtype=np.float64))
                ctrl = f.create_group("controller")
                if gains is not None:
                    ctrl.create_dataset("gains", data=np.asarray(gains, dtype=np.float64))
                if normal is not None:
                    ctrl.create_dataset("normal", data=np.asarray(normal, dtype=np.float64))
                f.attrs["format"] = PARTIAL_FORMAT
                f.attrs["partial"] = True
                f.attrs["name"] = name
                f.attrs["config"] = config_yaml
                f.attrs["config_sha256"] = config_sha256
                f.attrs["hybridstab_version"] = __version__
                f.attrs["created"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
                f.attrs["n_points"] = n
                f.attrs["grid_shape"] = np.asarray(grid_shape, dtype=np.int64)
                f.attrs["axis_names"] = list(axes)
                f.attrs["tile_size"] = int(tile_size)
                f.attrs["state_names"] = list(state_names)
                f.attrs["state_units"] = list(state_units)
                f.attrs["target"] = np.asarray(target, dtype=np.float64)
            os.replace(tmp, path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        return cls.open(path)

    @classmethod
    def open(cls, path: str | Path) -> "PartialFile":
        """Open an existing partial result for writing (PartialResultError if unusable or busy)."""
        path = Path(path)
        f = _open_h5(path, "r+")
        try:
            if str(f.attrs.get("format", "")) != PARTIAL_FORMAT:
                raise PartialResultError(f"{path} is not a hybridstab partial result. Remove it or pass "
                                         "--force to replace it.")
            pf = cls(path, f)
            for field in POINT_FIELDS:
                if field.name not in f["basin"] or f["basin"][field.name].shape[0] != pf.n_points:
                    raise PartialResultError(f"{path}: dataset basin/{field.name} does not have "
                                             f"{pf.n_points} points. Pass --force to start over.")
            return pf
        except BaseException:
            f.close()
            raise

    # -- writing

    def write_tile(self, start: int, stop: int, r, compute_seconds: float) -> None:
        """Store the kernel results ``r`` of points ``start:stop``, then mark them done (see above)."""
        basin = self.f["basin"]
        for fld, array in r.items():
            basin[fld.name][start:stop] = array
        self.f.flush()                       # the data are on disk (in the OS) before ...
        self.f["progress/done"][start:stop] = 1
        self.f["progress/compute_seconds"][0] = compute_seconds
        self.f.flush()                       # ... the flags that vouch for them
        self.done[start:stop] = True
        self.compute_seconds = compute_seconds

    def read_points(self) -> dict[str, np.ndarray]:
        """The flat per-point arrays (``outcome``, ``time_to_capture``, ...) as stored."""
        return {field.name: self.f["basin"][field.name][()] for field in POINT_FIELDS}

    @property
    def done_points(self) -> int:
        return int(self.done.sum())

    def close(self) -> None:
        if self.f:
            self.f.close()


def read_partial_info(path: str | Path) -> dict:
    """What ``show`` says about a partial result: progress and the counts of the points done.

    Opens the file read-only without HDF5 file locking, so it works while a run is writing it
    (the file's metadata does not change during a run; the counts may lag by a tile).
    """
    path = Path(path)
    f = _open_h5(path, "r", locking=False)
    with f:
        if str(f.attrs.get("format", "")) != PARTIAL_FORMAT:
            raise PartialResultError(f"{path} is not a hybridstab partial result.")
        done = f["progress/done"][()].astype(bool)
        outcome = f["basin/outcome"][()]
        names = [str(a) for a in f.attrs["axis_names"]]
        counts = np.bincount(outcome[done].astype(np.int64), minlength=len(OUTCOME_NAMES))
        n = int(f.attrs["n_points"])
        return {
            "name": str(f.attrs["name"]),
            "partial": True,
            "n_points": n,
            "done_points": int(done.sum()),
            "done_fraction": float(done.sum()) / n if n else 1.0,
            "grid_shape": [int(k) for k in f.attrs["grid_shape"]],
            "axes": {a: [float(f["axes"][a][0]), float(f["axes"][a][-1]), int(f["axes"][a].shape[0])]
                     for a in names},
            "counts_so_far": {nm: int(counts[i]) for i, nm in enumerate(OUTCOME_NAMES)},
            "compute_seconds": float(f["progress/compute_seconds"][0]),
            "config_sha256": str(f.attrs["config_sha256"]),
            "hybridstab_version": str(f.attrs["hybridstab_version"]),
            "created": str(f.attrs["created"]),
            "tile_size": int(f.attrs["tile_size"]),
        }


def read_stored_identity(path: str | Path) -> tuple[str, str] | None:
    """``(config_sha256, hybridstab_version)`` of a finished result, or None if it is not one."""
    try:
        with h5py.File(path, "r") as f:
            if "summary" not in f.attrs or "basin" not in f:
                return None
            return str(f.attrs["config_sha256"]), str(f.attrs["hybridstab_version"])
    except (OSError, KeyError):
        return None
