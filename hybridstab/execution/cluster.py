"""Connecting to where the tiles run: :func:`open_backend`."""

from __future__ import annotations

import asyncio
import contextlib
import logging
import threading
from typing import Iterator

from .backends import ClusterError, DaskBackend, LocalBackend
from ..config import ExecutionOptions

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
            _check_scheduler_answers(distributed, address, options.connect_timeout)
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


#: seconds a scheduler probe may overrun its own timeout before it is given up (its thread left behind)
PROBE_GRACE = 5.0


def _check_scheduler_answers(distributed, address: str, timeout: float) -> None:
    """ClusterError unless a dask scheduler at ``address`` answers an identity request within
    ``timeout`` seconds.

    dask's own connect waits for the handshake without a bound, so a server that accepts and never
    answers (or answers another protocol) would hang the Client. The probe runs in a daemon thread
    with its own event loop under ``asyncio.wait_for``; the caller waits at most ``timeout`` +
    :data:`PROBE_GRACE` seconds for it, in a join that signals interrupt."""
    outcome: dict = {}

    def probe() -> None:
        try:
            outcome["reply"] = asyncio.run(asyncio.wait_for(_identity(distributed, address, timeout), timeout))
        except BaseException as exc:           # reported by the caller, whatever it is
            outcome["error"] = exc

    thread = threading.Thread(target=probe, name="hybridstab-scheduler-probe", daemon=True)
    thread.start()
    thread.join(timeout + PROBE_GRACE)
    advice = ("Start one with `dask scheduler` and workers with `dask worker ADDRESS`, check the address and "
              "port, or run without --scheduler to use this machine's cores.")
    if "reply" not in outcome:
        exc = outcome.get("error")
        reason = "no answer" if exc is None or isinstance(exc, (TimeoutError, asyncio.TimeoutError)) else _short(exc)
        raise ClusterError(f"--scheduler {address}: no dask scheduler answered within {timeout:g} s ({reason}). "
                           + advice)
    reply = outcome["reply"]
    kind = reply.get("type") if isinstance(reply, dict) else None
    if kind != "Scheduler":
        said = f"a dask {kind}" if isinstance(kind, str) and kind.isidentifier() else "not a dask scheduler"
        raise ClusterError(f"--scheduler {address}: the server there answered, but as {said[:40]}, not as a dask "
                           "scheduler. " + advice)


async def _identity(distributed, address: str, timeout: float):
    """The reply of the server at ``address`` to dask's ``identity`` request."""
    from distributed.security import Security

    comm = await distributed.comm.connect(address, timeout=timeout,
                                          **Security().get_connection_args("client"))
    try:
        await comm.write({"op": "identity", "reply": True})
        return await comm.read()
    finally:
        comm.abort()


def _short(exc: BaseException, limit: int = 160) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= limit else text[: limit - 3] + "..."
