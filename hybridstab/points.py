"""The per-point record of a survey: one definition for the kernel wrapper, surveys, result and
partial files.

Every initial condition ends with one value of each field below. The kernel writes them
(:func:`hybridstab.kernel.run_batch`), surveys collect them tile by tile, the partial file stores
them flat and the result file shaped like the grid, all from :data:`POINT_FIELDS`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, fields

import numpy as np

from .orbits import OrbitSummary
from .outcomes import OUTCOME_NAMES


@dataclass(frozen=True)
class PointField:
    """One per-point quantity: its name, storage type, the value of a point not yet computed,
    whether it has one value per state coordinate, and its description."""

    name: str
    dtype: type
    fill: float
    per_state: bool
    long_name: str


POINT_FIELDS: tuple[PointField, ...] = (
    PointField("outcome", np.int8, -1, False, f"outcome code ({', '.join(OUTCOME_NAMES)})"),
    PointField("time_to_capture", np.float64, np.nan, False, "time to capture (NaN unless captured)"),
    PointField("final_state", np.float64, np.nan, True, "state when the trajectory ended"),
    PointField("final_mode", np.int32, -1, False,
               "automaton mode at the end (barrier patch index, K = linear patch, -1 open loop)"),
    PointField("switches", np.int32, 0, False, "number of mode changes"),
    PointField("steps", np.int64, 0, False, "RK4 steps taken"),
    PointField("target", np.int8, -1, False, "index of the capturing target (-1 none)"),
)
FIELD_NAMES: tuple[str, ...] = tuple(f.name for f in POINT_FIELDS)
#: the fields of :class:`~hybridstab.orbits.OrbitSummary`, in its order
ORBIT_KEYS: tuple[str, ...] = tuple(f.name for f in fields(OrbitSummary))
#: points read, converted or written at a time where per-point data are streamed (a block of a
#: field is a few MB: 2 MiB of float64, 8 MiB of a four-state final state)
BLOCK_POINTS = 1 << 18
FIELDS_BY_NAME = {f.name: f for f in POINT_FIELDS}


def block_spans(n_points: int, block: int = BLOCK_POINTS):
    """(start, stop) of consecutive blocks of at most ``block`` of ``n_points`` points."""
    return ((start, min(n_points, start + block)) for start in range(0, n_points, block))


class PointBlocks(ABC):
    """Flat blocks of per-point results, whatever holds them (arrays in memory, or a file read on
    demand): ``block(name, start, stop)`` is the field ``name`` of the flat points ``start:stop``
    (C order over a grid; ``final_state`` (m, n_states)), ``orbit_block(key, start, stop)`` the
    orbit summaries' field ``key`` alike."""

    size: int

    @abstractmethod
    def block(self, name: str, start: int, stop: int) -> np.ndarray:
        """The field ``name`` of the flat points ``start:stop``."""

    @abstractmethod
    def orbit_block(self, key: str, start: int, stop: int) -> np.ndarray:
        """The orbit summaries' field ``key`` of the flat points ``start:stop``."""

    def blocks(self, name: str, block: int = BLOCK_POINTS):
        """The field ``name`` of every point, flat, block by block (:func:`block_spans`), nothing
        read kept for later (:meth:`peek`)."""
        return (self.peek(name, start, stop) for start, stop in block_spans(self.size, block))

    def peek(self, name: str, start: int, stop: int) -> np.ndarray:
        """The field ``name`` of the flat points ``start:stop``, as :meth:`block` gives it, without
        keeping anything read for later."""
        return self.block(name, start, stop)

    def selected(self, name: str, shape: tuple[int, ...], selection) -> np.ndarray:
        """The field ``name`` (one value a point) at the points ``np.ix_(*selection)`` of the grid
        of ``shape`` (``selection``: increasing indices along each axis), shaped by the selection.
        The points are read in slabs of whole rows along the first axis (about
        :data:`BLOCK_POINTS` points, at least one row, each; :meth:`peek`), and a slab holding
        none of the selected rows is not read."""
        rows, rest = np.asarray(selection[0], dtype=np.int64), tuple(selection[1:])
        row_points = int(np.prod(shape[1:], dtype=np.int64))
        slab = max(1, BLOCK_POINTS // max(1, row_points))
        parts = []
        for r0 in range(0, shape[0], slab):
            r1 = min(shape[0], r0 + slab)
            mine = rows[(rows >= r0) & (rows < r1)]
            if mine.size:
                values = self.peek(name, r0 * row_points, r1 * row_points).reshape((r1 - r0,) + tuple(shape[1:]))
                parts.append(values[np.ix_(mine - r0, *rest)])
        return np.concatenate(parts)


@dataclass
class PointResults(PointBlocks):
    """Per-point results of ``N`` points (flat, C order over a grid) or shaped like a grid:
    one array per :data:`POINT_FIELDS` entry (``final_state`` has a trailing state axis), and,
    when the survey looks for attractors (``classify.attractors``), each point's orbit summary
    (``orbits``, :class:`hybridstab.orbits.OrbitSummary`, flat or shaped alike; None otherwise)."""

    outcome: np.ndarray
    time_to_capture: np.ndarray
    final_state: np.ndarray
    final_mode: np.ndarray
    switches: np.ndarray
    steps: np.ndarray
    target: np.ndarray
    orbits: OrbitSummary | None = None

    @classmethod
    def empty(cls, n_points: int, n_states: int, *, filled: bool = True, orbits: bool = False) -> "PointResults":
        """Arrays for ``n_points`` points, holding each field's fill value (or uninitialized),
        with empty orbit summaries when ``orbits``."""
        make = np.full if filled else (lambda shape, fill, dtype: np.empty(shape, dtype=dtype))
        return cls(**{f.name: make((n_points, n_states) if f.per_state else (n_points,), f.fill, dtype=f.dtype)
                      for f in POINT_FIELDS},
                   orbits=OrbitSummary.empty(n_points, n_states) if orbits else None)

    @classmethod
    def from_mapping(cls, arrays) -> "PointResults":
        """From a mapping of field names to arrays (e.g. read from a file); a field missing from
        older files (``target``) is filled with its fill value."""
        n = len(arrays["outcome"])
        out = {}
        for f in POINT_FIELDS:
            if f.name in arrays:
                out[f.name] = np.asarray(arrays[f.name], dtype=f.dtype)
            else:
                out[f.name] = np.full(n, f.fill, dtype=f.dtype)
        return cls(**out)

    def items(self):
        """(field, array) pairs in :data:`POINT_FIELDS` order."""
        return ((f, getattr(self, f.name)) for f in POINT_FIELDS)

    def fill(self, where: "slice | np.ndarray", other: "PointResults") -> None:
        """Copy ``other`` (flat) into the points ``where`` (a slice or an index array), its orbit
        summaries too when these results keep them."""
        for f, array in self.items():
            array[where] = getattr(other, f.name)
        if self.orbits is not None:
            for mine, theirs in zip(self.orbits.arrays(), other.orbits.arrays()):
                mine[where] = theirs

    def taken(self, where: "slice | np.ndarray") -> "PointResults":
        """The points ``where`` (flat), orbit summaries included."""
        orbits = None if self.orbits is None else OrbitSummary(*(a[where] for a in self.orbits.arrays()))
        return PointResults(**{f.name: a[where] for f, a in self.items()}, orbits=orbits)

    def flat(self) -> "PointResults":
        """The same data flat (C order over a grid), orbit summaries included."""
        n = self.size
        def flat_array(a, per_state):
            return a.reshape((n, a.shape[-1]) if per_state else (n,))
        orbits = None if self.orbits is None else OrbitSummary(
            *(flat_array(a, a.ndim > self.outcome.ndim) for a in self.orbits.arrays()))
        return PointResults(**{f.name: flat_array(a, f.per_state) for f, a in self.items()}, orbits=orbits)

    def then(self, other: "PointResults") -> "PointResults":
        """These points (flat) followed by ``other``'s (:meth:`joined`)."""
        return PointResults.joined([self, other])

    @staticmethod
    def joined(parts: "list[PointResults]") -> "PointResults":
        """The points of ``parts`` (flat, at least one), one after another, in one copy; orbit
        summaries included when every part has them."""
        out = PointResults.empty(sum(p.size for p in parts), parts[0].final_state.shape[-1],
                                 orbits=all(p.orbits is not None for p in parts))
        start = 0
        for part in parts:
            out.fill(slice(start, start + part.size), part)
            start += part.size
        return out

    def resized(self, n_points: int) -> "PointResults":
        """Flat arrays of ``n_points`` points: these points first (cut or padded with fill values)."""
        out = PointResults.empty(n_points, self.final_state.shape[-1], orbits=self.orbits is not None)
        m = min(n_points, self.size)
        out.fill(slice(0, m), self.taken(slice(0, m)))
        return out

    def reshaped(self, shape: tuple[int, ...]) -> "PointResults":
        """The same data shaped like a grid (``final_state``: grid shape + (n_states,))."""
        orbits = None if self.orbits is None else OrbitSummary(
            *(a.reshape(shape + a.shape[1:]) for a in self.orbits.arrays()))
        return PointResults(**{f.name: a.reshape(shape + a.shape[1:]) for f, a in self.items()}, orbits=orbits)

    @property
    def size(self) -> int:
        return int(self.outcome.size)

    def block(self, name: str, start: int, stop: int) -> np.ndarray:
        array = getattr(self, name)
        return array.reshape((self.size, array.shape[-1]) if FIELDS_BY_NAME[name].per_state else (self.size,))[start:stop]

    def orbit_block(self, key: str, start: int, stop: int) -> np.ndarray:
        array = getattr(self.orbits, key)
        return array.reshape((self.size,) + array.shape[self.outcome.ndim:])[start:stop]


class StoredPoints(PointBlocks):
    """Per-point results kept in a file and read on demand, shaped like ``shape`` (a grid, or the
    flat points of a sample): every :data:`POINT_FIELDS` name is an attribute holding that field of
    every point (read whole when asked for; the one-byte codes ``outcome`` and ``target`` read once
    and kept), ``orbits`` the orbit summaries alike (None without), and :meth:`block` a flat block
    of one field (what streaming readers and writers use). A subclass says where the values are:
    :meth:`read` (a flat block of a field) and :meth:`read_orbit` (of an orbit summary field)."""

    #: the fields read once and kept (one byte a point)
    KEPT = ("outcome", "target")

    def __init__(self, shape: tuple[int, ...], n_states: int, has_orbits: bool):
        self.shape, self.n_states, self.has_orbits = tuple(shape), n_states, has_orbits
        self.size = int(np.prod(self.shape, dtype=np.int64))
        self._kept: dict[str, np.ndarray] = {}

    @abstractmethod
    def read(self, name: str, start: int, stop: int) -> np.ndarray:
        """The stored field ``name`` of the flat points ``start:stop``."""

    @abstractmethod
    def read_orbit(self, key: str, start: int, stop: int) -> np.ndarray:
        """The stored orbit summaries' field ``key`` of the flat points ``start:stop``."""

    def block(self, name: str, start: int, stop: int) -> np.ndarray:
        if name in self.KEPT:
            return self._whole(name)[start:stop]
        return self.read(name, start, stop)

    def orbit_block(self, key: str, start: int, stop: int) -> np.ndarray:
        return self.read_orbit(key, start, stop)

    def peek(self, name: str, start: int, stop: int) -> np.ndarray:
        if name in self._kept:
            return self._kept[name][start:stop]
        return self.read(name, start, stop)

    def _whole(self, name: str) -> np.ndarray:
        """The flat field ``name`` of every point (kept when it is one of :data:`KEPT`)."""
        if name in self._kept:
            return self._kept[name]
        values = self.read(name, 0, self.size)
        if name in self.KEPT:
            self._kept[name] = values
        return values

    def __getattr__(self, name: str):
        fld = FIELDS_BY_NAME.get(name)
        if fld is None or name.startswith("_"):
            raise AttributeError(name)
        return self._whole(name).reshape(self.shape + ((self.n_states,) if fld.per_state else ()))

    @property
    def orbits(self) -> OrbitSummary | None:
        if not self.has_orbits:
            return None
        arrays = [self.read_orbit(key, 0, self.size) for key in ORBIT_KEYS]
        return OrbitSummary(*(a.reshape(self.shape + a.shape[1:]) for a in arrays))

    def items(self):
        """(field, array) pairs in :data:`POINT_FIELDS` order, each read as it is reached."""
        return ((f, getattr(self, f.name)) for f in POINT_FIELDS)

    def taken(self, where: "slice | np.ndarray") -> PointResults:
        """The points ``where`` (flat; a slice or increasing indices) in memory, orbit summaries
        included, read block by block."""
        indices = np.arange(self.size)[where] if isinstance(where, slice) else np.asarray(where, dtype=np.int64)
        out = PointResults.empty(indices.size, self.n_states, filled=False, orbits=self.has_orbits)
        bounds = np.searchsorted(indices, [start for start, _ in block_spans(self.size)] + [self.size])
        for (start, stop), lo, hi in zip(block_spans(self.size), bounds[:-1], bounds[1:]):
            if lo == hi:
                continue
            picks = indices[lo:hi] - start
            for f in POINT_FIELDS:
                getattr(out, f.name)[lo:hi] = self.block(f.name, start, stop)[picks]
            if self.has_orbits:
                for key in ORBIT_KEYS:
                    getattr(out.orbits, key)[lo:hi] = self.orbit_block(key, start, stop)[picks]
        return out

    def flat(self) -> "StoredPoints":
        return self.reshaped((self.size,))

    def reshaped(self, shape: tuple[int, ...]) -> "StoredPoints":
        """The same points seen shaped like ``shape`` (nothing is read)."""
        import copy

        view = copy.copy(self)
        view.shape = tuple(shape)
        return view


assert tuple(f.name for f in fields(PointResults)) == FIELD_NAMES + ("orbits",)
