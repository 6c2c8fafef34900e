"""Adaptive refinement of basin boundaries (``grid.refine: {levels: K}``).

**Lattices.** The final grid has N_a = (c_a - 1) 2^K + 1 points on axis a (the config's ``n``).
Lattice L_k (k = 0 .. K) is the set of grid points whose indices are all multiples of
s_k = 2^(K - k): L_0 is the coarse lattice (c_a points per axis), L_K the whole grid. A *cell* of
L_k is a box of 2^d points of L_k with neighbouring indices, its *corners*.

**Labels.** A point's label is its outcome together with its capturing target,
label = outcome (T + 1) + target + 1 for T targets (:func:`labels`), so that a cell whose corners
are captured by different targets counts as disagreeing. A survey that looks for attractors
(``classify.attractors``) labels a point by its outcome together with its attractor
(:func:`attractor_labels`), so that the boundary between two basins of ``bounded`` points is
refined too; its attractor labels come from grouping the orbit summaries of every point computed
so far (:func:`hybridstab.attractors.group.find_attractors`), so a computed point's label may
change from one level to the next (two groups merge, the canonical numbering shifts).

**The recursion.**

* Level 0 computes every point of L_0.
* Level k >= 1 computes the points of L_k that lie in a closed cell of L_(k-1) that is *marked*:
  its corners do not all carry one label (*flagged*), or it touches a flagged cell (one-cell halo,
  diagonal neighbours included) (:func:`needed_points`).
* Every point p of L_k has a *source*, the computed point whose values it carries: a computed
  point is its own source; any other point p of L_k lies in no marked cell, so every cell of
  L_(k-1) containing p has corners of one label, and those cells share a corner (two closed cells
  of a lattice meet in a common face): p's source is that of the corner q = i // 2 of p's index i
  on L_k (:func:`from_corners`). The labels v_k on L_k that choose level k + 1's points are the
  labels of the sources, read after level k from the points computed up to level k.

Which points a level needs depends only on the labels of the points computed at the levels
before, so the computed set is a deterministic function of the computed points' outcomes (and
orbit summaries): a run that resumes recomputes the same masks from the points stored, and every
computed point is the very trajectory a full grid integrates at that point. The points never
computed are *inferred*: their outcome and target (and attractor) are their source's; the other
per-point fields take the values of :data:`INFERRED` (NaN time to capture and final state, final
mode -2, switches and steps -1).

**Caveat.** A basin island (or a spike of one) that fits between the points of L_0 without
touching them, in a cell whose corners and neighbours all agree, is never seen: refinement
follows the boundaries the coarse lattice finds, it does not find new ones.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .outcomes import OUTCOME_NAMES
from .points import PointResults, StoredPoints

#: the value of each per-point field at an inferred point (``outcome`` and ``target`` come from
#: the cell's corners): no trajectory was integrated there
INFERRED = {"time_to_capture": np.nan, "final_state": np.nan, "final_mode": -2, "switches": -1, "steps": -1}
#: the flag value of ``final_mode`` at an inferred point (``flag_meanings`` word ``inferred``)
INFERRED_MODE = INFERRED["final_mode"]


def coarse_shape(shape: tuple[int, ...], levels: int) -> tuple[int, ...]:
    """Points per axis of L_0: (N - 1) / 2^levels + 1 (ValueError unless every N - 1 divides)."""
    step = 2 ** levels
    if any((n - 1) % step for n in shape):
        raise ValueError(f"grid shape {shape}: every n - 1 must be divisible by 2^{levels}")
    return tuple((n - 1) // step + 1 for n in shape)


def labels(outcome: np.ndarray, target: np.ndarray, n_targets: int) -> np.ndarray:
    """label = outcome (T + 1) + target + 1 (int16): one value per (outcome, capturing target)."""
    return (np.asarray(outcome, np.int16) * (n_targets + 1) + np.asarray(target, np.int16) + 1).astype(np.int16)


def attractor_labels(outcome: np.ndarray, attractor: np.ndarray) -> np.ndarray:
    """label = (attractor + 1) N_outcomes + outcome (int32): one value per (outcome, attractor
    label), the attractor label -1 (unresolved) included."""
    return (np.asarray(attractor, np.int32) + 1) * len(OUTCOME_NAMES) + np.asarray(outcome, np.int32)


def _sub(stride: int, ndim: int) -> tuple[slice, ...]:
    return (slice(None, None, stride),) * ndim


def _corner_views(v: np.ndarray):
    """The 2^d arrays over the cells of ``v``'s lattice holding each cell's corner at one offset."""
    cells = tuple(m - 1 for m in v.shape)
    for offset in np.ndindex(*(2,) * v.ndim):
        yield v[tuple(slice(o, o + c) for o, c in zip(offset, cells))]


def flagged_cells(v: np.ndarray) -> np.ndarray:
    """Cells (shape ``v.shape - 1``) of the lattice labelled ``v`` whose corners disagree."""
    views = _corner_views(v)
    first = next(views)
    out = np.zeros(first.shape, dtype=bool)
    for other in views:
        out |= other != first
    return out


def _dilate(mask: np.ndarray) -> np.ndarray:
    """``mask`` grown by one point in every direction, diagonals included (scipy.ndimage, loaded
    here: it brings scipy.special, which a survey without refinement does not need)."""
    from scipy import ndimage

    return ndimage.binary_dilation(mask, structure=np.ones((3,) * mask.ndim, dtype=bool))


def marked_cells(v: np.ndarray) -> np.ndarray:
    """The flagged cells and every cell touching one (the one-cell halo, diagonals included)."""
    return _dilate(flagged_cells(v))


def needed_points(v: np.ndarray) -> np.ndarray:
    """The points of the next finer lattice (shape 2 (m - 1) + 1) in the closed marked cells of
    the lattice labelled ``v``: cell c spans indices 2c .. 2c + 2 there, its centre 2c + 1 dilated
    by one point in every direction."""
    centres = np.zeros(tuple(2 * m - 1 for m in v.shape), dtype=bool)
    centres[(slice(1, None, 2),) * v.ndim] = marked_cells(v)
    return _dilate(centres)


def from_corners(v: np.ndarray) -> np.ndarray:
    """Values on the next finer lattice taken from the corner i // 2 of each point's index i (the
    right source wherever the point lies in no marked cell; see the module doc)."""
    index = np.ix_(*(np.arange(2 * m - 1) // 2 for m in v.shape))
    return v[index]


def index_dtype(n_points: int) -> type:
    """The integer type of flat indices into a grid of ``n_points`` points: int32 below 2^31
    points (half the memory of int64), else int64."""
    return np.int32 if n_points < 2 ** 31 else np.int64


def lattice_indices(shape: tuple[int, ...], stride: int, mask: np.ndarray) -> np.ndarray:
    """Flat (C order) indices on the grid of ``shape`` of the points of the lattice of ``stride``
    marked in ``mask`` (a bool array over that lattice), in increasing order."""
    coords = tuple(c * stride for c in np.nonzero(mask))
    return np.ravel_multi_index(coords, shape).astype(np.int64) if coords[0].size else np.zeros(0, np.int64)


@dataclass(frozen=True)
class Refined:
    """The outcome of the recursion: ``computed`` (grid-shaped bool) and ``source`` (grid-shaped,
    of :func:`index_dtype`: the flat index of the computed point whose values each point carries,
    its own at a computed point)."""

    computed: np.ndarray
    source: np.ndarray
    by_level: tuple[int, ...]          # points computed at each level 0 .. K

    @property
    def computed_points(self) -> int:
        return int(self.computed.sum())

    def spread(self, values: np.ndarray) -> np.ndarray:
        """Grid-shaped values from ``values`` (flat over the grid, meaningful at the computed
        points): each point gets its source's."""
        return np.asarray(values).reshape(-1)[self.source]


