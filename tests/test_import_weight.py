"""Start-up cost: what the CLI and a survey run import (each check in a fresh interpreter)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from .conftest import PAPER_CONFIGS, REPO


def _modules_after(code: str) -> set[str]:
    """The modules in sys.modules after running ``code`` in a fresh interpreter from the repo root."""
    script = code + "\nimport json, sys\nprint(json.dumps(sorted(sys.modules)))\n"
    proc = subprocess.run([sys.executable, "-c", script], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return set(json.loads(proc.stdout.strip().splitlines()[-1]))


def test_cli_import_is_light():
    """``hybridstab --help`` (and a bad command line) need click only, not the library's numerics."""
    mods = _modules_after("import hybridstab_cli.main")
    heavy = {"numba", "numpy", "scipy", "h5py", "matplotlib", "pydantic", "hybridstab.config",
             "hybridstab.io.results"}
    assert not heavy & mods


def test_survey_run_does_not_import_scipy_optimize():
    """Gains (poles) and ``normal: auto`` of the paper's hybrid config need no scipy.optimize / special."""
    mods = _modules_after(
        "from hybridstab.config import load_experiment\n"
        "from hybridstab.problem import build_problem\n"
        "import hybridstab.workflows.run, hybridstab.surveys, hybridstab.io.results\n"
        f"build_problem(load_experiment({str(PAPER_CONFIGS / 'double_pendulum_hybrid.yaml')!r}).experiment)\n")
    assert "hybridstab.design.gains" in mods and "hybridstab.design.normal_form" in mods
    assert not {"scipy.optimize", "scipy.special"} & mods


def test_design_package_exports_every_name():
    """``hybridstab.design.__all__`` lists exactly its public functions and classes, each defined in
    one of its modules (a name added without listing it, or listed but gone, fails)."""
    import inspect

    from hybridstab import design

    public = {n for n, obj in vars(design).items() if not n.startswith("_") and not inspect.ismodule(obj)}
    assert set(design.__all__) == public
    for name in design.__all__:
        assert getattr(design, name).__module__.startswith("hybridstab.design."), name


@pytest.mark.parametrize("n", range(1, 9))
def test_pole_mismatch_matches_linear_sum_assignment(n):
    from scipy.optimize import linear_sum_assignment

    from hybridstab.design.gains import _pole_mismatch

    rng = np.random.default_rng(n)
    for _ in range(50):
        achieved = rng.normal(size=n) + 1j * rng.normal(size=n)
        wanted = rng.normal(size=n) + 1j * rng.normal(size=n)
        cost = np.abs(achieved[:, None] - wanted[None, :])
        rows, cols = linear_sum_assignment(cost)
        assert _pole_mismatch(achieved, wanted) == float(cost[rows, cols].max())
