"""Files and data safety under hostile input: what ``--force`` may replace, names that would
collide with (or escape) the result's own HDF5 layout, the lock ``verify`` shares with ``run``,
and a final write that fails (a full disk) without losing the computed points."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest
import yaml
from click.testing import CliRunner

from hybridstab_cli.main import cli

#: a linear plant (harmonic oscillator with a linear controller): quick to compile and to run
LINEAR_PLANT = {"model": "linear_2d",
                "params": {"a11": 0.0, "a12": 1.0, "a21": -1.0, "a22": 0.0, "b1": 0.0, "b2": 1.0}}


def linear_config(folder: Path, name: str = "lin", axes: dict | None = None, **extra) -> Path:
    """A tiny linear_2d survey config ``folder/<name>.yaml`` (3 points over x1 by default)."""
    tree = {"name": name, "plant": LINEAR_PLANT, "integrator": {"dt": 0.05, "t_max": 0.5},
            "grid": {"axes": axes or {"x1": {"min": -1.0, "max": 1.0, "n": 3}}}, **extra}
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(tree, sort_keys=False))
    return path


def invoke(*args: str):
    return CliRunner().invoke(cli, [str(a) for a in args])


def stored_result(tmp_path: Path) -> Path:
    """A finished tiny survey ``tmp_path/res/lin.h5``."""
    res = invoke("run", linear_config(tmp_path), "--out", tmp_path / "res", "--no-plot", "-q")
    assert res.exit_code == 0, res.output
    return tmp_path / "res" / "lin.h5"


def special_files(folder: Path) -> dict[str, Path]:
    """A FIFO and a character device node (a copy of /dev/null's numbers) made in ``folder``."""
    fifo, device = folder / "fifo", folder / "device"
    os.mkfifo(fifo)
    os.mknod(device, stat.S_IFCHR | 0o600, os.makedev(1, 3))
    return {"fifo": fifo, "device": device}


def assert_still(path: Path, kind: str) -> None:
    mode = os.lstat(path).st_mode
    assert (stat.S_ISFIFO(mode) if kind == "fifo" else stat.S_ISCHR(mode)), f"{path} is no longer a {kind}"


# ---------------------------------------------------------------------------------------------
# case 2: --force replaces only regular files and symlinks


@pytest.mark.parametrize("kind", ["fifo", "device"])
def test_case_02_force_never_replaces_a_fifo_or_device(tmp_path, kind):
    """export --csv / plot --out / trajectory --h5 with --force onto a FIFO or device: exit 2 before any work, the node kept."""
    h5 = stored_result(tmp_path)
    node = special_files(tmp_path)[kind]
    what = "named pipe (FIFO)" if kind == "fifo" else "character device"
    figure = node.with_name(f"{kind}.png")
    (os.mkfifo(figure) if kind == "fifo" else os.mknod(figure, stat.S_IFCHR | 0o600, os.makedev(1, 3)))
    runs = {
        "export": ["export", h5, "--csv", node, "--force"],
        "plot": ["plot", tmp_path / "missing.h5", "--out", figure, "--force"],       # refused before reading FILE
        "trajectory": ["trajectory", linear_config(tmp_path), "--x0", "0.1,0", "--h5", node, "--force", "--no-plot"],
    }
    for command, args in runs.items():
        res = invoke(*args)
        assert res.exit_code == 2, (command, res.output)
        assert f"is a {what}, not a regular file" in res.output and "Traceback" not in res.output, (command, res.output)
        assert len(res.output.strip().splitlines()) == 1, (command, res.output)
    assert_still(node, kind)
    assert_still(figure, kind)


def test_case_02_force_replaces_a_symlink_not_its_target(tmp_path):
    """--force onto a symlink replaces the link with a regular file; the file it pointed to is untouched."""
    from hybridstab.io.atomic import ResultExistsError, atomic_path, atomic_write_text

    h5 = stored_result(tmp_path)
    target = tmp_path / "precious.txt"
    target.write_text("keep me")
    link = tmp_path / "table.csv"
    link.symlink_to(target)
    res = invoke("export", h5, "--csv", link, "--force")
    assert res.exit_code == 0, res.output
    assert not link.is_symlink() and stat.S_ISREG(os.lstat(link).st_mode)
    assert link.read_text().splitlines()[0].startswith("x1,") and target.read_text() == "keep me"
    dangling = tmp_path / "dangling.txt"              # a symlink is an existing file: --force is needed
    dangling.symlink_to(tmp_path / "nowhere")
    with pytest.raises(ResultExistsError, match="already exists"):
        with atomic_path(dangling, force=False):
            pass
    atomic_write_text(dangling, "new")
    assert not dangling.is_symlink() and dangling.read_text() == "new" and not (tmp_path / "nowhere").exists()


def test_case_02_atomic_path_refuses_a_special_file_before_the_body_runs(tmp_path):
    """atomic_path (every writer's way to disk) refuses a FIFO or device even with force, before its body runs."""
    from hybridstab.io.atomic import ResultExistsError, atomic_path

    for kind, node in special_files(tmp_path).items():
        ran = []
        with pytest.raises(ResultExistsError, match="not a regular file"):
            with atomic_path(node, force=True):
                ran.append(True)
        assert not ran
        assert_still(node, kind)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["device", "fifo"]          # no temporary left


# ---------------------------------------------------------------------------------------------
# cases 3, 5, 22: axis names are safe identifiers, never the writer's own variables


def _line_axis(name: str, n: int = 3) -> dict:
    return {name: {"min": -1.0, "max": 1.0, "n": n, "along": {"x1": 1.0, "x2": 1.0}}}


def _refused_at_load(tmp_path, config: Path) -> str:
    """Run ``config`` in a subprocess (bounded): it must end with exit 2, one error line and
    nothing written; returns the line."""
    import subprocess
    import sys

    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "hybridstab", "run", str(config), "--out", str(out), "--no-plot", "-q"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {config}: key grid.axes") and "Traceback" not in proc.stderr
    assert not out.exists() or not any(out.iterdir())
    return lines[0]


@pytest.mark.parametrize("name", ["a/b", "../../x", "a.b", "x y", "é", "1x", "n" * 65])
def test_case_05_axis_names_that_are_not_identifiers_are_refused(tmp_path, name):
    """A line-axis name that is not an identifier of at most 64 characters (it would become an HDF5 path): exit 2 at load."""
    line = _refused_at_load(tmp_path, linear_config(tmp_path, axes=_line_axis(name)))
    assert "at most 64 characters" in line and len(line) < 400


def test_case_05_the_longest_identifier_axis_name_writes_a_flat_netcdf_layout(tmp_path):
    """A 64-character identifier is accepted and is one variable of /basin and /axes, no nested group."""
    import h5py

    name = "a" * 64
    res = invoke("run", linear_config(tmp_path, axes=_line_axis(name)), "--out", tmp_path / "o", "--no-plot", "-q")
    assert res.exit_code == 0, res.output
    with h5py.File(tmp_path / "o" / "lin.h5", "r") as f:
        assert isinstance(f["basin"][name], h5py.Dataset) and isinstance(f["axes"][name], h5py.Dataset)
        assert all(isinstance(f["basin"][k], h5py.Dataset) for k in f["basin"])


def test_case_05_python_plant_state_names_are_held_to_the_same_rule(tmp_path):
    """A Python plant whose state name holds a slash cannot sweep that state: exit 2 at load, naming the rule."""
    source = Path(__file__).resolve().parents[1] / "plant_files" / "pendulum_plant.py"
    text = source.read_text()
    assert '"theta"' in text or "'theta'" in text
    plant = tmp_path / "slashed_plant.py"
    plant.write_text(text.replace('"theta"', '"th/eta"').replace("'theta'", "'th/eta'"))
    tree = {"name": "slashed", "plant": {"python": str(plant)}, "integrator": {"dt": 0.05, "t_max": 0.5},
            "grid": {"axes": {"th/eta": {"min": -1.0, "max": 1.0, "n": 3}}}}
    config = tmp_path / "slashed.yaml"
    config.write_text(yaml.safe_dump(tree))
    assert "'th/eta' is not allowed" in _refused_at_load(tmp_path, config)


def test_case_22_an_empty_axis_name_is_refused_at_load(tmp_path):
    """An empty line-axis name: exit 2 at load with one line saying the name is empty (no TypeError after computing)."""
    assert "an axis has an empty name" in _refused_at_load(tmp_path, linear_config(tmp_path, axes=_line_axis("")))


@pytest.mark.parametrize("name, extra", [
    ("target_name", {"classify": {"targets": {"other": [1.0, 1.0]}}}),
    ("target_state", {"classify": {"targets": {"other": [1.0, 1.0]}}}),
    ("computed", {}),
    ("state", {}),
    ("outcome", {}),
])
def test_case_03_axis_names_of_the_result_layout_are_refused_at_load(tmp_path, name, extra):
    """A line axis named after a variable the writer creates in /basin: exit 2 at load, before anything is computed."""
    axes = _line_axis(name, n=5)
    config = linear_config(tmp_path, axes=axes, **extra)
    if name == "computed":
        tree = yaml.safe_load(config.read_text())
        tree["grid"]["refine"] = {"levels": 1}
        config.write_text(yaml.safe_dump(tree))
    assert f"names a dataset of the result file (/basin/{name})" in _refused_at_load(tmp_path, config)


def test_case_03_the_reserved_names_are_every_variable_the_writer_creates(tmp_path):
    """Every variable of /basin and /samples in real result files (targets, refined grid, replicated sample) is reserved or an axis."""
    import h5py

    from hybridstab.io.netcdf import reserved_variable_names

    targets = {"classify": {"targets": {"other": [1.0, 1.0]}}}
    grid = linear_config(tmp_path, "grid", axes={"x1": {"min": -1.0, "max": 1.0, "n": 5},
                                                 "across": {"min": -1.0, "max": 1.0, "n": 5, "along": {"x2": 1.0}}},
                         **targets)
    tree = yaml.safe_load(grid.read_text())
    tree["grid"]["refine"] = {"levels": 1}
    grid.write_text(yaml.safe_dump(tree))
    sample = linear_config(tmp_path, "sample", **targets)
    tree = yaml.safe_load(sample.read_text())
    del tree["grid"]
    tree["sample"] = {"n": 8, "method": "sobol", "region": {"x1": {"min": -1.0, "max": 1.0}}}
    sample.write_text(yaml.safe_dump(tree))
    seen = set()
    for config, group, axes in ((grid, "basin", {"x1", "across"}), (sample, "samples", set())):
        res = invoke("run", config, "--out", tmp_path / "o", "--no-plot", "-q")
        assert res.exit_code == 0, res.output
        with h5py.File(tmp_path / "o" / f"{config.stem}.h5", "r") as f:
            names = set(f[group])
        assert axes <= names
        seen |= names - axes
    assert seen <= reserved_variable_names(), seen - reserved_variable_names()
    assert {"computed", "target_name", "target_state", "replicate", "x0", "fraction_high"} <= seen


# ---------------------------------------------------------------------------------------------
# cases 3 and 21: a failed final write keeps the partial file, and --resume finishes from it


def _fresh_reference(tmp_path, config: Path) -> Path:
    from hybridstab.config import load_experiment
    from hybridstab.surveys import run_to_file

    reference = tmp_path / "reference" / f"{config.stem}.h5"
    run_to_file(load_experiment(config), reference)
    return reference


@pytest.mark.parametrize("failure", [OSError(28, "No space left on device"), ValueError("the writer broke")])
def test_case_03_a_failed_final_write_keeps_a_resumable_partial(tmp_path, monkeypatch, failure):
    """The final write fails once: every computed point stays in the .h5.partial and --resume writes the result computing none."""
    from hybridstab.config import load_experiment
    from hybridstab.io.partial import PartialFile, partial_path
    from hybridstab import surveys
    from hybridstab.surveys import sinks
    from tests.conftest import assert_same_datasets

    config = linear_config(tmp_path, axes={"x1": {"min": -1.0, "max": 1.0, "n": 4},
                                           "x2": {"min": -1.0, "max": 1.0, "n": 3}})
    out = tmp_path / "o" / "lin.h5"
    real, calls = sinks.write_result, []

    def fails_once(*args, **kwargs):
        calls.append(args[0])
        if len(calls) == 1:
            raise failure
        return real(*args, **kwargs)

    monkeypatch.setattr(sinks, "write_result", fails_once)
    with pytest.raises(type(failure)) as raised:
        surveys.run_to_file(load_experiment(config), out)
    if isinstance(failure, OSError):              # the message says where the points are and how to finish
        assert isinstance(raised.value, sinks.ResultWriteError) and raised.value.filename == str(out)
        assert str(partial_path(out)) in raised.value.strerror and "--resume" in raised.value.strerror
    assert not out.exists()
    pf = PartialFile.open(partial_path(out))
    try:
        assert pf.done.all() and pf.n_points == 12
    finally:
        pf.close()
    fr = surveys.run_to_file(load_experiment(config), out, resume=True)
    assert fr.resumed and fr.computed_points == 0 and not fr.interrupted and len(calls) == 2
    assert not partial_path(out).exists()
    assert_same_datasets(out, _fresh_reference(tmp_path, config))


#: 200 x 200 points: the partial file (1.7 MB) fits a 2 MiB disk, the (compressed) finished file (0.6 MB)
#: beside it does not
BIG_AXES = {"x1": {"min": -1.0, "max": 1.0, "n": 200}, "x2": {"min": -1.0, "max": 1.0, "n": 200}}


def _run_cli(*args, wrapper: str | None = None):
    import subprocess
    import sys

    code = ["-c", wrapper] if wrapper is not None else ["-m", "hybridstab"]
    return subprocess.run([sys.executable, *code, *map(str, args)], capture_output=True, text=True, timeout=600)


def _assert_disk_full_then_resume(tmp_path, disk: Path, config: Path, before_resume=lambda: None, wrapper=None):
    """``run`` ends with exit 1 and one line about the full disk, the partial kept; then (after
    ``before_resume``) ``--resume`` writes the result computing nothing, equal to a fresh run."""
    import json

    from tests.conftest import assert_same_datasets

    proc = _run_cli("run", config, "--out", disk, "--no-plot", "-q", wrapper=wrapper)
    assert proc.returncode == 1, (proc.returncode, proc.stderr[-2000:])
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr[-2000:]
    assert lines[0].startswith(f"error: {disk / 'big.h5'}: No space left on device") and "--resume" in lines[0]
    assert (disk / "big.h5.partial").is_file() and not (disk / "big.h5").exists()
    assert sorted(p.name for p in disk.iterdir()) == ["big.h5.partial"]          # no temporary, no lock left
    before_resume()
    proc = _run_cli("run", config, "--out", disk, "--no-plot", "-q", "--resume", "-j")
    assert proc.returncode == 0, proc.stderr[-2000:]
    doc = json.loads(proc.stdout)
    assert doc["resumed"] and doc["computed_points"] == 0
    assert not (disk / "big.h5.partial").exists()
    assert_same_datasets(disk / "big.h5", _fresh_reference(tmp_path, config))


def test_case_21_a_full_disk_at_the_final_write_exits_1_and_resume_finishes(tmp_path):
    """On a 2 MiB tmpfs the final write of a 200 x 200 grid fails: exit 1, one line, the partial kept; --resume finishes."""
    import subprocess

    disk = tmp_path / "disk"
    disk.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(disk)], capture_output=True)
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({mounted.stderr.decode().strip()[:80]}); "
                    "test_case_21_a_simulated_full_disk_exits_1_and_resume_finishes covers the behaviour")
    try:
        config = linear_config(tmp_path, "big", axes=BIG_AXES)
        grow = lambda: subprocess.run(["mount", "-o", "remount,size=8m", str(disk)], check=True)  # noqa: E731
        _assert_disk_full_then_resume(tmp_path, disk, config, before_resume=grow)
    finally:
        subprocess.run(["umount", str(disk)], check=True)


