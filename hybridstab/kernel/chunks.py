"""Running a compiled kernel's chunks from Python threads: the lanes sweep's parallelism, without
numba's ``parallel=True`` (whose parfor passes and lowering are half of a first run's compile)."""

from __future__ import annotations

import threading

import numba

from .compile_helper import CompileHelper

__all__ = ["ChunkWorkers"]


class ChunkWorkers:
    """``ChunkWorkers(chunk, at, functions=(), workspace=None)`` over a ``lazy_njit`` kernel
    ``chunk(*functions, *head, c, *tail)`` that runs chunk ``c`` of ``head[-1]`` chunks (``head``
    its first ``at`` arguments after ``functions``), writes only that chunk's points and releases
    the GIL (``nogil=True``). ``functions`` are ``lazy_njit`` functions the chunk takes first, as
    first-class function values (their code is not linked into the chunk's). With a
    ``workspace``, the chunk takes ``chunk(*functions, *head, c, scratch, *tail)``: ``scratch =
    workspace(*head)`` is made once per thread, in Python, and handed to each of that thread's
    chunks, which set up what they read of it (numpy's allocation overloads, compiled into the
    chunk, were a tenth of its first compile).

    Calling it as ``(*head, *tail)`` runs every chunk: thread w of numba's thread count in the
    calling thread (``numba.get_num_threads()``; never more threads than chunks) runs chunks w,
    w + threads, ... one after another, this thread being w = 0 and the others threads of their
    own. An exception in any thread is raised here once all have ended. ``.get()`` is the
    compiled kernel (compiled, or loaded from numba's cache, on first use, with ``functions``).

    With ``helped``, when this process misses numba's cache for the chunk, a helper process
    compiles ``functions`` (except those in ``kept``, which this process compiles after the chunk)
    while this one compiles the chunk (``hybridstab.kernel.compile_helper``): a first run's compile
    on two cores, worth its start (about half a second) when the chunk's compile (with ``kept``)
    is about as long as the helper's."""

    def __init__(self, chunk, at: int, functions=(), helped: bool = True, workspace=None, kept=()):
        self.chunk, self.at, self.functions = chunk, at, tuple(functions)
        self.workspace = workspace
        self.kept = tuple(kept)
        self.helper = CompileHelper(tuple(f for f in self.functions if f not in self.kept) if helped else ())
        self._kernel = None
        self._compiled_functions: tuple | None = None

    def get(self):
        kernel = self.compiled_chunk()
        self.compiled_functions()
        return kernel

    def compiled_chunk(self):
        """The chunk compiled (or loaded from numba's cache); a compile here starts the helper."""
        if self._kernel is None:
            with self.helper.start_on_cache_miss():
                self._kernel = self.chunk.get()
        return self._kernel

    def compiled_functions(self) -> tuple:
        """``functions`` compiled (or loaded from numba's cache, where the helper, waited for
        after ``kept`` are compiled here, put them), as the chunk takes them."""
        if self._compiled_functions is None:
            for function in self.kept:
                function.get()
            self.helper.join()
            self._compiled_functions = tuple(function.get() for function in self.functions)
        return self._compiled_functions

    def __call__(self, *args):
        kernel = self.compiled_chunk()
        head, tail = self.compiled_functions() + args[:self.at], args[self.at:]
        n_chunks = int(head[-1])
        if n_chunks < 1:
            name = getattr(self.chunk, "__name__", "the chunk kernel")
            raise ValueError(f"{name}: expected at least one chunk, got {n_chunks}")
        workers = max(1, min(n_chunks, numba.get_num_threads()))
        failure: list[BaseException] = []

        def share(worker: int) -> None:
            try:
                middle = () if self.workspace is None else (self.workspace(*args[:self.at]),)
                for c in range(worker, n_chunks, workers):
                    kernel(*head, c, *middle, *tail)
            except BaseException as exc:          # re-raised in the caller's thread
                failure.append(exc)

        threads = [threading.Thread(target=share, args=(w,), name=f"hybridstab-chunks-{w}", daemon=True)
                   for w in range(1, workers)]
        for thread in threads:
            thread.start()
        share(0)
        for thread in threads:
            thread.join()
        if failure:
            raise failure[0]