def refine(shape: tuple[int, ...], levels: int, compute: Callable[[int, np.ndarray], bool],
           read_labels: Callable[[np.ndarray], np.ndarray]) -> Refined | None:
    """Run the recursion of the module doc on the grid of ``shape``.

    ``compute(k, indices)`` makes the results of the points ``indices`` (flat, increasing; level
    ``k``'s new points) available, and returns False when the run is to stop (then this returns
    None); ``read_labels(indices)`` gives the labels (:func:`labels`, or :func:`attractor_labels`)
    of the points ``indices``: every point computed so far (flat, increasing), read after each
    level but the last.
    """
    ndim = len(shape)
    computed = np.zeros(shape, dtype=bool)
    source = v = None
    by_level = []
    for k in range(levels + 1):
        stride = 2 ** (levels - k)
        if k == 0:
            need = np.ones(coarse_shape(shape, levels), dtype=bool)
            source = np.zeros(need.shape, dtype=index_dtype(int(np.prod(shape, dtype=np.int64))))
        else:
            need = needed_points(v)
            source = from_corners(source)
        new = need
        new[computed[_sub(stride, ndim)]] = False          # in place: no second lattice-sized mask
        indices = lattice_indices(shape, stride, new)
        if not compute(k, indices):
            return None
        computed[_sub(stride, ndim)] |= new
        source[new] = indices
        by_level.append(int(indices.size))
        if k < levels:
            v = _labels_of_sources(source, computed, read_labels)
    return Refined(computed=computed, source=source, by_level=tuple(by_level))


