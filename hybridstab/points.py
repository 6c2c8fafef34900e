"""The per-point record of a survey: one definition for the kernel wrapper, surveys, result and
partial files.

Every initial condition ends with one value of each field below. The kernel writes them
(:func:`hybridstab.kernel.run_batch`), surveys collect them tile by tile, the partial file stores
them flat and the result file shaped like the grid, all from :data:`POINT_FIELDS`.
"""

from __future__ import annotations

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


@dataclass
class PointResults:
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


assert tuple(f.name for f in fields(PointResults)) == FIELD_NAMES + ("orbits",)
