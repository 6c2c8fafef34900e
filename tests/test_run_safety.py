"""What a run never does to files: remove a live run's partial file (even
with --force), publish damaged partial data, overwrite a figure without --force, leave an
interrupted write's temporaries behind forever, or fail on a --resume that has nothing to do."""

from __future__ import annotations

import json
import os
from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from hybridstab.config import load_experiment
from hybridstab.io.lock import lock_path, run_lock
from hybridstab.io.partial import PartialFile, partial_path
from hybridstab.surveys import run_survey, run_to_file
from hybridstab_cli.main import cli


def _interrupted(cfg, out, tiles: int = 2):
    asked = {"n": 0}

    def stop():
        asked["n"] += 1
        return asked["n"] > tiles

    fr = run_to_file(load_experiment(cfg), out, tile_size=5, should_stop=stop)
    assert fr.interrupted
    return partial_path(out)


def test_a_live_run_lock_keeps_force_away_from_its_files(tmp_path, tiny_pendulum_config):
    out = tmp_path / "o" / "tiny.h5"
    partial = _interrupted(tiny_pendulum_config, out)
    before = partial.read_bytes()
    with run_lock(out):                                  # another live run of the same output
        assert lock_path(out).read_text().strip() == str(os.getpid())
        res = CliRunner().invoke(cli, ["run", str(tiny_pendulum_config), "-o", str(out.parent), "--force"])
        assert res.exit_code == 1, res.output              # a run that cannot go on, not bad input
        assert f"pid {os.getpid()}" in res.output and "another live hybridstab run" in res.output
        assert partial.read_bytes() == before            # untouched
    assert not lock_path(out).exists()                   # the lock file goes with its run
    res = CliRunner().invoke(cli, ["run", str(tiny_pendulum_config), "-o", str(out.parent), "--resume", "-j"])
    assert res.exit_code == 0, res.output
    assert not lock_path(out).exists()


def test_damaged_done_points_are_recomputed_not_published(tmp_path, tiny_pendulum_config):
    out = tmp_path / "o" / "tiny.h5"
    partial = _interrupted(tiny_pendulum_config, out)
    exp = load_experiment(tiny_pendulum_config).experiment
    from hybridstab.problem import build_problem

    problem = build_problem(exp)
    checks = dict(n_targets=len(problem.target_names), n_modes=len(problem.levels) + int(problem.has_linear),
                  n_steps=problem.n_steps)
    pf = PartialFile.open(partial)
    try:
        assert pf.done_points == 10 and not pf.invalid_done(**checks).any()     # a genuine partial is valid
        first = int(np.flatnonzero(pf.done)[0])
    finally:
        pf.close()
    with h5py.File(partial, "r+") as f:                  # an outcome byte changed to 7
        f["basin/outcome"][first] = 7
    fr = run_to_file(load_experiment(tiny_pendulum_config), out, resume=True)
    assert any("impossible values" in n and n.startswith("1 points") for n in fr.notes), fr.notes
    fresh = run_survey(load_experiment(tiny_pendulum_config))
    for fld, array in fresh.points.items():
        np.testing.assert_array_equal(getattr(fr.result.points, fld.name), array)
    assert sum(fr.result.counts.values()) == fresh.outcome.size


def test_run_never_overwrites_a_figure_without_force(tmp_path, tiny_pendulum_config):
    out = tmp_path / "o"
    out.mkdir()
    (out / "tiny.png").write_bytes(b"not mine to overwrite")
    res = CliRunner().invoke(cli, ["run", str(tiny_pendulum_config), "-o", str(out)])
    assert res.exit_code == 2 and "tiny.png already exists" in res.output
    assert (out / "tiny.png").read_bytes() == b"not mine to overwrite" and not (out / "tiny.h5").exists()
    ok = CliRunner().invoke(cli, ["run", str(tiny_pendulum_config), "-o", str(out), "--no-plot"])
    assert ok.exit_code == 0 and (out / "tiny.png").read_bytes() == b"not mine to overwrite"


