"""The garbage collector's threshold while numba compiles (``hybridstab.jit.FewerCollectionsWhileCompiling``):
raised for the compile, restored after it, also when the compile fails; off stays off."""

import gc

import numba
import pytest
from numba.core import event

from hybridstab import jit


class ThresholdsSeen(event.Listener):
    """The collector's first threshold at every compiler pass."""

    def __init__(self):
        self.seen = []

    def on_start(self, ev):
        self.seen.append(gc.get_threshold()[0])

    def on_end(self, ev):
        """Nothing: the threshold is read when a pass starts."""


def compile_fresh(body):
    """Compile a new function (no cache, so numba's front end runs) and record the thresholds."""
    listener = ThresholdsSeen()
    with event.install_listener("numba:run_pass", listener):
        body()
    return listener.seen


@pytest.fixture
def default_thresholds():
    saved = gc.get_threshold()
    gc.set_threshold(700, 10, 10)
    yield
    gc.set_threshold(*saved)


def test_compiles_at_the_raised_threshold_and_restores_it(default_thresholds):
    def add(a, b):
        return a + b

    seen = compile_fresh(lambda: numba.njit(add)(1.0, 2.0))
    assert seen and set(seen) == {jit.COMPILE_GC_THRESHOLD}
    assert gc.get_threshold() == (700, 10, 10)


def test_a_failed_compile_restores_the_threshold(default_thresholds):
    def bad(a):
        return a.no_such_attribute

    with pytest.raises(numba.core.errors.TypingError):
        compile_fresh(lambda: numba.njit(bad)(1.0))
    assert gc.get_threshold() == (700, 10, 10)


def test_collection_switched_off_stays_off():
    saved = gc.get_threshold()
    gc.set_threshold(0, 10, 10)
    try:
        def mul(a, b):
            return a * b

        seen = compile_fresh(lambda: numba.njit(mul)(2.0, 3.0))
        assert seen and set(seen) == {0}
        assert gc.get_threshold()[0] == 0
    finally:
        gc.set_threshold(*saved)