#: ``hybridstab`` whose writes of a finished file (not a partial one) fail as on a full disk
FULL_DISK_WRAPPER = """
import builtins, errno, sys
import hybridstab.io.atomic as atomic

class FullDisk:
    # a file on a disk with 64 KiB free: writes beyond that fail with ENOSPC
    free = 65536

    def __init__(self, path, mode, *args, **kwargs):
        self.file = builtins.open(path, mode, *args, **kwargs)
    def __enter__(self):
        return self
    def __exit__(self, *exc):
        self.file.close()
    def __getattr__(self, name):
        return getattr(self.file, name)
    def write(self, data):
        data = bytes(data)
        if len(data) > FullDisk.free:
            FullDisk.free = 0
            raise OSError(errno.ENOSPC, "No space left on device")
        FullDisk.free -= len(data)
        return self.file.write(data)

def full_open(path, mode="r", *args, **kwargs):
    if "partial" not in str(path) and "w" in mode:
        return FullDisk(path, mode, *args, **kwargs)
    return builtins.open(path, mode, *args, **kwargs)

atomic.open = full_open
from hybridstab_cli.main import main
sys.argv = ["hybridstab", *sys.argv[1:]]
main()
"""


def test_case_21_a_simulated_full_disk_exits_1_and_resume_finishes(tmp_path):
    """The finished file's bytes hit ENOSPC (simulated): exit 1, one line, the partial kept; --resume finishes."""
    disk = tmp_path / "disk"
    _assert_disk_full_then_resume(tmp_path, disk, linear_config(tmp_path, "big", axes=BIG_AXES),
                                  wrapper=FULL_DISK_WRAPPER)


