"""hybridstab.kernel.chunks.ChunkWorkers: every chunk of a kernel runs exactly once, shared among
numba's thread count, and a failure in any thread reaches the caller."""

import threading

import numba
import pytest

from hybridstab.execution.backends import set_threads
from hybridstab.kernel.chunks import ChunkWorkers


class Recorder:
    """A stand-in for a compiled chunk kernel ``(tag, n_chunks, c, out)``: records each call's
    chunk and thread."""

    def __init__(self, fail_on=None):
        self.calls, self.fail_on, self.lock = [], fail_on, threading.Lock()

    def get(self):
        return self

    def __call__(self, tag, n_chunks, c, out):
        if c == self.fail_on:
            raise ValueError(f"chunk {c}")
        with self.lock:
            self.calls.append((tag, n_chunks, c, out, threading.get_ident()))


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("n_chunks", [1, 2, 5])
def test_every_chunk_runs_once_with_its_arguments(threads, n_chunks):
    threads = min(threads, numba.config.NUMBA_NUM_THREADS)
    set_threads(threads)
    try:
        kernel = Recorder()
        ChunkWorkers(kernel, at=2)("tag", n_chunks, "out")
    finally:
        set_threads(None)
    assert sorted(c for _, _, c, _, _ in kernel.calls) == list(range(n_chunks))
    assert all(call[:2] == ("tag", n_chunks) and call[3] == "out" for call in kernel.calls)
    used = {ident for *_, ident in kernel.calls}
    assert len(used) == min(threads, n_chunks)
    assert threading.get_ident() in used


def test_a_failing_chunk_is_raised_in_the_caller_after_the_other_threads_ended():
    set_threads(min(2, numba.config.NUMBA_NUM_THREADS))
    try:
        kernel = Recorder(fail_on=1)
        with pytest.raises(ValueError, match="chunk 1"):
            ChunkWorkers(kernel, at=2)("tag", 4, "out")
    finally:
        set_threads(None)
    ran = {c for _, _, c, _, _ in kernel.calls}
    assert 0 in ran and 1 not in ran
