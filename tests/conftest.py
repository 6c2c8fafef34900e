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


def assert_same_datasets(path_a, path_b, skip_attrs=("summary", "created", "wall_seconds", "threads")) -> None:
    """Every dataset (values, dtype, shape) and every attribute but ``skip_attrs`` (how and when it ran: timings, threads and
    the creation stamp) of two HDF5 files are equal, in every group."""
    import h5py
    import numpy as np

    with h5py.File(path_a, "r") as a, h5py.File(path_b, "r") as b:
        names_a, names_b = [], []
        a.visit(names_a.append)
        b.visit(names_b.append)
        assert sorted(names_a) == sorted(names_b)
        for name in ["/", *names_a]:
            x, y = a[name], b[name]
            if isinstance(x, h5py.Dataset):
                assert x.dtype == y.dtype and x.shape == y.shape, name
                np.testing.assert_array_equal(x[()], y[()], err_msg=name)
            keys = sorted(k for k in x.attrs if k not in skip_attrs and not k.startswith(("DIMENSION_LIST", "REFERENCE_LIST")))
            assert keys == sorted(k for k in y.attrs if k not in skip_attrs and not k.startswith(("DIMENSION_LIST", "REFERENCE_LIST"))), name
            for k in keys:
                np.testing.assert_array_equal(x.attrs[k], y.attrs[k], err_msg=f"{name} attribute {k}")


def stop_after(k: int):
    """A ``should_stop`` that says stop from its (k + 1)-th call on."""
    calls = {"n": 0}

    def should_stop():
        calls["n"] += 1
        return calls["n"] > k

    return should_stop


def wait_for_partial_progress(proc, partial, at_least: int, timeout: float = 120.0) -> int:
    """Wait until the partial file of the running ``proc`` flags ``at_least`` points done; return
    the count (the test fails if the run ends first or nothing moves within ``timeout``)."""
    import time

    from hybridstab.io.partial import read_partial_info

    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if proc.poll() is not None:
            pytest.fail(f"run ended before it could be interrupted: {proc.communicate()}")
        if partial.exists():
            try:
                done = read_partial_info(partial)["done_points"]
            except Exception:       # noqa: BLE001 - a file being written or replaced; look again
                done = 0
            if done >= at_least:
                return done
        time.sleep(0.01)
    proc.kill()
    pytest.fail("no progress in the partial file")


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


def run_doc_example(page: Path, heading: str, tmp_path: Path, monkeypatch):
    """Run the first ```python block under ``## heading`` of ``page`` (README.md or a docs page)
    as a doctest in ``tmp_path`` (with a copy of configs/); the doctest runner, for its counts."""
    import doctest
    import re
    import shutil

    block = re.search(rf"## {re.escape(heading)}\n.*?```python\n(.*?)```", page.read_text(), re.S)
    assert block, f"{page.name} has no python block under '## {heading}'"
    shutil.copytree(REPO / "configs", tmp_path / "configs")
    monkeypatch.chdir(tmp_path)
    test = doctest.DocTestParser().get_doctest(block.group(1), {}, page.stem, str(page.relative_to(REPO)), 0)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    runner.run(test)
    return runner
