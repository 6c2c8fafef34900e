"""Config -> kernel arrays: gains from poles, the auto switching normal, radii."""

import math

import numpy as np

from hybridstab.config import load_experiment
from hybridstab.problem import build_problem

from .conftest import PAPER_CONFIGS

LITERAL = PAPER_CONFIGS / "double_pendulum_literal.yaml"


def test_gains_from_the_paper_poles():
    pb = build_problem(load_experiment(LITERAL).experiment)
    np.testing.assert_allclose(pb.gains, [-3.395, 2.416, -1.1, 1.2595], atol=5e-5)   # docs/paper.md, fact 4


def test_auto_normal_is_the_normal_form_switching_function():
    """docs/paper.md, fact 5: the paper's h = (X2 - X1)/6, so the auto normal (h = X2 - X1) is 6 h."""
    pb = build_problem(load_experiment(LITERAL, ["controller.barriers.normal=auto"]).experiment)
    np.testing.assert_allclose(pb.normal, 6 * np.array([0.25, -0.25, 1 / 12, -1 / 6]), atol=1e-8)


def test_radii_and_modes():
    pb = build_problem(load_experiment(LITERAL).experiment)
    assert (pb.enter_r2, pb.exit_r2, pb.has_linear) == (0.002, 0.005, True)
    lin = build_problem(load_experiment(PAPER_CONFIGS / "double_pendulum_linear.yaml").experiment)
    assert lin.enter_r2 == math.inf and lin.levels.size == 0          # linear law everywhere
    nf = build_problem(load_experiment(PAPER_CONFIGS / "normal_form.yaml").experiment)
    assert not nf.has_linear and nf.enter_r2 < 0                      # never enters a linear patch
