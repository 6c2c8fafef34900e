"""Backends that run a survey's tiles: :class:`LocalBackend` (this process) and :class:`DaskBackend`.

Both take a :class:`TileJob` and a list of tiles and hand each finished tile to
``on_tile(where, results)``. A tile is a span ``(start, stop)`` of consecutive flat points
(``where`` is then ``slice(start, stop)``) or an increasing array of flat grid indices (a refined
grid's points, gathered; ``where`` is that array). A stop request (``should_stop()``) ends the run early and the
call returns False. Locally a stop reaches into the running tile (the kernel polls a flag), whose
finished points are handed over too: the others have outcome -1 (not finished). The local backend runs the tiles in order; the dask backend submits them all
at once and hands them over in the order they finish (each span is written where it belongs, so
the order does not matter).
"""

from __future__ import annotations

import math
import queue
import uuid
from dataclasses import dataclass
from typing import Any, Callable, Sequence, Union

import numpy as np

from ..config import ConfigError
from ..errors import ClusterLostError
from ..points import PointResults
from .tiles import Tile, tile_length, tile_points

#: seconds between two looks at a stop request while a distributed run waits for tiles
STOP_POLL_SECONDS = 0.2
#: a distributed run's default tiles: about this many per worker thread (they balance the load)
TILES_PER_WORKER_THREAD = 4
#: ... but never fewer points than this in a tile (each task costs a round trip to a worker)
MIN_DISTRIBUTED_TILE = 1024

OnTile = Callable[[Union[slice, np.ndarray], PointResults], None]


@dataclass(frozen=True)
class TileJob:
    """What a tile needs: the problem and design (for a local run) and, for a worker, the
    canonical config text and the design's size, from which it rebuilds both."""

    problem: Any
    design: Any
    config_yaml: str
    name: str = "survey"

    @property
    def n_points(self) -> int:
        return int(self.design.n_points)


def set_threads(threads: int | None) -> int:
    """Set numba's thread count in this process (None: all available); returns the count in force."""
    import numba

    limit = numba.config.NUMBA_NUM_THREADS
    if threads is None:
        threads = limit
    if not 1 <= threads <= limit:
        raise ConfigError(f"--threads: expected an integer from 1 to {limit} (this machine's limit), got {threads}.")
    numba.set_num_threads(threads)
    return threads


class LocalBackend:
    """The tiles run in this process, one after another, on numba's threads."""

    distributed = False

    def set_threads(self, threads: int | None) -> int:
        """Set numba's thread count in this process (None: all cores); the count in force."""
        return set_threads(threads)

    def tile_size(self, n_points: int, default: int) -> int:
        return default

    def describe(self) -> dict:
        return {"backend": "local"}

    def run_tiles(self, job: TileJob, tiles: Sequence[Tile], on_tile: OnTile, *,
                  progress: Callable[[int], None] | None = None,
                  should_stop: Callable[[], bool] | None = None) -> bool:
        from ..kernel import run_batch

        for tile in tiles:
            if should_stop is not None and should_stop():
                return False
            where, x0, first = tile_points(job.design, tile, job.problem.has_noise)
            r = run_batch(job.problem, x0, first_index=first, progress=progress, should_stop=should_stop)
            on_tile(where, r)                # a tile cut short by a stop: its finished points count
            if (r.outcome < 0).any():
                return False
        return True


def distributed_tile_size(n_points: int, worker_threads: int, default: int) -> int:
    """Tiles small enough that each of ``worker_threads`` gets about :data:`TILES_PER_WORKER_THREAD`
    of them (the load balances), at most ``default`` and at least :data:`MIN_DISTRIBUTED_TILE` points."""
    slots = max(1, worker_threads)
    return int(min(default, max(MIN_DISTRIBUTED_TILE, math.ceil(n_points / (TILES_PER_WORKER_THREAD * slots)))))


