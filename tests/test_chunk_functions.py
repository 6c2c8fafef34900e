"""hybridstab.kernel.chunks.ChunkWorkers with ``functions``: the chunk takes the compiled functions
first, before its own arguments, in every chunk and thread, and ``get`` compiles them with it."""

import threading

import numba

from hybridstab.execution.backends import set_threads
from hybridstab.kernel.chunks import ChunkWorkers


class Lazy:
    """A stand-in for a ``lazy_njit`` function: ``get()`` returns its compiled form (a tag), and
    counts the calls."""

    def __init__(self, compiled):
        self.compiled, self.gets = compiled, 0

    def get(self):
        self.gets += 1
        return self.compiled


class Chunk(Lazy):
    """A stand-in for a compiled chunk kernel ``(f, g, tag, n_chunks, c, out)``: records each call."""

    def __init__(self):
        super().__init__(self)
        self.calls, self.lock = [], threading.Lock()

    def __call__(self, *args):
        with self.lock:
            self.calls.append(args)


def test_the_functions_come_first_in_every_chunk_compiled_by_get():
    f, g, chunk = Lazy("f-compiled"), Lazy("g-compiled"), Chunk()
    workers = ChunkWorkers(chunk, at=2, functions=(f, g))
    assert workers.get() is chunk and f.gets == 1 and g.gets == 1
    set_threads(min(2, numba.config.NUMBA_NUM_THREADS))
    try:
        workers("tag", 3, "out")
    finally:
        set_threads(None)
    assert sorted(chunk.calls, key=lambda call: call[4]) == [
        ("f-compiled", "g-compiled", "tag", 3, c, "out") for c in range(3)]


def test_no_chunks_is_refused_not_a_sweep_that_runs_nothing():
    import pytest

    chunk = Chunk()
    with pytest.raises(ValueError, match="at least one chunk"):
        ChunkWorkers(chunk, at=2)("tag", 0, "out")
    assert chunk.calls == []


def test_a_workspace_is_made_once_per_thread_and_handed_to_that_threads_chunks():
    chunk, made = Chunk(), []
    lock = threading.Lock()

    def workspace(tag, n_chunks):
        scratch = object()
        with lock:
            made.append((tag, n_chunks, threading.get_ident(), scratch))
        return scratch

    workers = ChunkWorkers(chunk, at=2, workspace=workspace)
    threads = min(2, numba.config.NUMBA_NUM_THREADS)
    set_threads(threads)
    try:
        workers("tag", 5, "out")
    finally:
        set_threads(None)
    assert len(made) == threads and all(m[:2] == ("tag", 5) for m in made)
    scratches = {id(m[3]) for m in made}
    assert len(scratches) == threads                      # no thread shares another's
    assert sorted(call[2] for call in chunk.calls) == list(range(5))
    assert all(call[:2] == ("tag", 5) and id(call[3]) in scratches and call[4] == "out" for call in chunk.calls)
    # one scratch per thread: chunks c and c + threads ran in the same thread, with the same one
    by_chunk = {call[2]: id(call[3]) for call in chunk.calls}
    assert all(by_chunk[c] == by_chunk[c % threads] for c in range(5))


def test_kept_functions_are_compiled_here_before_the_helper_is_waited_for():
    order = []

    class Tracked(Lazy):
        def get(self):
            order.append(self.compiled)
            return super().get()

    f, g, chunk = Tracked("f-compiled"), Tracked("g-compiled"), Chunk()
    workers = ChunkWorkers(chunk, at=2, functions=(f, g), kept=(g,))
    assert workers.helper.functions == (f,)               # the helper compiles only the others
    workers.helper.join = lambda: order.append("join")
    assert workers.compiled_functions() == ("f-compiled", "g-compiled")
    assert order == ["g-compiled", "join", "f-compiled", "g-compiled"]
