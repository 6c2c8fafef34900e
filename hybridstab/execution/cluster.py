"""Connecting to where the tiles run: :func:`open_backend`."""

from __future__ import annotations

import contextlib
import logging
from typing import Iterator

from .backends import ClusterError, DaskBackend, LocalBackend
from .options import ExecutionOptions

INSTALL_HINT = "pip install 'hybridstab[dask]'"


def _distributed():
    try:
        import distributed
    except ImportError:
        raise ClusterError("--scheduler and --cluster (or a config's execution: block) run the tiles on "
                           "dask.distributed, which is not installed here; install the optional extra with "
                           f"{INSTALL_HINT} (without them the run uses this machine's cores).") from None
    return distributed


@contextlib.contextmanager
def open_backend(options: ExecutionOptions | None, threads: int | None = None) -> Iterator:
    """The backend ``options`` ask for, for the duration of the ``with`` block.

    * neither scheduler nor cluster: a :class:`LocalBackend` (numba threads as already set);
    * ``scheduler``: a client of that dask scheduler (:class:`ClusterError` when it does not answer
      within ``connect_timeout`` seconds);
    * ``cluster: local[:N]``: a LocalCluster of N single-threaded worker processes, closed at the end.

    ``threads`` is the numba thread count of each task (None: the worker's own threads).
    """
    if options is None or not options.distributed:
        yield LocalBackend()
        return
    distributed = _distributed()
    logging.getLogger("distributed").setLevel(logging.ERROR)
    with contextlib.ExitStack() as stack:
        if options.cluster is not None:
            workers = options.local_workers
            cluster = stack.enter_context(distributed.LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                silence_logs=logging.ERROR))
            address, where = cluster, f"local:{workers}"
        else:
            address = where = options.scheduler
        try:
            client = stack.enter_context(distributed.Client(address, timeout=options.connect_timeout,
                                                            set_as_default=False))
        except (OSError, TimeoutError) as exc:
            raise ClusterError(f"--scheduler {where}: no dask scheduler answered within "
                               f"{options.connect_timeout:g} s ({_short(exc)}). Start one with `dask scheduler` "
                               "and workers with `dask worker ADDRESS`, check the address and port, or run "
                               "without --scheduler to use this machine's cores.") from None
        if not client.scheduler_info()["workers"]:
            try:
                client.wait_for_workers(1, timeout=options.connect_timeout)
            except (OSError, TimeoutError):
                raise ClusterError(f"--scheduler {where}: the scheduler answered but has no workers (none joined "
                                   f"within {options.connect_timeout:g} s); start some with `dask worker "
                                   f"{where}`.") from None
        yield DaskBackend(client, threads, where)


def _short(exc: BaseException, limit: int = 160) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= limit else text[: limit - 3] + "..."