def test_stale_temporaries_of_an_interrupted_write_are_removed(tmp_path, tiny_pendulum_config):
    out = tmp_path / "o"
    out.mkdir()
    stale = [out / ".tiny.h5.partial.ab12cd.tmp", out / ".tiny.h5.x9y8z7.tmp"]
    other = out / ".other.h5.partial.ab12cd.tmp"            # another run's: not ours to remove
    for p in (*stale, other):
        p.write_bytes(b"\0" * 1000)
    res = CliRunner().invoke(cli, ["run", str(tiny_pendulum_config), "-o", str(out), "--no-plot", "-j"])
    assert res.exit_code == 0, res.output
    assert not any(p.exists() for p in stale) and other.exists()
    assert "a temporary left by an interrupted run" in res.stderr


def test_resume_of_a_finished_result_is_a_no_op(tmp_path, tiny_pendulum_config):
    out = tmp_path / "o"
    first = CliRunner().invoke(cli, ["run", str(tiny_pendulum_config), "-o", str(out), "-j"])
    assert first.exit_code == 0, first.output
    h5_bytes, png_bytes = (out / "tiny.h5").read_bytes(), (out / "tiny.png").read_bytes()
    again = CliRunner().invoke(cli, ["run", str(tiny_pendulum_config), "-o", str(out), "--resume", "-j"])
    assert again.exit_code == 0, again.output
    doc = json.loads(again.stdout)
    assert doc["computed_points"] == 0 and doc["counts"] == json.loads(first.stdout)["counts"]
    assert "already complete" in again.stderr
    assert (out / "tiny.h5").read_bytes() == h5_bytes and (out / "tiny.png").read_bytes() == png_bytes
    other = CliRunner().invoke(cli, ["run", str(tiny_pendulum_config), "-o", str(out), "--resume",
                                     "--set", "integrator.t_max=4.0"])
    assert other.exit_code == 2 and "already exists" in other.output


@pytest.mark.parametrize("damage", ["target", "time", "steps"])
def test_each_kind_of_impossible_value_is_caught(tmp_path, tiny_pendulum_config, damage):
    out = tmp_path / "o" / "tiny.h5"
    partial = _interrupted(tiny_pendulum_config, out, tiles=1)
    with h5py.File(partial, "r+") as f:
        done = np.flatnonzero(f["progress/done"][()])
        i = int(done[0])
        if damage == "target":
            f["basin/target"][i] = 5 if f["basin/outcome"][i] == 0 else 0
        elif damage == "time":
            f["basin/time_to_capture"][i] = 1.0 if f["basin/outcome"][i] != 0 else np.nan
        else:
            f["basin/steps"][i] = -3
    pf = PartialFile.open(partial)
    try:
        bad = pf.invalid_done(n_targets=1, n_modes=7, n_steps=500)
    finally:
        pf.close()
    assert np.flatnonzero(bad).tolist() == [i]


@pytest.mark.parametrize("args, message", [
    (["run", "{cfg}", "--set", "integrator.t_max=1e308", "--set", "integrator.dt=1e-300"], "at most 1e+12 RK4 steps"),
    (["run", "{cfg}", "--set", "name=" + "n" * 300], "key name"),
    (["trajectory", "{cfg}", "--x0", "3,3,0,0", "--t-max", "1e9"], "GiB"),
    (["bound", "inf"], "from 1.01 to 10000"),
    (["bound", "1.0000001"], "got 1.0000001"),
    (["bound", "1e10"], "from 1.01 to 10000"),
])
def test_absurd_sizes_are_refused_in_one_paragraph(tmp_path, tiny_pendulum_config, args, message):
    args = [a.replace("{cfg}", str(tiny_pendulum_config)) for a in args]
    res = CliRunner().invoke(cli, [*args, *(["-o", str(tmp_path / "o")] if args[0] == "run" else [])])
    assert res.exit_code == 2, res.output
    assert message in res.output and "Traceback" not in res.output
    assert not (tmp_path / "o").exists()


