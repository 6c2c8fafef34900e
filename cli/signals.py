"""Graceful stop on SIGINT / SIGTERM: finish the current tile, keep the partial result, exit 130 / 143.

The first SIGINT (Ctrl-C) or SIGTERM only sets a flag that the survey loop reads before each
tile. A second SIGINT raises KeyboardInterrupt at once (the partial file stays consistent: a
tile whose flags were not written is recomputed on resume). Handlers are installed only in the
main thread and restored on exit.
"""

from __future__ import annotations

import contextlib
import shlex
import signal
import threading
from pathlib import Path

EXIT_SIGINT, EXIT_SIGTERM = 130, 143     # 128 + signal number, the shell convention


class StopRequest:
    """Set by the signal handlers; ``requested()`` is the survey's ``should_stop``."""

    def __init__(self):
        self.signum: int | None = None

    def requested(self) -> bool:
        return self.signum is not None

    @property
    def exit_code(self) -> int:
        return EXIT_SIGTERM if self.signum == signal.SIGTERM else EXIT_SIGINT

    @property
    def name(self) -> str:
        return signal.Signals(self.signum).name if self.signum is not None else "none"


@contextlib.contextmanager
def graceful_stop():
    """Install the handlers for the duration of the block; yields the :class:`StopRequest`."""
    stop = StopRequest()
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return

    def handler(signum, frame):
        if stop.signum == signal.SIGINT and signum == signal.SIGINT:
            raise KeyboardInterrupt
        if stop.signum is None:
            stop.signum = signum

    previous = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield stop
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


def resume_command(config: Path, out_dir: Path, overrides, default_out: Path = Path("results"),
                   extra=()) -> str:
    """The shell command that continues an interrupted ``hybridstab run`` (``extra``: more flags,
    e.g. ``--scheduler ADDRESS``; a distributed run also resumes without them, locally)."""
    parts = ["hybridstab", "run", str(config)]
    if Path(out_dir) != default_out:
        parts += ["--out", str(out_dir)]
    for o in overrides:
        parts += ["--set", o]
    parts += [*extra, "--resume"]
    return " ".join(shlex.quote(p) for p in parts)