def _labels_of_sources(source: np.ndarray, computed: np.ndarray, read_labels) -> np.ndarray:
    """The label of each lattice point's source, the labels read for every computed point."""
    done = np.flatnonzero(computed.reshape(-1))
    values = np.asarray(read_labels(done))
    label = np.zeros(computed.size, dtype=values.dtype)
    label[done] = values
    return label[source]


def fill_inferred(points: PointResults, refined: Refined) -> PointResults:
    """The per-point fields of ``points`` (flat over the grid; values at computed points) with
    every inferred point set in place (no copy of a whole grid's fields is made): outcome and
    target its source's, the other fields from :data:`INFERRED`; the orbit summaries as they are."""
    out = PointResults(**{f.name: a for f, a in points.items()}, orbits=points.orbits)
    inferred = ~refined.computed.reshape(-1)
    source = refined.source.reshape(-1)[inferred]
    out.outcome[inferred] = points.outcome[source]
    out.target[inferred] = points.target[source]
    for name, value in INFERRED.items():
        getattr(out, name)[inferred] = value
    return out


class InferredPoints(StoredPoints):
    """The per-point fields of ``points`` (flat over the grid, values at the computed points, read
    on demand) with every inferred point filled as :func:`fill_inferred` fills them, block by
    block as they are read: outcome and target (kept in memory, one byte a point each) its
    source's, the other fields from :data:`INFERRED`; the orbit summaries as they are. The stored
    outcome and target are read once each, through :meth:`StoredPoints.read` (so ``points`` does
    not keep a second copy of them)."""

    def __init__(self, points: StoredPoints, refined: Refined, n_states: int, has_orbits: bool):
        super().__init__((points.size,), n_states, has_orbits)
        self.points, self.computed = points, refined.computed.reshape(-1)
        for name in self.KEPT:
            self._kept[name] = refined.spread(points.read(name, 0, points.size)).reshape(-1)

    def read(self, name: str, start: int, stop: int) -> np.ndarray:
        values = np.array(self.points.block(name, start, stop))
        values[~self.computed[start:stop]] = INFERRED[name]
        return values

    def read_orbit(self, key: str, start: int, stop: int) -> np.ndarray:
        return self.points.orbit_block(key, start, stop)


def index_tiles(indices: np.ndarray, tile_size: int) -> list[np.ndarray]:
    """``indices`` cut into consecutive tiles of at most ``tile_size`` points."""
    return [indices[i:i + tile_size] for i in range(0, indices.size, tile_size)]
