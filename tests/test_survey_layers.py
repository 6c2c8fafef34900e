"""Around the survey driver: reading a stored result loads none of the survey machinery, and the
in-memory and the partial-file sink of the one driver give the same points. (That no module
imports from a layer above its own, the driver's included, is tests/test_import_graph.py.)"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np

from hybridstab.config import load_experiment
from hybridstab.surveys import run_survey, run_to_file

from .conftest import REPO

DISK = REPO / "configs" / "examples" / "unit_disk_sample.yaml"


def test_reading_a_stored_result_does_not_load_the_survey_machinery(tmp_path):
    """A result file read back (io.results.open_survey: the grid rebuilt from its stored config)
    needs the initial conditions, not the driver, the backends or the kernel."""
    h5 = run_to_file(load_experiment(DISK, ["integrator.t_max=1.0", "sample.n=8"]), tmp_path / "d.h5").output
    script = ("import json, sys\nfrom hybridstab.io.results import open_survey\n"
              f"open_survey({str(h5)!r})\nprint(json.dumps(sorted(sys.modules)))\n")
    proc = subprocess.run([sys.executable, "-c", script], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    mods = set(json.loads(proc.stdout.strip().splitlines()[-1]))
    assert "hybridstab.initial_conditions" in mods
    machinery = ("hybridstab.surveys", "hybridstab.execution.backends", "hybridstab.execution.tiles",
                 "hybridstab.kernel", "hybridstab.problem")
    assert not {m for m in mods if m.startswith(machinery)}


def test_both_sinks_of_the_driver_give_the_same_points_for_a_sample_in_rounds(tmp_path):
    """A sampled survey run to a precision (several rounds, each growing the sink) has the same
    per-point results and rounds in memory as through the partial file, at other tile sizes."""
    loaded = load_experiment(DISK, ["integrator.t_max=5.0", "sample.n=16", "sample.precision=0.001",
                                    "sample.n_max=64"])
    memory = run_survey(loaded, threads=1, tile_size=5)
    filed = run_to_file(loaded, tmp_path / "s.h5", threads=2, tile_size=64).result
    assert memory.sample_run.rounds == filed.sample_run.rounds == (16, 32, 64)
    for field, a in memory.points.items():
        np.testing.assert_array_equal(a, getattr(filed.points, field.name), err_msg=field.name)