def test_configs_are_read_only_from_small_regular_files(tmp_path, tiny_pendulum_config):
    big = tmp_path / "big.yaml"
    big.write_text("name: x\n" + "# padding\n" * 120_000)
    folder_plant = tmp_path / "plant.yaml"
    folder_plant.mkdir()
    included = tmp_path / "inc.yaml"
    included.write_text(tiny_pendulum_config.read_text().replace("plant: ", "plant: plant.yaml #", 1))
    for path, message in ((tmp_path, "is a directory"), (included, "plant.yaml is not a regular file"),
                          (big, "bytes; a config is read only up to")):
        res = CliRunner().invoke(cli, ["run", str(path), "-o", str(tmp_path / "o")])
        assert res.exit_code == 2 and message in res.output, res.output
    if os.path.exists("/dev/zero"):
        res = CliRunner().invoke(cli, ["run", "/dev/zero", "-o", str(tmp_path / "o")])
        assert res.exit_code == 2 and "not a regular file" in res.output
        res = CliRunner().invoke(cli, ["check", "--baselines", "/dev/zero"])
        assert res.exit_code == 2 and "not a regular file" in res.output
    res = CliRunner().invoke(cli, ["run", str(tiny_pendulum_config), "-o", str(tmp_path / "o"),
                                   "--set", "grid.axes.q1.n=20000", "--set", "grid.axes.q2.n=20000"])
    assert res.exit_code == 2 and "at most 1e+08 grid points" in res.output
    res = CliRunner().invoke(cli, ["sweep", str(tiny_pendulum_config), "--vary", "integrator.dt=" + ",".join(
        f"0.0{k:04d}" for k in range(1, 120)), "--vary", "classify.escape_radius=" + ",".join(
        str(10 + k) for k in range(100)), "-o", str(tmp_path / "o")])
    assert res.exit_code == 2 and "11900 combinations" in res.output
    assert not (tmp_path / "o").exists()


def test_messages_blame_the_flag_that_caused_them(tmp_path, tiny_pendulum_config):
    res = CliRunner().invoke(cli, ["run", str(tiny_pendulum_config), "--set", "foo.bar=1", "-o", str(tmp_path)])
    assert res.exit_code == 2 and res.output.startswith("error: --set foo.bar: key foo: unknown key")
    res = CliRunner().invoke(cli, ["trajectory", str(tiny_pendulum_config), "--x0", "3,3,0,0", "--t-max", "-1"])
    assert res.exit_code == 2 and "--t-max: expected a finite horizon > 0" in res.output and "--set" not in res.output


def test_an_included_file_that_does_not_validate_is_named_not_echoed(tmp_path, tiny_pendulum_config):
    secret = tmp_path / "credentials.yaml"
    secret.write_text("poles: hunter2-secret-token\nfeatures: sine\n")
    text = tiny_pendulum_config.read_text()
    cfg = tmp_path / "leak.yaml"
    import yaml

    tree = yaml.safe_load(text)
    tree["controller"]["linear"] = str(secret)
    cfg.write_text(yaml.safe_dump(tree))
    res = CliRunner().invoke(cli, ["run", str(cfg), "-o", str(tmp_path / "o")])
    assert res.exit_code == 2 and str(secret) in res.output
    assert "hunter2" not in res.output


def test_io_mistakes_are_one_paragraph_errors(tmp_path, tiny_pendulum_config):
    import shutil

    (tmp_path / "afile").write_text("x")
    for out, message in ((tmp_path / "afile" / "sub", "afile is a file, so it cannot"), (tmp_path / "afile", "is a file")):
        res = CliRunner().invoke(cli, ["run", str(tiny_pendulum_config), "-o", str(out)])
        assert res.exit_code == 2 and message in res.output and "Traceback" not in res.output, res.output
    out = tmp_path / "o" / "tiny.h5"
    partial = _interrupted(tiny_pendulum_config, out)
    with h5py.File(partial, "r+") as f:               # done flags over a point without an outcome
        flags = f["progress/done"][()]
        i = int(np.flatnonzero(flags == 0)[0])
        f["progress/done"][i] = 1
    res = CliRunner().invoke(cli, ["show", str(partial)])
    assert res.exit_code == 0 and "1 points flagged done hold no valid outcome" in res.output
    done = CliRunner().invoke(cli, ["run", str(tiny_pendulum_config), "-o", str(out.parent), "--resume", "-j"])
    assert done.exit_code == 0 and json.loads(done.stdout)["n_points"] == 20
    bad = tmp_path / "bad.h5"
    shutil.copy(out, bad)
    with h5py.File(bad, "r+") as f:
        f.attrs["summary"] = "{not json"
    res = CliRunner().invoke(cli, ["show", str(bad)])
    assert res.exit_code == 2 and "not a valid hybridstab result file" in res.output
    baselines = tmp_path / "b.yaml"
    baselines.write_text(f"format: hybridstab-baselines/1\nbaselines:\n- config: {tiny_pendulum_config}\n"
                         "  resolution: 3\n  n_points: abc\n  counts: {captured: 9}\n")
    res = CliRunner().invoke(cli, ["check", "--baselines", str(baselines)])
    assert res.exit_code == 2 and "key n_points: expected a positive integer" in res.output


