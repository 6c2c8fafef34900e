"""The helper process of a first run's compile (``hybridstab.kernel.compile_helper``): when it may
start, what it runs, that it starts only on a compile (a miss of numba's cache), that an
interrupted wait kills it, and that a helper that fails leaves the compile to the process itself,
with the same results. The cold start with a helper that succeeds is checked in test_cache.py."""

import json
import os
import subprocess
import sys
import textwrap

import numba
import pytest

from hybridstab.kernel import compile_helper, engine
from hybridstab.kernel.compile_helper import CompileHelper, helper_allowed, helper_environment

from .conftest import REPO


def test_allowed_with_two_cores_unless_switched_off(monkeypatch):
    monkeypatch.delenv(compile_helper.HELPER_VARIABLE, raising=False)
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1})
    assert helper_allowed()
    monkeypatch.setenv(compile_helper.HELPER_VARIABLE, "0")
    assert not helper_allowed()
    monkeypatch.setenv(compile_helper.HELPER_VARIABLE, "1")
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {3})
    assert not helper_allowed()


def test_the_helper_compiles_this_package_for_this_target():
    env = helper_environment()
    assert env["PYTHONPATH"].split(os.pathsep)[0] == str(REPO)
    if numba.config.CPU_FEATURES:
        assert env["NUMBA_CPU_FEATURES"] == numba.config.CPU_FEATURES
    helper = CompileHelper((engine.refill_lanes, engine.settle_lanes))
    assert helper.command() == [sys.executable, "-m", "hybridstab.kernel.compile_helper", "hybridstab.kernel.engine",
                                "refill_lanes", "settle_lanes"]


class Recorded:
    """A stand-in for a ``lazy_njit`` function (the helper reads only its ``py_func``)."""

    def __init__(self, function):
        self.py_func = function


def _fresh_compile():
    def twice(a):
        return 2.0 * a

    assert numba.njit(twice)(1.5) == 3.0


def _marking_helper(monkeypatch, mark):
    """A helper whose process appends a line to the file ``mark`` (instead of compiling)."""
    monkeypatch.delenv(compile_helper.HELPER_VARIABLE, raising=False)
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1})
    helper = CompileHelper((Recorded(_fresh_compile),))
    code = f"open({str(mark)!r}, 'a').write('ran\\n')"
    monkeypatch.setattr(helper, "command", lambda: [sys.executable, "-c", code])
    return helper


def test_a_compile_starts_the_helper_once(monkeypatch, tmp_path):
    mark = tmp_path / "mark"
    helper = _marking_helper(monkeypatch, mark)
    with helper.start_on_cache_miss():
        _fresh_compile()
        _fresh_compile()
    with helper.start_on_cache_miss():
        _fresh_compile()
    assert helper.join() == 0
    assert mark.read_text() == "ran\n"


def test_no_compile_no_helper(monkeypatch, tmp_path):
    mark = tmp_path / "mark"
    helper = _marking_helper(monkeypatch, mark)
    compiled = numba.njit(lambda a: a + 1.0)
    compiled(1.0)
    with helper.start_on_cache_miss():
        assert compiled(2.0) == 3.0           # compiled before: no compile here
    assert helper.join() is None and helper.process is None
    assert not mark.exists()


def test_an_interrupted_wait_kills_the_helper(monkeypatch):
    helper = _marking_helper(monkeypatch, "unused")
    monkeypatch.setattr(helper, "command", lambda: [sys.executable, "-c", "import time; time.sleep(120)"])
    helper.start()
    process = helper.process
    wait = process.wait
    calls = []

    def interrupted_once(timeout=None):
        calls.append(timeout)
        if len(calls) == 1:
            raise KeyboardInterrupt
        return wait(timeout)

    monkeypatch.setattr(process, "wait", interrupted_once)
    with pytest.raises(KeyboardInterrupt):
        helper.join()
    assert process.poll() is not None and process.returncode != 0


FAILING_HELPER = textwrap.dedent("""
    import json, sys
    import numpy as np
    from numba.core import event
    from hybridstab.kernel import compile_helper, engine, run_batch
    from hybridstab.problem import build_problem
    from tests.conftest import experiment, linear_tree
    compile_helper.CompileHelper.command = lambda self: [sys.executable, "-c", "raise SystemExit(3)"]
    compile_helper.helper_allowed = lambda: True        # a helper starts, however many cores
    exp = experiment(linear_tree(controller={"linear": {"gains": [-1.0, -1.0]}}))
    import dataclasses
    pb = build_problem(exp)
    x0 = np.array([[0.3, -0.2], [1.5, 0.5], [-2.0, 1.0], [0.0, 0.0], [9.0, 9.0]])
    recorder = event.RecordingListener()
    event.register("numba:compile", recorder)
    lanes = run_batch(dataclasses.replace(pb, kernel="lanes"), x0)
    event.unregister("numba:compile", recorder)
    compiled = sorted({ev.data["dispatcher"].py_func.__name__ for _, ev in recorder.buffer
                       if ev.is_start and hasattr(ev.data["dispatcher"], "py_func")})
    reference = run_batch(dataclasses.replace(pb, kernel="reference"), x0)
    same = all(np.array_equal(a, b, equal_nan=True) for (_, a), (_, b) in zip(lanes.items(), reference.items()))
    print(json.dumps({"helper": engine.sweep_lanes.helper.process.returncode, "compiled": compiled,
                      "same": bool(same), "outcomes": lanes.outcome.tolist()}))
""")


@pytest.mark.slow
def test_a_failing_helper_leaves_the_compile_to_this_process(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    env.pop(compile_helper.HELPER_VARIABLE, None)
    out = subprocess.run([sys.executable, "-c", FAILING_HELPER], cwd=REPO, env=env, capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["helper"] == 3
    assert {"sweep_lanes_chunk", "refill_lanes", "settle_lanes"} <= set(got["compiled"])
    assert got["same"], got
    assert len(got["outcomes"]) == 5 and min(got["outcomes"]) >= 0
