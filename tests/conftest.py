"""Shared test helpers: build experiments from plain dicts, small problems, a results folder."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml

from hybridstab.config import _Sources, validate_tree
from hybridstab.problem import build_problem

REPO = Path(__file__).resolve().parents[1]
PAPER_CONFIGS = REPO / "configs" / "paper"


def experiment(tree: dict, **overrides):
    """Validate ``tree`` (with top-level keys replaced by ``overrides``) into an Experiment."""
    tree = copy.deepcopy(tree)
    tree.update(overrides)
    return validate_tree(tree, _Sources("<test>"))


def problem(tree: dict, **overrides):
    return build_problem(experiment(tree, **overrides))


def linear_tree(a=(0.0, 1.0, -1.0, 0.0), b=(0.0, 1.0), **extra) -> dict:
    """A linear_2d experiment skeleton (A row-major, b) with a 1-axis grid."""
    tree = {
        "name": "lin",
        "plant": {"model": "linear_2d", "params": dict(zip(("a11", "a12", "a21", "a22", "b1", "b2"), (*a, *b)))},
        "integrator": {"dt": 0.01, "t_max": 1.0},
        "grid": {"axes": {"x1": {"min": -1.0, "max": 1.0, "n": 3}}},
    }
    tree.update(extra)
    return tree


def write_yaml(path: Path, data) -> Path:
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.fixture
def tiny_pendulum_config(tmp_path) -> Path:
    """A 5 x 4 literal-barrier pendulum run with a short horizon, self-contained in tmp_path."""
    tree = yaml.safe_load((PAPER_CONFIGS / "double_pendulum_literal.yaml").read_text())
    for key in ("plant",):
        tree[key] = str((PAPER_CONFIGS / tree[key]).resolve())
    for key in ("linear", "barriers"):
        tree["controller"][key] = str((PAPER_CONFIGS / tree["controller"][key]).resolve())
    tree["name"] = "tiny"
    tree["integrator"]["t_max"] = 5.0
    tree["grid"]["axes"] = {"q1": {"min": 2.9, "max": 3.3, "n": 5}, "q2": {"min": 2.9, "max": 3.3, "n": 4}}
    return write_yaml(tmp_path / "tiny.yaml", tree)
