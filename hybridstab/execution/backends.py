"""Backends that run a survey's tiles: :class:`LocalBackend` (this process) and :class:`DaskBackend`.

Both take a :class:`TileJob` and a list of spans ``(start, stop)`` and hand each finished tile to
``on_tile(start, stop, results)``; a stop request (``should_stop()``) ends the run early and the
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
from typing import Any, Callable, Sequence

from ..config import ConfigError
from ..points import PointResults

#: seconds between two looks at a stop request while a distributed run waits for tiles
STOP_POLL_SECONDS = 0.2
#: a distributed run's default tiles: about this many per worker thread (they balance the load)
TILES_PER_WORKER_THREAD = 4
#: ... but never fewer points than this in a tile (each task costs a round trip to a worker)
MIN_DISTRIBUTED_TILE = 1024

OnTile = Callable[[int, int, PointResults], None]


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


class LocalBackend:
    """The tiles run in this process, one after another, on numba's threads."""

    distributed = False

    def set_threads(self, threads: int | None) -> int:
        """Set numba's thread count in this process (None: all cores); the count in force."""
        from ..surveying import set_threads

        return set_threads(threads)

    def tile_size(self, n_points: int, default: int) -> int:
        return default

    def describe(self) -> dict:
        return {"backend": "local"}

    def run_tiles(self, job: TileJob, spans: Sequence[tuple[int, int]], on_tile: OnTile, *,
                  progress: Callable[[int], None] | None = None,
                  should_stop: Callable[[], bool] | None = None) -> bool:
        from ..kernel import run_batch

        for start, stop in spans:
            if should_stop is not None and should_stop():
                return False
            r = run_batch(job.problem, job.design.points(start, stop), first_index=start, progress=progress,
                          should_stop=should_stop)
            on_tile(start, stop, r)          # a tile cut short by a stop: its finished points count
            if (r.outcome < 0).any():
                return False
        return True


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
        """Tiles small enough that every worker thread gets about :data:`TILES_PER_WORKER_THREAD`."""
        slots = max(1, sum(self.worker_threads()))
        return int(min(default, max(MIN_DISTRIBUTED_TILE, math.ceil(n_points / (TILES_PER_WORKER_THREAD * slots)))))

    def describe(self) -> dict:
        threads = self.worker_threads()
        return {"backend": "dask", "scheduler": self.where, "workers": len(threads), "worker_threads": threads,
                "threads_per_task": self.threads}

    def run_tiles(self, job: TileJob, spans: Sequence[tuple[int, int]], on_tile: OnTile, *,
                  progress: Callable[[int], None] | None = None,
                  should_stop: Callable[[], bool] | None = None) -> bool:
        from .tasks import compute_tile

        arrived: queue.Queue = queue.Queue()
        token = uuid.uuid4().hex[:8]
        pending = {}
        for start, stop in spans:
            future = self.client.submit(compute_tile, job.config_yaml, job.n_points, start, stop, self.threads,
                                        key=f"hybridstab-{job.name}-{token}-{start}-{stop}", pure=False)
            pending[future.key] = (future, start, stop)
            future.add_done_callback(arrived.put)
        try:
            while pending:
                if should_stop is not None and should_stop():
                    return False
                try:
                    future = arrived.get(timeout=STOP_POLL_SECONDS)
                except queue.Empty:
                    continue
                _, start, stop = pending.pop(future.key)
                on_tile(start, stop, _tile_result(future, job, start, stop))
                if progress is not None:
                    progress(stop - start)
            return True
        finally:
            if pending:
                self.client.cancel([future for future, _, _ in pending.values()])


def _tile_result(future, job: TileJob, start: int, stop: int) -> PointResults:
    """The tile's results; a task that failed on the cluster becomes a one-paragraph error."""
    try:
        return future.result()
    except ConfigError:
        raise
    except Exception as exc:
        from distributed import KilledWorker

        if isinstance(exc, KilledWorker):
            raise ClusterError(f"{job.name}: points {start}..{stop - 1} killed every worker that ran them "
                               f"(dask's distributed.scheduler.allowed-failures); the tiles that finished "
                               "are kept, and --resume continues the run.") from None
        raise


class ClusterError(ConfigError):
    """The cluster could not be reached, or could not run a tile (reported with exit code 2)."""
