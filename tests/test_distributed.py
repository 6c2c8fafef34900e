"""Runs on a dask.distributed cluster (``--scheduler`` / ``--cluster``): the same files as local runs.

One LocalCluster of 2 single-threaded worker processes serves the whole module. Every result is
compared, dataset by dataset and attribute by attribute (timings and stamps aside), with a local
run of the same config; the tests kill a worker and the client mid-run, and check the messages
for an unreachable scheduler and a missing extra.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from click.testing import CliRunner

from .conftest import PAPER_CONFIGS, assert_same_datasets, wait_for_partial_progress, write_yaml

distributed = pytest.importorskip("distributed", reason="the dask extra is installed by README's test command")
pytestmark = pytest.mark.slow          # worker processes started, killed and restarted

from hybridstab.io.partial import partial_path, read_partial_info  # noqa: E402
from hybridstab_cli.main import cli  # noqa: E402


@pytest.fixture(scope="module")
def scheduler():
    """The address of a LocalCluster of 2 worker processes with one thread each."""
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                                  silence_logs=50) as cluster:
        yield cluster.scheduler_address


def _config(tmp_path, name="dist", n=(9, 8), t_max=20.0, source="double_pendulum_literal.yaml", **extra) -> Path:
    """A small pendulum survey (absolute include paths, so it can live in tmp_path)."""
    tree = yaml.safe_load((PAPER_CONFIGS / source).read_text())
    tree["plant"] = str((PAPER_CONFIGS / tree["plant"]).resolve())
    for key in ("linear", "barriers"):
        if isinstance(tree["controller"].get(key), str):
            tree["controller"][key] = str((PAPER_CONFIGS / tree["controller"][key]).resolve())
    tree["name"] = name
    tree["integrator"]["t_max"] = t_max
    tree["grid"]["axes"] = {"q1": {"min": 2.6, "max": 3.6, "n": n[0]}, "q2": {"min": 2.6, "max": 3.6, "n": n[1]}}
    tree.update(extra)
    return write_yaml(tmp_path / f"{name}.yaml", tree)


def _run(*args) -> tuple[int, str, str]:
    res = CliRunner().invoke(cli, [str(a) for a in args])
    return res.exit_code, res.stdout, res.stderr


def test_run_on_the_cluster_writes_the_local_file(tmp_path, scheduler):
    cfg = _config(tmp_path)
    code, out, err = _run("run", cfg, "--out", tmp_path / "dask", "--scheduler", scheduler, "--tile-size", 7,
                          "--no-plot", "--json")
    assert code == 0, err
    summary = json.loads(out)
    assert summary["execution"]["backend"] == "dask" and summary["execution"]["workers"] == 2
    assert _run("run", cfg, "--out", tmp_path / "local", "--no-plot", "--threads", 1)[0] == 0
    assert_same_datasets(tmp_path / "dask" / "dist.h5", tmp_path / "local" / "dist.h5")


def test_execution_block_runs_there_and_leaves_the_hash_alone(tmp_path, scheduler):
    plain = _config(tmp_path, name="blk")
    with_block = _config(tmp_path / "", name="blk2")
    tree = yaml.safe_load(with_block.read_text())
    tree["name"] = "blk"
    tree["execution"] = {"scheduler": scheduler, "connect_timeout": 20}
    write_yaml(with_block, tree)
    code, out, err = _run("run", with_block, "--out", tmp_path / "a", "--tile-size", 20, "--no-plot", "--json")
    assert code == 0, err
    assert json.loads(out)["execution"]["scheduler"] == scheduler
    code, out, err = _run("run", plain, "--out", tmp_path / "b", "--no-plot", "--json")
    assert code == 0 and "execution" not in json.loads(out)
    assert_same_datasets(tmp_path / "a" / "blk.h5", tmp_path / "b" / "blk.h5")   # config_sha256 included


def test_batch_and_sweep_on_the_cluster_match_local(tmp_path, scheduler):
    configs = [_config(tmp_path, name="b1", n=(6, 5)), _config(tmp_path, name="b2", n=(5, 7), t_max=10.0)]
    code, out, err = _run("batch", *configs, "--out", tmp_path / "dask", "--scheduler", scheduler, "--tile-size", 6,
                          "--no-plot", "--json")
    assert code == 0, err
    assert [e["status"] for e in json.loads(out)["experiments"]] == ["ran", "ran"]
    assert _run("batch", *configs, "--out", tmp_path / "local", "--no-plot", "--threads", 1)[0] == 0
    for name in ("b1", "b2"):
        assert_same_datasets(tmp_path / "dask" / f"{name}.h5", tmp_path / "local" / f"{name}.h5")

    vary = ["--vary", "integrator.t_max=5,10,15", "--vary", "classify.capture_radius2=1e-8,1e-6"]
    code, out, err = _run("sweep", configs[0], *vary, "--out", tmp_path / "sd", "--save-results", "--cluster",
                          "local:1", "--json")
    # a second cluster (local:1) for the sweep: the flag starts and stops its own LocalCluster
    assert code == 0, err
    dask_rows = json.loads(out)["rows"]
    code, out, err = _run("sweep", configs[0], *vary, "--out", tmp_path / "sl", "--save-results", "--json")
    assert code == 0, err
    local_rows = json.loads(out)["rows"]
    assert [(r["values"], r["counts"]) for r in dask_rows] == [(r["values"], r["counts"]) for r in local_rows]
    assert len(dask_rows) == 6
    for i in range(6):
        assert_same_datasets(tmp_path / "sd" / "b1_sweep" / f"{i:03d}.h5", tmp_path / "sl" / "b1_sweep" / f"{i:03d}.h5")


def _worker_pids(address) -> list[int]:
    with distributed.Client(address, timeout=20) as client:
        return sorted(client.run(os.getpid).values())


def test_a_worker_killed_mid_run_changes_nothing(tmp_path, scheduler):
    """SIGKILL one worker process after the first tile arrived: dask runs its tiles again. (The
    config looks for attractors: their labels and orbit summaries come out of the cluster as they
    do locally.)"""
    from hybridstab.config import load_experiment
    from hybridstab.execution.cluster import open_backend
    from hybridstab.config import ExecutionOptions
    from hybridstab.surveys import run_to_file

    cfg = _config(tmp_path, name="kill", n=(12, 10), source="double_pendulum_barriers_only.yaml", t_max=60.0)
    loaded = load_experiment(cfg)
    victim = _worker_pids(scheduler)[0]
    killed = []

    def progress(k):
        if not killed:
            os.kill(victim, signal.SIGKILL)
            killed.append(victim)

    with open_backend(ExecutionOptions(scheduler=scheduler, connect_timeout=20)) as backend:
        fr = run_to_file(loaded, tmp_path / "dask" / "kill.h5", tile_size=4, progress=progress, backend=backend)
    assert killed and not fr.interrupted
    assert victim not in _worker_pids(scheduler)            # the nanny started a new worker process
    assert _run("run", cfg, "--out", tmp_path / "local", "--no-plot")[0] == 0
    assert_same_datasets(tmp_path / "dask" / "kill.h5", tmp_path / "local" / "kill.h5")


def test_client_killed_mid_run_resumes_locally(tmp_path, scheduler):
    # without attractor detection: its early stop would end the run before it can be killed mid-way
    cfg = _config(tmp_path, name="client", n=(14, 12), source="double_pendulum_barriers_only.yaml", t_max=80.0,
                  classify={"capture_radius2": 1.0e-8, "escape_radius": 10.0})
    out = tmp_path / "out"
    partial = partial_path(out / "client.h5")
    proc = subprocess.Popen([sys.executable, "-m", "hybridstab", "run", str(cfg), "--out", str(out), "--scheduler",
                             scheduler, "--tile-size", "3", "--no-plot"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_for_partial_progress(proc, partial, at_least=6, timeout=60)
    proc.kill()
    proc.communicate()
    info = read_partial_info(partial)
    assert 0 < info["done_points"] < info["n_points"]
    code, _, err = _run("run", cfg, "--out", out, "--no-plot", "--resume")
    assert code == 0, err
    assert _run("run", cfg, "--out", tmp_path / "local", "--no-plot")[0] == 0
    assert_same_datasets(out / "client.h5", tmp_path / "local" / "client.h5")


def test_an_unanswering_scheduler_is_bad_input_within_the_timeout(tmp_path):
    cfg = _config(tmp_path, name="nobody")
    t0 = time.monotonic()
    code, _, err = _run("run", cfg, "--out", tmp_path, "--scheduler", "tcp://127.0.0.1:9",
                        "--set", "execution.connect_timeout=1")
    assert time.monotonic() - t0 < 15
    assert code == 2
    assert "no dask scheduler answered within 1 s" in err and "Traceback" not in err
    assert not list(tmp_path.glob("nobody.h5*"))


def test_bad_execution_flags_name_the_flag(tmp_path):
    cfg = _config(tmp_path, name="flags")
    code, _, err = _run("run", cfg, "--out", tmp_path, "--cluster", "remote:4")
    assert code == 2 and err.startswith("error: --cluster:") and "local:N" in err
    code, _, err = _run("batch", cfg, "--out", tmp_path, "--scheduler", "tcp://h:1", "--cluster", "local")
    assert code == 2 and "not both" in err
    code, _, err = _run("run", cfg, "--out", tmp_path, "--set", "execution.connect_timeout=true")
    assert code == 2 and "execution.connect_timeout" in err


def test_without_the_extra_the_flag_says_how_to_install_it(tmp_path, monkeypatch):
    cfg = _config(tmp_path, name="noextra")
    monkeypatch.setitem(sys.modules, "distributed", None)        # `import distributed` fails
    for command in (["run", cfg, "--out", tmp_path], ["sweep", cfg, "--vary", "integrator.t_max=5,6", "--out", tmp_path],
                    ["check", "--baselines", Path("results/baselines.yaml")]):
        code, _, err = _run(*command, "--cluster", "local:2")
        assert code == 2, (command, err)
        assert "pip install 'hybridstab[dask]'" in err and "Traceback" not in err


def test_python_api_runs_on_the_cluster(tmp_path, scheduler):
    import numpy as np

    import hybridstab as hs

    cfg = _config(tmp_path, name="api", n=(7, 6))
    on_cluster = hs.survey(cfg, scheduler=scheduler)
    here = hs.survey(cfg, threads=1)
    for (field, a), (_, b) in zip(on_cluster.points.items(), here.points.items()):
        np.testing.assert_array_equal(a, b, err_msg=field.name)


def test_a_refined_grid_on_the_cluster_writes_the_local_file(tmp_path, scheduler):
    """Refinement sends gathered tiles (arrays of grid indices) to the workers."""
    cfg = _config(tmp_path, name="refined", n=(17, 17), source="double_pendulum_linear.yaml", t_max=20.0)
    tree = yaml.safe_load(cfg.read_text())
    tree["grid"]["refine"] = {"levels": 2}
    write_yaml(cfg, tree)
    code, out, err = _run("run", cfg, "--out", tmp_path / "dask", "--scheduler", scheduler, "--tile-size", 16,
                          "--no-plot", "--json")
    assert code == 0, err
    assert json.loads(out)["refine"]["computed_points"] < 17 * 17
    assert _run("run", cfg, "--out", tmp_path / "local", "--no-plot", "--threads", 1)[0] == 0
    assert_same_datasets(tmp_path / "dask" / "refined.h5", tmp_path / "local" / "refined.h5")