class DaskBackend:
    """The tiles run as tasks of a dask.distributed ``client`` (one task per tile).

    ``threads``: numba threads per task (None: each worker's own thread count).
    """

    distributed = True

    def __init__(self, client, threads: int | None = None, where: str = ""):
        self.client, self.threads, self.where = client, threads, where

    def set_threads(self, threads: int | None) -> int:
        """The numba threads of each task: ``threads`` (clamped on each worker to its cores), or the
        most threads a worker has."""
        if threads is not None:
            if threads < 1:
                raise ConfigError(f"--threads: expected a positive integer, got {threads}.")
            self.threads = threads
            return threads
        return max(self.worker_threads(), default=1)

    def worker_threads(self) -> list[int]:
        """Thread count of each worker the scheduler knows now."""
        return [int(w.get("nthreads", 1)) for w in self.client.scheduler_info()["workers"].values()]

    def tile_size(self, n_points: int, default: int) -> int:
        """:func:`distributed_tile_size` for the worker threads the scheduler knows now."""
        return distributed_tile_size(n_points, sum(self.worker_threads()), default)

    def describe(self) -> dict:
        threads = self.worker_threads()
        return {"backend": "dask", "scheduler": self.where, "workers": len(threads), "worker_threads": threads,
                "threads_per_task": self.threads}

    def run_tiles(self, job: TileJob, tiles: Sequence[Tile], on_tile: OnTile, *,
                  progress: Callable[[int], None] | None = None,
                  should_stop: Callable[[], bool] | None = None) -> bool:
        from .tasks import compute_tile

        arrived: queue.Queue = queue.Queue()
        token = uuid.uuid4().hex[:8]
        pending = {}
        for number, tile in enumerate(tiles):
            future = self.client.submit(compute_tile, job.config_yaml, job.n_points, tile, self.threads,
                                        key=f"hybridstab-{job.name}-{token}-{number}", pure=False)
            pending[future.key] = (future, tile)
            future.add_done_callback(arrived.put)
        try:
            while pending:
                if should_stop is not None and should_stop():
                    return False
                try:
                    future = arrived.get(timeout=STOP_POLL_SECONDS)
                except queue.Empty:
                    continue
                _, tile = pending.pop(future.key)
                where = tile if isinstance(tile, np.ndarray) else slice(*tile)
                on_tile(where, _tile_result(future, job, tile))
                if progress is not None:
                    progress(tile_length(tile))
            return True
        finally:
            if pending:
                self.client.cancel([future for future, _ in pending.values()])


def _tile_result(future, job: TileJob, tile: Tile) -> PointResults:
    """The tile's results; a task that failed on the cluster becomes a one-paragraph error."""
    try:
        return future.result()
    except ConfigError:
        raise
    except Exception as exc:
        from distributed import KilledWorker

        if isinstance(exc, KilledWorker):
            raise ClusterLostError(f"{job.name}: a tile of {tile_length(tile)} points killed every worker that ran it "
                               f"(dask's distributed.scheduler.allowed-failures); the tiles that finished "
                               "are kept, and --resume continues the run.") from None
        raise


#: surveys (experiments, combinations, entries) of one command whose tiles are in flight at once
#: on a distributed backend, each from a thread of this process
MAX_CONCURRENT_SURVEYS = 64


def surveys_at_once(run: Callable[[Any], Any], items: Sequence, *,
                    on_interrupt: Callable[[], None] | None = None):
    """``run(item)`` for every item from up to :data:`MAX_CONCURRENT_SURVEYS` threads (so a cluster
    has the tiles of all of them), yielded in the items' order. On an exception here (Ctrl-C)
    ``on_interrupt()`` tells the running ones to stop, the queued ones are dropped, and it
    propagates."""
    from concurrent.futures import ThreadPoolExecutor

    items = list(items)
    if not items:
        return
    with ThreadPoolExecutor(max_workers=min(len(items), MAX_CONCURRENT_SURVEYS)) as pool:
        try:
            yield from pool.map(run, items)
        except BaseException:
            if on_interrupt is not None:
                on_interrupt()
            pool.shutdown(wait=True, cancel_futures=True)
            raise


class ClusterError(ConfigError):
    """The cluster named by the user cannot be used: no scheduler answers at the address, none
    with workers, or the dask extra is missing (bad input: exit 2). A cluster that fails during
    the run is a :class:`~hybridstab.errors.ClusterLostError` (exit 1)."""
