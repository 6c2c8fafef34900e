"""What a dask worker runs: one tile of a survey, from plain data.

A task carries the canonical config text (``LoadedConfig.yaml_text``, includes inlined), the size
of the design it belongs to and the tile (a span, or an array of grid indices), never a compiled function: the worker validates
the config, builds the problem and loads the kernel from numba's cache once per config and
process (:func:`prepared`), then integrates the tile exactly as a local run does
(:func:`hybridstab.kernel.run_batch`, point ``start + i`` of the same grid or sample design). One
tile at a time runs in a worker process, on the worker's threads (or ``threads``), so a worker
never oversubscribes its cores.
"""

from __future__ import annotations

import functools
import threading

_ONE_AT_A_TIME = threading.Lock()


@functools.lru_cache(maxsize=16)
def prepared(config_yaml: str, n_points: int):
    """(problem, design) of a canonical config and design size, built once per process."""
    from ..config import experiment_from_yaml_text
    from ..kernel import load_kernel
    from ..problem import build_problem
    from ..initial_conditions import make_design, make_grid

    exp = experiment_from_yaml_text(config_yaml, origin="<config sent to the worker>")
    problem = build_problem(exp)
    load_kernel(problem)
    design = make_design(exp, n_points) if exp.sampled else make_grid(exp)
    if design.n_points != n_points:
        raise ValueError(f"the worker's design has {design.n_points} points, the client's {n_points}")
    return problem, design


def worker_threads() -> int:
    """Threads of the dask worker this runs in (1 outside a worker)."""
    try:
        from distributed import get_worker

        return int(get_worker().state.nthreads)
    except (ImportError, ValueError, AttributeError):
        return 1


def compute_tile(config_yaml: str, n_points: int, tile, threads: int | None):
    """The :class:`~hybridstab.points.PointResults` of a tile of the design: points
    ``start:stop`` for a span, or the flat indices of an array (see :mod:`.backends`)."""
    import numba

    from ..kernel import run_batch
    from .tiles import tile_points

    with _ONE_AT_A_TIME:
        problem, design = prepared(config_yaml, n_points)
        _, x0, first = tile_points(design, tile, problem.has_noise)
        numba.set_num_threads(max(1, min(threads or worker_threads(), numba.config.NUMBA_NUM_THREADS)))
        return run_batch(problem, x0, first_index=first)