# ---------------------------------------------------------------------------------------------
# case 4: verify takes the run lock of the file it stores into


def test_case_04_verify_refuses_a_file_whose_run_lock_is_held(tmp_path):
    """verify FILE while a live run holds FILE's lock: exit 1, one line naming the holder; FILE byte for byte untouched."""
    import h5py

    from hybridstab.io.lock import run_lock

    h5 = stored_result(tmp_path)
    before = h5.read_bytes()
    with run_lock(h5):
        res = invoke("verify", h5, "--sample", "2")
        assert res.exit_code == 1, res.output
        lines = res.output.strip().splitlines()
        assert len(lines) == 1 and f"pid {os.getpid()}" in lines[0] and "another live hybridstab run" in lines[0]
        assert h5.read_bytes() == before
        unstored = invoke("verify", h5, "--sample", "2", "--no-store")      # reading alone needs no lock
        assert unstored.exit_code in (0, 1) and "verified at dt" in unstored.output, unstored.output
        assert h5.read_bytes() == before
    res = invoke("verify", h5, "--sample", "2")
    assert res.exit_code in (0, 1) and "verified at dt" in res.output, res.output
    with h5py.File(h5, "r") as f:
        assert "verify" in f
    assert sorted(p.name for p in h5.parent.iterdir()) == ["lin.h5"]          # the lock file went with verify


def test_case_04_a_run_cannot_replace_a_file_while_verify_checks_it(tmp_path, monkeypatch):
    """While verify checks FILE, run --force of the same output is refused (exit 1), and the stored report is of FILE's own map."""
    import h5py

    from hybridstab.workflows import verify as verify_module

    config = linear_config(tmp_path)
    h5 = stored_result(tmp_path)
    with h5py.File(h5, "r") as f:
        sha = f.attrs["config_sha256"]
    real, attempts = verify_module.verify_result, []

    def verify_while_a_run_starts(result, **options):
        attempts.append(invoke("run", config, "--set", "grid.axes.x1.n=5", "--out", h5.parent, "--force",
                               "--no-plot", "-q"))
        return real(result, **options)

    monkeypatch.setattr(verify_module, "verify_result", verify_while_a_run_starts)
    res = invoke("verify", h5, "--sample", "2", "-j")
    assert res.exit_code in (0, 1), res.output
    (run,) = attempts
    assert run.exit_code == 1 and "another live hybridstab run" in run.output, run.output
    with h5py.File(h5, "r") as f:           # the report sits in the very map it checked
        assert "verify" in f and f.attrs["config_sha256"] == sha and f["basin/outcome"].shape == (3,)
