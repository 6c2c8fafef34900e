"""Incremental results: tiles written to DIR/<name>.h5.partial, stop/kill at any moment, --resume.

The "slow" config is the planar normal form of §II over a window where most trajectories reach
the barriers' limit cycle and so run to the horizon: with a long t_max, 2-point tiles and one
thread, a run takes a couple of seconds, long enough to be interrupted mid-way by a subprocess
signal after polling the partial file's done count.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from hybridstab_cli.main import cli
from hybridstab.config import load_experiment
from hybridstab.outcomes import OUTCOME_NAMES
from hybridstab.io.partial import PartialFile, partial_path, read_partial_info
from hybridstab.surveys import run_to_file
from hybridstab.execution.tiles import tile_spans

from .conftest import stop_after, wait_for_partial_progress, write_yaml

DATASETS = ("outcome", "time_to_capture", "final_state", "final_mode", "switches", "steps")
SLOW_T_MAX = 3000.0


def nf_tree(t_max: float, name: str = "nfslow") -> dict:
    return {
        "name": name,
        "plant": {"model": "normal_form", "params": {"lambda1": 2.0, "lambda2": 1.0}},
        "controller": {"barriers": {"normal": [-1.0, 1.0], "levels": [-1.0, 1.0], "controls": [7.0, -7.0]}},
        "integrator": {"dt": 0.005, "t_max": t_max},
        "grid": {"axes": {"x1": {"min": -3.0, "max": 3.0, "n": 8}, "x2": {"min": -3.0, "max": 3.0, "n": 8}}},
        "classify": {"escape_radius": 50.0},
    }


@pytest.fixture(scope="module")
def slow(tmp_path_factory):
    """The slow config and its uninterrupted `hybridstab run` result (computed once, 2 threads)."""
    d = tmp_path_factory.mktemp("slow")
    cfg = write_yaml(d / "nfslow.yaml", nf_tree(SLOW_T_MAX))
    res = CliRunner().invoke(cli, ["run", str(cfg), "--out", str(d / "ref"), "--no-plot", "--quiet", "--threads", "2"])
    assert res.exit_code == 0, res.output
    return cfg, d / "ref" / "nfslow.h5"


@pytest.fixture
def quick(tmp_path):
    """A fast config (short horizon) for in-process interruption tests, and its reference result."""
    cfg = write_yaml(tmp_path / "nfq.yaml", nf_tree(20.0, name="nfq"))
    res = CliRunner().invoke(cli, ["run", str(cfg), "--out", str(tmp_path / "ref"), "--no-plot", "--threads", "1"])
    assert res.exit_code == 0, res.output
    return cfg, tmp_path / "ref" / "nfq.h5"


def assert_same_result(path, ref):
    with h5py.File(path, "r") as f, h5py.File(ref, "r") as g:
        for name in DATASETS:
            a, b = f["basin"][name][()], g["basin"][name][()]
            assert a.dtype == b.dtype and a.shape == b.shape, name
            np.testing.assert_array_equal(a, b, err_msg=name)
        for name in ("config", "config_sha256", "hybridstab_version"):
            assert f.attrs[name] == g.attrs[name]
        # the finished file has the contract layout: dimension scales, summary, no partial marker
        assert [[s.name for s in d.values()] for d in f["basin/outcome"].dims] == \
            [[s.name for s in d.values()] for d in g["basin/outcome"].dims]
        assert f["basin/outcome"].dims[0][0] == f["axes/x1"]
        assert "summary" in f.attrs and "partial" not in f.attrs and "progress" not in f
        assert list(f["basin/outcome"].attrs["names"]) == list(OUTCOME_NAMES)


# ----------------------------------------------------------------------------- in process


def test_tile_spans_cover_exactly_the_points_to_do():
    assert tile_spans(10, 4) == [(0, 4), (4, 8), (8, 10)]
    todo = np.array([1, 1, 0, 1, 1, 1, 1, 1, 0, 1], dtype=bool)
    assert tile_spans(10, 3, todo) == [(0, 2), (3, 6), (6, 8), (9, 10)]
    assert tile_spans(5, 2, np.zeros(5, dtype=bool)) == []


def test_interrupted_run_resumes_to_identical_outputs(tmp_path, quick):
    cfg, ref = quick
    out = tmp_path / "out"
    loaded = load_experiment(cfg)
    fr = run_to_file(loaded, out / "nfq.h5", threads=1, tile_size=5, should_stop=stop_after(4))
    assert fr.interrupted and fr.result is None and fr.done_points == 20
    assert not (out / "nfq.h5").exists() and partial_path(out / "nfq.h5").exists()
    # show says it is partial and how far it got, also when given the final name
    runner = CliRunner()
    shown = runner.invoke(cli, ["show", str(out / "nfq.h5")])
    assert shown.exit_code == 0, shown.output
    assert "PARTIAL" in shown.stdout and "20 of 64 points done" in shown.stdout and "--resume" in shown.stdout
    info = runner.invoke(cli, ["show", str(partial_path(out / "nfq.h5")), "--json"])
    assert info.exit_code == 0 and '"done_points": 20' in info.stdout
    # a plain run refuses to clobber the unfinished one
    again = runner.invoke(cli, ["run", str(cfg), "--out", str(out), "--no-plot"])
    assert again.exit_code == 2 and "--resume" in again.stderr
    # resume with another thread count and tile size: only the missing points are computed
    res = runner.invoke(cli, ["run", str(cfg), "--out", str(out), "--no-plot", "--resume", "--threads", "2",
                              "--tile-size", "7", "--json"])
    assert res.exit_code == 0, res.output
    assert '"resumed": true' in res.stdout and '"computed_points": 44' in res.stdout
    assert not partial_path(out / "nfq.h5").exists()
    assert_same_result(out / "nfq.h5", ref)


def test_resume_refuses_another_config_and_force_starts_over(tmp_path, quick):
    cfg, ref = quick
    out = tmp_path / "out"
    run_to_file(load_experiment(cfg), out / "nfq.h5", threads=1, tile_size=8, should_stop=stop_after(2))
    runner = CliRunner()
    other = runner.invoke(cli, ["run", str(cfg), "--out", str(out), "--resume", "--set", "integrator.t_max=19"])
    assert other.exit_code == 2
    assert "different config" in other.stderr and "config_sha256" in other.stderr
    assert partial_path(out / "nfq.h5").exists()          # untouched
    forced = runner.invoke(cli, ["run", str(cfg), "--out", str(out), "--force", "--no-plot"])
    assert forced.exit_code == 0, forced.output
    assert "discarded the partial result" in forced.stderr
    assert_same_result(out / "nfq.h5", ref)


def test_unflagged_tile_is_recomputed_after_a_torn_write(tmp_path, quick):
    """Data written but flags not (a kill between the two flushes), or garbage in a tile: recomputed."""
    cfg, ref = quick
    out = tmp_path / "out"
    h5 = out / "nfq.h5"
    run_to_file(load_experiment(cfg), h5, threads=1, tile_size=8, should_stop=stop_after(5))
    with h5py.File(partial_path(h5), "r+") as f:
        assert f["progress/done"][()].sum() == 40
        f["progress/done"][24:32] = 0                    # tile 3 "torn": flags never set ...
        f["basin/outcome"][24:32] = 3                    # ... over garbage
        f["basin/final_state"][24:32] = 1e300
        f["basin/outcome"][40:48] = 2                    # data of an unflagged tile, partly written
    res = CliRunner().invoke(cli, ["run", str(cfg), "--out", str(out), "--resume", "--no-plot", "--json"])
    assert res.exit_code == 0, res.output
    assert '"computed_points": 32' in res.stdout
    assert_same_result(h5, ref)


@pytest.mark.parametrize("tiling", ["spans", "gathered"])
def test_tile_writes_touch_only_raw_data_bytes(tmp_path, tiling):
    """After set-up, writing tiles never changes HDF5 metadata: only bytes inside dataset storage.

    This is what makes a kill -9 at any moment safe: the file's structure on disk is the one
    written (complete) at creation; a torn write can only leave stale raw bytes of points whose
    done flags are not set. The tiles are the two kinds a run writes: spans of consecutive points
    (written at a slice) and a refined grid's gathered points (written at increasing indices).
    """
    from hybridstab.points import PointResults
    from hybridstab.refine import index_tiles

    path = tmp_path / "x.h5.partial"
    pf = PartialFile.create(path, name="x", config_yaml="x: 1\n", config_sha256="0" * 64, grid_shape=(6, 5),
                            axes={"a": np.arange(6.0), "b": np.arange(5.0)}, state_names=("a", "b"),
                            state_units=("", ""), target=[0.0, 0.0], tile_size=4)
    pf.f.flush()
    ranges = []
    for group in ("basin", "progress"):
        for ds in pf.f[group].values():
            assert ds.chunks is None and ds.compression is None and ds.maxshape == ds.shape
            ranges.append((ds.id.get_offset(), ds.id.get_offset() + ds.id.get_storage_size()))
    before = path.read_bytes()
    if tiling == "spans":
        tiles = [slice(start, stop) for start, stop in tile_spans(30, 4)]
    else:                                      # every other point, then the rest
        tiles = index_tiles(np.r_[0:30:2], 4) + index_tiles(np.r_[1:30:2], 4)
    for where in tiles:
        k = np.arange(30)[where].size
        pf.write(where, PointResults(np.full(k, 1, np.int8), np.full(k, 2.5), np.full((k, 2), 7.0),
                                     np.full(k, 3, np.int32), np.full(k, 4, np.int32),
                                     np.full(k, 5, np.int64), np.full(k, 0, np.int8)),
                 compute_seconds=1.5)
        after = path.read_bytes()
        assert len(after) == len(before)                  # nothing allocated
        changed = np.flatnonzero(np.frombuffer(before, np.uint8) != np.frombuffer(after, np.uint8))
        outside = [int(i) for i in changed if not any(a <= i < b for a, b in ranges)]
        assert outside == [], f"metadata bytes changed at {outside[:10]}"
    pf.close()
    assert read_partial_info(path)["done_points"] == 30


# ----------------------------------------------------------------------------- subprocesses


def _start(cfg, out, *extra):
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.Popen([sys.executable, "-m", "hybridstab", "run", str(cfg), "--out", str(out), "--threads", "1",
                             "--tile-size", "2", "--no-plot", *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


@pytest.mark.parametrize("sig, code", [(signal.SIGKILL, -signal.SIGKILL), (signal.SIGINT, 130),
                                       (signal.SIGTERM, 143)], ids=["SIGKILL", "SIGINT", "SIGTERM"])
def test_signal_mid_run_then_resume_gives_identical_outputs(tmp_path, slow, sig, code):
    cfg, ref = slow
    out = tmp_path / "out"
    h5 = out / "nfslow.h5"
    partial = partial_path(h5)
    proc = _start(cfg, out)
    wait_for_partial_progress(proc, partial, at_least=20)
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == code, stderr
    assert not h5.exists() and partial.exists()
    done = read_partial_info(partial)["done_points"]
    assert 20 <= done < 64, done
    if sig != signal.SIGKILL:        # a clean stop: says how far it got and how to go on
        assert f"interrupted by {signal.Signals(sig).name} after {done} of 64 points" in stderr
        assert f"hybridstab run {cfg} --out {out} --resume" in stderr
    # the remainder, in this process (the kernel is compiled already)
    res = CliRunner().invoke(cli, ["run", str(cfg), "--out", str(out), "--resume", "--no-plot", "--json",
                                   "--threads", "2"])
    assert res.exit_code == 0, res.output
    assert f'"computed_points": {64 - done}' in res.stdout
    assert not partial.exists()
    assert_same_result(h5, ref)
