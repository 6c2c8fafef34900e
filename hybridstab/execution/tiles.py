"""Tiles: the blocks of points a survey is integrated in (the unit of progress, partial-file
writes, resume and stop requests).

A tile is a span ``(start, stop)`` of consecutive flat points (:func:`tile_spans`), or for a
refined grid an array of gathered flat indices (:func:`hybridstab.refine.index_tiles`). Every
point is independent of the others (with noise, its random stream is chosen by its flat index),
so a survey's results are identical for any tile size and thread count.
"""

from __future__ import annotations

from typing import Union

import numpy as np

from ..config import ConfigError

#: Points per tile of a survey. Each tile ends with the lanes kernel draining its lanes; at 2048
#: points that drain cost ~30% on the hybrid 201 x 201 survey (8.3 s against 6.3 s in one tile),
#: at 8192 about 1%.
DEFAULT_TILE = 8192
#: a tile's worst case, in RK4 steps (points x horizon): Ctrl-C and SIGTERM are answered between
#: tiles, so a long horizon gets smaller tiles (at 30000 steps, the paper's, tiles stay 8192)
TILE_STEP_BUDGET = 2e9

#: a span (start, stop) of consecutive flat points, or an increasing array of gathered flat indices
Tile = Union[tuple[int, int], np.ndarray]


def default_tile_size(n_steps: int) -> int:
    """:data:`DEFAULT_TILE` points, fewer when that many trajectories of ``n_steps`` steps would
    exceed :data:`TILE_STEP_BUDGET` (never fewer than one lane block, 64 points)."""
    return int(max(64, min(DEFAULT_TILE, TILE_STEP_BUDGET // max(1, n_steps))))


def tile_spans(n_points: int, tile_size: int, todo: np.ndarray | None = None) -> list[tuple[int, int]]:
    """Tiles ``(start, stop)`` of consecutive flat points, at most ``tile_size`` long.

    Without ``todo`` the grid ``0 .. n_points`` is cut into consecutive tiles. With ``todo`` (a
    bool mask over the flat points) only the points it marks are covered: each maximal run of
    marked points is cut into tiles, so a resumed survey computes exactly the points not done.
    """
    if tile_size < 1:
        raise ConfigError(f"--tile-size: expected a positive integer, got {tile_size}.")
    if todo is None:
        runs = [(0, n_points)] if n_points else []
    else:
        padded = np.zeros(np.size(todo) + 2, dtype=bool)     # one byte a point: no widened copy
        padded[1:-1] = todo
        edges = np.flatnonzero(padded[1:] != padded[:-1])
        runs = list(zip(edges[0::2].tolist(), edges[1::2].tolist()))
    return [(s, min(stop, s + tile_size)) for start, stop in runs for s in range(start, stop, tile_size)]


def tile_points(design, tile: Tile, has_noise: bool) -> tuple[Union[slice, np.ndarray], np.ndarray, int]:
    """(where, initial states, first index) of a tile of ``design``. With noise a point's random
    stream is chosen by its flat index, counted from the tile's first: only spans carry noise."""
    if isinstance(tile, np.ndarray):
        if has_noise:
            raise ValueError("gathered tiles cannot carry noise (a point's stream is its flat index)")
        return tile, design.points_at(tile), 0
    start, stop = tile
    return slice(start, stop), design.points(start, stop), start


def tile_length(tile: Tile) -> int:
    return int(tile.size) if isinstance(tile, np.ndarray) else int(tile[1] - tile[0])
