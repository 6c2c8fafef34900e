"""The console script leaves through os._exit after flushing (no interpreter teardown): exit codes,
stdout and stderr must come through exactly as with a normal exit."""

import json
import os
import subprocess
import sys

import pytest

from .conftest import REPO

SCRIPT = "import sys; sys.argv[0] = 'hybridstab'; from hybridstab_cli.main import main; main()"


def _run(args, **env):
    return subprocess.run([sys.executable, "-c", SCRIPT, *args], cwd=REPO, capture_output=True, text=True,
                          env=dict(os.environ, **env), timeout=300)


@pytest.mark.parametrize("full_exit", ["", "1"])
def test_exit_codes_and_output_survive_the_fast_exit(tmp_path, full_exit):
    ok = _run(["bound", "3", "--json"], HYBRIDSTAB_FULL_EXIT=full_exit)
    assert ok.returncode == 0 and json.loads(ok.stdout)          # stdout flushed before leaving
    bad = _run(["run", str(tmp_path / "missing.yaml")], HYBRIDSTAB_FULL_EXIT=full_exit)
    assert bad.returncode == 2 and "does not exist" in bad.stderr and "Traceback" not in bad.stderr
    usage = _run(["run"], HYBRIDSTAB_FULL_EXIT=full_exit)
    assert usage.returncode == 2 and "Missing argument" in usage.stderr


def test_output_that_cannot_be_written_fails_without_a_traceback(tmp_path):
    script = ("import errno, io, sys\n"
              "class Full(io.StringIO):\n"
              "    def flush(self):\n"
              "        raise OSError(errno.ENOSPC, 'No space left on device')\n"
              "sys.stdout = Full()\n"
              "sys.argv[0] = 'hybridstab'\n"
              "from hybridstab_cli.main import main; main()\n")
    full = subprocess.run([sys.executable, "-c", script, "bound", "3"], cwd=REPO, capture_output=True, text=True,
                          timeout=300)
    assert full.returncode == 1 and "could not write the output" in full.stderr and "Traceback" not in full.stderr
    proc = subprocess.Popen([sys.executable, "-c", SCRIPT, "bound", "3", "--json"], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()                   # the reader goes away before the command writes
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=300) == 1 and "Traceback" not in err     # click's rule for a broken pipe