def test_long_horizons_get_smaller_tiles_so_a_stop_is_answered_soon():
    from hybridstab.execution.tiles import DEFAULT_TILE, TILE_STEP_BUDGET, default_tile_size

    assert default_tile_size(30_000) == DEFAULT_TILE == 8192           # the paper's horizon: unchanged
    assert default_tile_size(1_000_000) == int(TILE_STEP_BUDGET // 1_000_000) == 2000
    assert default_tile_size(10 ** 11) == 64                            # never below one lane block
    assert default_tile_size(1_000_000) * 1_000_000 <= TILE_STEP_BUDGET


def _disk_grid(tmp_path, name: str, *, dt: float, t_max: float, n: int, fixed_y: bool = False) -> Path:
    """The unit-disk flow (configs/examples/unit_disk_sample.yaml) on a grid: captured inside the
    circle, escaped outside, bounded on it (a circle of equilibria)."""
    import yaml

    from .conftest import REPO, write_yaml

    tree = yaml.safe_load((REPO / "configs" / "examples" / "unit_disk_sample.yaml").read_text())
    del tree["sample"]
    tree["name"] = name
    tree["integrator"] = {"dt": dt, "t_max": t_max}
    axes = {"x": {"min": -1.0 if fixed_y else -1.25, "max": 1.0 if fixed_y else 1.25, "n": n}}
    if not fixed_y:
        axes["y"] = {"min": -1.25, "max": 1.25, "n": n}
    tree["grid"] = {"axes": axes, **({"fixed": {"y": 0.0}} if fixed_y else {})}
    return write_yaml(tmp_path / f"{name}.yaml", tree)


@pytest.mark.parametrize("kernel, n, dt", [("lanes", 25, 1e-5), ("reference", 13, 1e-4)])
def test_a_stop_request_reaches_into_a_running_tile(tmp_path, kernel, n, dt):
    """One tile (seconds of work, many times the progress poll even on a fast CPU); stop once some
    points are finished: those are kept, the rest are computed on resume, and the result is the
    uninterrupted one."""
    cfg = _disk_grid(tmp_path, "stopdisk", dt=dt, t_max=40.0, n=n)
    loaded = load_experiment(cfg, [f"integrator.kernel={kernel}"])
    finished = []
    fr = run_to_file(loaded, tmp_path / "a" / "stopdisk.h5", tile_size=n * n, threads=1, progress=finished.append,
                     should_stop=lambda: bool(finished))
    assert fr.interrupted and 0 < fr.done_points < n * n, fr.done_points
    assert fr.done_points == sum(finished)
    pf = PartialFile.open(fr.partial)
    try:
        p = pf.read_points()
        assert (p.outcome[pf.done] >= 0).all() and (p.outcome[~pf.done] == -1).all()
    finally:
        pf.close()
    fr2 = run_to_file(loaded, tmp_path / "a" / "stopdisk.h5", resume=True, threads=1)
    assert fr2.resumed and fr2.computed_points == n * n - fr.done_points
    ref = run_survey(loaded, threads=2)
    for field, got in fr2.result.points.items():
        np.testing.assert_array_equal(got, getattr(ref.points, field.name), err_msg=field.name)


def test_sigint_stops_a_tile_of_endless_trajectories(tmp_path):
    """A tile of 10^9-step trajectories (two points sit on the circle of equilibria): SIGINT ends
    the run in seconds (exit 130) instead of hours, keeping the points already finished."""
    import signal
    import subprocess
    import sys
    import time

    from hybridstab.io.lock import lock_path
    from hybridstab.io.partial import read_partial_info

    cfg = _disk_grid(tmp_path, "endless", dt=1e-3, t_max=1e6, n=5, fixed_y=True)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "hybridstab", "run", str(cfg), "--out", str(out), "--no-plot",
                             "--threads", "1"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        t0 = time.monotonic()
        while not lock_path(out / "endless.h5").exists():
            assert proc.poll() is None and time.monotonic() - t0 < 60, proc.communicate()
            time.sleep(0.05)
        time.sleep(3.0)                 # into the tile (kernel loaded, the short trajectories over)
        proc.send_signal(signal.SIGINT)
        t_signal = time.monotonic()
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 130, err
        assert time.monotonic() - t_signal < 10
    finally:
        proc.kill()                     # never leave an endless run behind
        proc.wait()
    info = read_partial_info(partial_path(out / "endless.h5"))
    assert info["n_points"] == 5 and info["done_points"] <= 3        # x = -0.5, 0, 0.5 are captured early


def _without_permission_override() -> list[str]:
    """A command prefix under which file permissions hold: root bypasses them through its
    CAP_DAC_OVERRIDE capability, which setpriv drops (for anyone else, nothing is needed)."""
    import shutil

    if os.geteuid() != 0:
        return []
    if shutil.which("setpriv") is None:
        pytest.skip("running as root without setpriv (util-linux): permissions cannot be made to hold")
    caps = "-dac_override,-dac_read_search"
    return ["setpriv", f"--inh-caps={caps}", f"--bounding-set={caps}"]


@pytest.mark.parametrize("command", ["run", "check-update"])
def test_read_only_folders_are_one_line_errors(tmp_path, tiny_pendulum_config, command):
    """A folder the user may not write to, with the file system's permissions in force: `run`
    refuses its --out before any work (bad input, exit 2); `check --update` fails writing the
    baselines file (an I/O failure, exit 1). One line naming the folder, no traceback, nothing
    written."""
    import subprocess
    import sys

    folder = tmp_path / "read_only"
    folder.mkdir()
    if command == "run":
        args = ["run", str(tiny_pendulum_config), "--out", str(folder), "--no-plot"]
    else:
        args = ["check", "--baselines", str(folder / "baselines.yaml"), "--update", str(tiny_pendulum_config),
                "--resolution", "3"]
    folder.chmod(0o500)
    try:
        proc = subprocess.run([*_without_permission_override(), sys.executable, "-m", "hybridstab", *args],
                              capture_output=True, text=True, timeout=300)
    finally:
        folder.chmod(0o700)
    assert proc.returncode == (2 if command == "run" else 1), proc.stderr
    assert "Traceback" not in proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
    said = "--out" if command == "run" else "Permission denied"
    assert len(lines) == 1 and str(folder) in lines[0] and said in lines[0], proc.stderr
    assert list(folder.iterdir()) == []


@pytest.mark.parametrize("which", ["h5", "png"])
def test_an_output_name_that_is_a_directory_is_refused_before_any_work(tmp_path, tiny_pendulum_config, which):
    out = tmp_path / "out"
    (out / f"tiny.{which}").mkdir(parents=True)
    res = CliRunner().invoke(cli, ["run", str(tiny_pendulum_config), "--out", str(out), "--force"])
    assert res.exit_code == 2, res.output
    assert f"tiny.{which} is a directory" in res.stderr and "Traceback" not in res.output
    assert [p.name for p in out.iterdir()] == [f"tiny.{which}"]              # nothing computed, nothing written


def test_saving_a_result_never_replaces_a_live_runs_output(tmp_path, tiny_pendulum_config):
    import hybridstab as hs
    from hybridstab.errors import RunLockedError

    result = hs.survey(tiny_pendulum_config)
    out = tmp_path / "o" / "tiny.h5"
    result.save(out)
    before = out.read_bytes()
    with run_lock(out):                                  # a live run of that output
        with pytest.raises(RunLockedError, match="another live hybridstab run"):
            result.save(out, force=True)
        assert out.read_bytes() == before
    assert not lock_path(out).exists()
    result.save(out, force=True)                         # with no live run, --force replaces it
    assert hs.open_result(out).counts == result.counts


def test_a_sweep_never_replaces_a_live_runs_output(tmp_path, tiny_pendulum_config):
    from hybridstab.errors import RunLockedError
    from hybridstab.workflows.sweep import run_sweep

    live = tmp_path / "tiny_sweep" / "000.h5"
    live.parent.mkdir()
    live.write_bytes(b"a live run's file")
    with run_lock(live):
        with pytest.raises(RunLockedError):
            run_sweep(tiny_pendulum_config, ["integrator.t_max=4,5"], save_dir=tmp_path)
        assert live.read_bytes() == b"a live run's file"
    sweep = run_sweep(tiny_pendulum_config, ["integrator.t_max=4,5"], save_dir=tmp_path)
    assert [Path(row.output).name for row in sweep.rows] == ["000.h5", "001.h5"]
