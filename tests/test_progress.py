"""Progress within a tile: the kernels release the GIL and a thread counts the outcomes written."""

from __future__ import annotations

import numpy as np

import hybridstab.kernel as kernel
from hybridstab.config import load_experiment
from hybridstab.surveys import run_survey

from .conftest import PAPER_CONFIGS


def test_progress_advances_within_one_tile_and_adds_up(monkeypatch):
    monkeypatch.setattr(kernel, "PROGRESS_POLL_SECONDS", 0.005)
    loaded = load_experiment(PAPER_CONFIGS / "double_pendulum_hybrid.yaml",
                             ["grid.axes.q1.n=31", "grid.axes.q2.n=31"])
    calls = []
    watched = run_survey(loaded, progress=calls.append)            # 961 points: one tile
    assert sum(calls) == 961 and len(calls) > 1 and all(k > 0 for k in calls)
    plain = run_survey(loaded)
    for f, array in plain.points.items():
        np.testing.assert_array_equal(getattr(watched.points, f.name), array)
