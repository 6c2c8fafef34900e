"""Hangs and resources: inputs that made the tool work without bound, block, or ignore Ctrl-C.

Each refused input must end with exit 2 and one paragraph within a generous time bound (the
commands run as subprocesses with ``timeout=``, so a hang fails the test instead of the run).
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
import yaml

from hybridstab.config import ConfigError, excerpt, load_experiment, safe_load_unique

REPO = Path(__file__).resolve().parents[2]
SCRIPT = "import sys; sys.argv[0] = 'hybridstab'; from hybridstab_cli.main import main; main()"
#: a bound far above what any refusal takes (a hang fails the test with TimeoutExpired)
GENEROUS = 120


def cli(*args, timeout: float = GENEROUS, cwd: Path = REPO, env=None) -> subprocess.CompletedProcess:
    """``hybridstab ARGS...`` in a subprocess that must finish within ``timeout`` seconds."""
    return subprocess.run([sys.executable, "-c", SCRIPT, *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout, env=env)


def assert_refused(res: subprocess.CompletedProcess, *needles: str) -> str:
    """Exit 2 with a one-paragraph error (no traceback) holding every needle; returns stderr."""
    err = res.stderr.strip()
    assert res.returncode == 2, (res.returncode, err[-2000:])
    assert "Traceback" not in err and err.startswith("error: ") and "\n" not in err, err[-2000:]
    for needle in needles:
        assert needle in err, (needle, err)
    return err


def tiny_config(tmp_path: Path, extra: str = "", name: str = "tiny") -> Path:
    """A 3 x 3 linear_2d survey of 10 RK4 steps, with ``extra`` YAML lines appended."""
    path = tmp_path / f"{name}.yaml"
    path.write_text(textwrap.dedent(f"""\
        name: {name}
        plant: linear_2d
        integrator: {{dt: 0.01, t_max: 0.1}}
        grid:
          axes:
            x1: {{min: -1.0, max: 1.0, n: 3}}
            x2: {{min: -1.0, max: 1.0, n: 3}}
        """) + extra)
    return path


def alias_bomb(levels: int, key: str = "description") -> str:
    """YAML whose ``key`` expands through nested aliases to 9^levels strings (a few hundred bytes)."""
    lines = ["l0: &l0 [a, a, a, a, a, a, a, a, a]"]
    for k in range(1, levels):
        lines.append(f"l{k}: &l{k} [" + ", ".join([f"*l{k - 1}"] * 9) + "]")
    lines.append(f"{key}: [" + ", ".join([f"*l{levels - 1}"] * 9) + "]")
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- case 6


class CountedRepr:
    """An element whose repr counts its calls (how much of a structure an excerpt walked)."""

    calls = 0

    def __repr__(self) -> str:
        CountedRepr.calls += 1
        return "x"


def test_case_06_excerpt_work_bounded_by_its_length():
    """An excerpt of a huge, deeply shared structure visits only what it shows, and still reads like repr."""
    leaf = CountedRepr()
    tree = [leaf] * 9
    for _ in range(8):                  # 9^9 leaves, shared: repr of the whole would take minutes
        tree = [tree] * 9
    CountedRepr.calls = 0
    shown = excerpt(tree)
    assert len(shown) <= 80 and shown.startswith("[[[[[[[[[x, x, x") and shown.endswith("...")
    assert CountedRepr.calls < 80
    recursive = []
    recursive.append(recursive)
    assert len(excerpt(recursive)) <= 80
    for value in ({"a": [1, (2,), {3}], "b": None}, "it's", (1,), frozenset({4}), 1.5, -7, b"x\n"):
        assert excerpt(value) == repr(value)
    assert excerpt("q" * 10**7, 20) == repr("q" * 10**7)[:17] + "..."
    huge = 10**5000                     # repr() of it raises ValueError (the int-str limit)
    assert "5001 digits" in excerpt(huge) and len(excerpt(huge)) <= 80


def test_case_06_yaml_alias_bomb_refused_in_loader():
    """Aliases that expand a document past the limit, or into themselves, are refused by the loader, naming the line."""
    with pytest.raises(yaml.YAMLError, match="alias \\*l3 .* past 10000"):
        safe_load_unique(alias_bomb(9))
    with pytest.raises(yaml.YAMLError, match="refers to the collection it is in"):
        safe_load_unique("a: &x [1, *x]")
    small = safe_load_unique("axis: &ax {min: -1.0, max: 1.0, n: 3}\nother: *ax\n")
    assert small["other"] == {"min": -1.0, "max": 1.0, "n": 3}


def test_case_06_yaml_alias_bomb_refused_in_config(tmp_path):
    """`run` of a config holding a 9^9 alias bomb exits 2 at once, naming the file, the line and the alias."""
    config = tiny_config(tmp_path, alias_bomb(8))
    err = assert_refused(cli("run", config, "--out", tmp_path / "out", "--no-plot"),
                         str(config), "line 12", "alias *l3")
    assert len(err) < 600 and not (tmp_path / "out").exists()


def test_case_06_yaml_alias_bomb_refused_in_set(tmp_path):
    """An alias bomb given with --set exits 2 naming the flag and the alias."""
    config = tiny_config(tmp_path)
    bomb = "[" + ", ".join(f"&l{k} [" + ", ".join([f"*l{k - 1}" if k else "a"] * 9) + "]" for k in range(9)) + "]"
    err = assert_refused(cli("run", config, "--out", tmp_path / "out", "--no-plot", "--set", f"description={bomb}"),
                         "--set description", "alias *l")
    assert len(err) < 600


@pytest.fixture(scope="module")
def tiny_result(tmp_path_factory) -> Path:
    """The result file of a 3 x 3 survey."""
    folder = tmp_path_factory.mktemp("tiny_result")
    config = tiny_config(folder)
    res = cli("run", config, "--out", folder, "--no-plot", "-q", timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    return folder / "tiny.h5"


def test_case_06_alias_bomb_in_stored_config_refused(tiny_result, tmp_path):
    """plot, export and verify of a result whose stored config is an alias bomb exit 2 naming the file and the alias."""
    import h5py

    bombed = tmp_path / "bombed.h5"
    bombed.write_bytes(tiny_result.read_bytes())
    with h5py.File(bombed, "a") as f:
        f.attrs["config"] = tiny_config(tmp_path, alias_bomb(8)).read_text()
    for args in (("plot", bombed, "--out", tmp_path / "b.png"), ("export", bombed, "--csv", tmp_path / "b.csv"),
                 ("verify", bombed)):
        err = assert_refused(cli(*args), str(bombed), "alias *l3", "line 12")
        assert len(err) < 600
    assert not (tmp_path / "b.png").exists() and not (tmp_path / "b.csv").exists()


# ----------------------------------------------------------------------------- case 19


DIGITS = "1" * 5000


def test_case_19_huge_integer_in_yaml_refused(tmp_path):
    """A 5000-digit integer in a config exits 2 naming the file and line, without echoing the digits."""
    config = tiny_config(tmp_path).read_text().replace("dt: 0.01", f"dt: {DIGITS}")
    path = tmp_path / "digits.yaml"
    path.write_text(config)
    err = assert_refused(cli("run", path, "--out", tmp_path / "out", "--no-plot"), str(path), "line 3",
                         "5000 digits")
    assert "1" * 20 not in err and len(err) < 600


def test_case_19_huge_integer_in_set_refused(tmp_path):
    """--set dt=<5000 digits> exits 2 naming the flag, without echoing the digits."""
    err = assert_refused(cli("run", tiny_config(tmp_path), "--out", tmp_path / "out", "--no-plot",
                             "--set", f"integrator.dt={DIGITS}"), "--set integrator.dt", "5000 digits")
    assert "1" * 20 not in err and len(err) < 600


def test_case_19_huge_hex_integer_refused_in_loader():
    """Integers beyond the length limit are refused in every base (a hex literal of 5000 digits too)."""
    with pytest.raises(yaml.YAMLError, match="integer of 5000 digits"):
        safe_load_unique("n: 0x" + "f" * 4998)
    assert safe_load_unique("seed: 9223372036854775807") == {"seed": 2**63 - 1}


# ----------------------------------------------------------------------------- case 9


SAMPLED = REPO / "configs" / "examples" / "unit_disk_sample.yaml"


def test_case_09_sample_limit_applies_after_rounding():
    """A sampled n that rounds past 10^8 points (Sobol powers of two, whole Latin blocks) is refused, saying the rounded size."""
    with pytest.raises(ConfigError, match="n = 100000000 rounds up to 134217728 .* largest n that fits is 67108864"):
        load_experiment(SAMPLED, ["sample.n=100000000", "sample.method=sobol"])
    with pytest.raises(ConfigError, match="rounds up to 100000256"):
        load_experiment(SAMPLED, ["sample.n=100000000", "sample.method=latin"])
    fits = load_experiment(SAMPLED, ["sample.n=67108864", "sample.method=sobol"]).experiment
    from hybridstab.initial_conditions import sample_rounds

    assert sample_rounds(fits) == [67108864]


def test_case_09_precision_rounds_stay_within_limit():
    """Precision mode's doubling rounds never exceed 10^8 points, with n_max at the limit."""
    from hybridstab.config import MAX_SAMPLES
    from hybridstab.initial_conditions import sample_rounds

    for method in ("sobol", "latin", "halton", "uniform"):
        exp = load_experiment(SAMPLED, ["sample.n=1000", f"sample.method={method}", "sample.precision=0.0001",
                                        f"sample.n_max={MAX_SAMPLES}"]).experiment
        rounds = sample_rounds(exp)
        assert rounds[-1] <= MAX_SAMPLES and rounds == sorted(rounds), (method, rounds)



# ----------------------------------------------------------------------------- case 10


def test_case_10_include_of_kernel_file_refused(tmp_path):
    """An include of a /proc file (regular, size 0, possibly endless or blocking) exits 2 naming it, without reading it."""
    for target in ("/proc/self/status", "/proc/version"):
        config = tiny_config(tmp_path).read_text().replace("plant: linear_2d", f"plant: {target}")
        path = tmp_path / "kernel_include.yaml"
        path.write_text(config)
        assert_refused(cli("run", path, "--out", tmp_path / "out", "--no-plot"), "key plant: /proc/",
                       target.rsplit("/", 1)[1], "kernel's proc file system")
    link = tmp_path / "plant.yaml"
    link.symlink_to("/proc/self/status")        # a link does not hide where the file is
    config = tiny_config(tmp_path).read_text().replace("plant: linear_2d", "plant: plant.yaml")
    path.write_text(config)
    assert_refused(cli("run", path, "--out", tmp_path / "out", "--no-plot"), "kernel's proc file system")
    assert not (tmp_path / "out").exists()


def test_case_10_baselines_and_plant_python_on_kernel_fs_refused(tmp_path):
    """`check --baselines` and plant.python naming /proc files (via a link ending in .py) exit 2 naming the kernel file system."""
    assert_refused(cli("check", "--baselines", "/proc/self/status"), "/proc/self/status", "kernel's proc file system")
    script = tmp_path / "plant.py"
    script.symlink_to("/proc/self/status")
    config = tiny_config(tmp_path).read_text().replace("plant: linear_2d", f"plant: {{python: {script}}}")
    path = tmp_path / "python_plant.yaml"
    path.write_text(config)
    assert_refused(cli("run", path, "--out", tmp_path / "out", "--no-plot"), "plant.python",
                   "kernel's proc file system")


def test_case_10_config_read_stops_at_the_size_limit(tmp_path, monkeypatch):
    """A file that grows past the size limit after its size was checked is refused after reading at most limit + 1 bytes."""
    import hybridstab.config.reading as config_module

    path = tmp_path / "big.yaml"
    path.write_text("a: " + "x" * 5000 + "\n")
    monkeypatch.setattr(config_module, "MAX_CONFIG_BYTES", 100)
    real_stat = Path.stat

    class SmallStat:                              # the stat taken before the read says 10 bytes
        def __init__(self, info):
            self.st_mode, self.st_dev, self.st_size = info.st_mode, info.st_dev, 10

    monkeypatch.setattr(Path, "stat", lambda self, **kw: SmallStat(real_stat(self, **kw)) if self == path
                        else real_stat(self, **kw))
    with pytest.raises(ConfigError, match="more than 100 bytes"):
        config_module.read_text_file(path, "config")


# ----------------------------------------------------------------------------- case 8


def test_case_08_local_cluster_capped_at_workers_per_core(monkeypatch):
    """local:N beyond 4 workers per core is refused (ConfigError naming the flag and the cap); the environment variable raises the cap."""
    import os

    from hybridstab.config.execution import (LOCAL_WORKERS_PER_CORE, MAX_LOCAL_WORKERS_ENV, ExecutionOptions,
                                             execution_for)

    cap = LOCAL_WORKERS_PER_CORE * (os.cpu_count() or 1)
    monkeypatch.delenv(MAX_LOCAL_WORKERS_ENV, raising=False)
    with pytest.raises(ConfigError, match=f"--cluster: local:{cap + 1} asks for {cap + 1} worker processes, "
                                          f"more than the {cap} .*{MAX_LOCAL_WORKERS_ENV}"):
        execution_for(None, cluster=f"local:{cap + 1}")
    assert execution_for(None, cluster=f"local:{cap}").local_workers == cap
    assert ExecutionOptions(cluster="local").local_workers <= cap
    monkeypatch.setenv(MAX_LOCAL_WORKERS_ENV, "1000")
    assert execution_for(None, cluster="local:1000").local_workers == 1000
    monkeypatch.setenv(MAX_LOCAL_WORKERS_ENV, "many")
    with pytest.raises(ConfigError, match=f"{MAX_LOCAL_WORKERS_ENV} must be a positive whole number"):
        execution_for(None, cluster="local:2")


def test_case_08_local_cluster_cap_refused_before_anything_starts(tmp_path):
    """`check --cluster local:1000` exits 2 on the cluster size before reading anything else (no processes started)."""
    import os

    env = {k: v for k, v in os.environ.items() if k != "HYBRIDSTAB_MAX_LOCAL_WORKERS"}
    assert_refused(cli("check", "--cluster", "local:1000", "--baselines", tmp_path / "absent.yaml", env=env),
                   "--cluster: local:1000 asks for 1000 worker processes")


# ----------------------------------------------------------------------------- case 7


class LoopbackServer:
    """A TCP server on 127.0.0.1 in a daemon thread that accepts and then never answers
    (``http=True``: an HTTP server, which waits for a request line dask never sends)."""

    def __init__(self, http: bool = False):
        import socket
        import threading

        self.accepted = threading.Event()
        if http:
            import http.server

            server = self

            class Handler(http.server.BaseHTTPRequestHandler):
                def setup(self):
                    super().setup()
                    server.accepted.set()

            self.httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
            self.port = self.httpd.server_address[1]
            threading.Thread(target=self.httpd.serve_forever, daemon=True).start()
        else:
            self.httpd = None
            self.sock = socket.socket()
            self.sock.bind(("127.0.0.1", 0))
            self.sock.listen(16)
            self.port = self.sock.getsockname()[1]
            self.held = []
            threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self) -> None:
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            self.held.append(conn)
            self.accepted.set()

    @property
    def address(self) -> str:
        return f"tcp://127.0.0.1:{self.port}"

    def close(self) -> None:
        if self.httpd is not None:
            self.httpd.shutdown()
            self.httpd.server_close()
        else:
            self.sock.close()
            for conn in self.held:
                conn.close()


@pytest.fixture(params=["silent", "http"])
def mute_server(request):
    server = LoopbackServer(http=request.param == "http")
    yield server
    server.close()


def scheduler_config(tmp_path: Path, connect_timeout: float) -> Path:
    return tiny_config(tmp_path, f"execution: {{connect_timeout: {connect_timeout}}}\n")


def test_case_07_mute_scheduler_refused_within_connect_timeout(tmp_path, mute_server):
    """run and sweep against a server that accepts but never speaks dask exit 2 within connect_timeout, one paragraph."""
    config = scheduler_config(tmp_path, 2)
    for args in (("run", config, "--out", tmp_path / "out", "--no-plot"),
                 ("sweep", config, "--vary", "integrator.dt=0.01,0.02", "--out", tmp_path / "sweep")):
        err = assert_refused(cli(*args, "--scheduler", mute_server.address, timeout=2 + 60),
                             f"--scheduler {mute_server.address}: no dask scheduler answered within 2 s")
        assert mute_server.accepted.is_set() and len(err) < 600
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("address, problem", [("notaurl", "no port"), ("tcp://[::1", "Invalid IPv6 URL"),
                                              ("http://127.0.0.1:8786", "unknown scheme"),
                                              ("tcp://127.0.0.1:99999", "out of range")])
def test_case_07_malformed_scheduler_address_refused(tmp_path, address, problem):
    """A scheduler address that is not SCHEME://HOST:PORT exits 2 at once naming the form expected."""
    assert_refused(cli("run", scheduler_config(tmp_path, 30), "--out", tmp_path / "out", "--no-plot",
                       "--scheduler", address, timeout=30 + 60),
                   "--scheduler: expected a scheduler address SCHEME://HOST:PORT", problem)


def test_case_07_sigint_while_connecting_stops(tmp_path):
    """Ctrl-C while waiting for a mute scheduler ends sweep (once) and run (twice) with exit 130, long before the 600 s connect timeout."""
    import signal

    config = scheduler_config(tmp_path, 600)
    for args, presses in ((("sweep", config, "--vary", "integrator.dt=0.01,0.02", "--out", tmp_path / "sweep"), 1),
                          (("run", config, "--out", tmp_path / "out", "--no-plot"), 2)):
        server = LoopbackServer()
        try:
            proc = subprocess.Popen([sys.executable, "-c", SCRIPT, *map(str, args), "--scheduler", server.address],
                                    cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            try:
                assert server.accepted.wait(GENEROUS), "the command never connected"
                for _ in range(presses):
                    proc.send_signal(signal.SIGINT)
                    time.sleep(0.5)             # the first press handled before the second
                _, err = proc.communicate(timeout=GENEROUS)
            finally:
                if proc.poll() is None:
                    proc.kill()
                    proc.wait()
            assert proc.returncode == 130, (args[0], proc.returncode, err[-2000:])
            assert "Traceback" not in err, err[-2000:]
        finally:
            server.close()


# ----------------------------------------------------------------------------- case 11


def handles_sigterm(pid: int) -> bool:
    """Whether process ``pid`` has a SIGTERM handler installed (Linux: SigCgt of /proc/PID/status)."""
    import signal

    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("SigCgt:"):
            return bool(int(line.split()[1], 16) >> (signal.SIGTERM - 1) & 1)
    return False


def test_case_11_check_update_stops_on_signal(tmp_path):
    """Ctrl-C (or SIGTERM) during `check --update` stops its survey: exit 130 (143), the baselines file unchanged."""
    import signal

    config = tiny_config(tmp_path)
    text = config.read_text().replace(      # an undamped oscillator: every trajectory runs to t_max
        "plant: linear_2d", "plant: {model: linear_2d, params: {a11: 0.0, a12: 1.0, a21: -1.0, a22: 0.0}}")
    config.write_text(text)
    baselines = tmp_path / "baselines.yaml"
    res = cli("check", "--update", config, "--baselines", baselines, "--resolution", 3)
    assert res.returncode == 0, res.stderr[-2000:]
    before = baselines.read_bytes()
    config.write_text(text.replace("t_max: 0.1", "t_max: 1000000.0"))     # 10^8 steps per trajectory
    for signum, code in ((signal.SIGINT, 130), (signal.SIGTERM, 143)):
        proc = subprocess.Popen([sys.executable, "-c", SCRIPT, "check", "--update", str(config), "--baselines",
                                 str(baselines)], cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            deadline = time.monotonic() + GENEROUS
            while proc.poll() is None and not handles_sigterm(proc.pid) and time.monotonic() < deadline:
                time.sleep(0.05)
            assert proc.poll() is None and handles_sigterm(proc.pid), "check never installed its signal handlers"
            proc.send_signal(signum)
            _, err = proc.communicate(timeout=GENEROUS)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        assert proc.returncode == code, (signum, proc.returncode, err[-2000:])
        assert "Traceback" not in err and f"{baselines} is unchanged" in err, err[-2000:]
        assert baselines.read_bytes() == before


@pytest.mark.parametrize("key", ["plant", "controller.linear", "controller.barriers", "plant.python"])
def test_an_include_name_no_file_can_have_is_a_config_error(key):
    """An include path with a NUL character (found by the config fuzzer) is one ConfigError naming
    the key, not Python's ValueError from the file system."""
    from hybridstab.config import ConfigError, experiment_from_mapping

    tree = {"name": "x", "plant": {"model": "linear_2d"}, "controller": {},
            "integrator": {"dt": 0.1, "t_max": 1.0}, "grid": {"axes": {"x1": {"min": 0.0, "max": 1.0, "n": 2}}}}
    if key == "plant.python":
        tree["plant"] = {"python": "a\x00b.py"}
    elif key == "plant":
        tree["plant"] = "a\x00b.yaml"
    else:
        tree["controller"][key.split(".")[1]] = "a\x00b.yaml"
    with pytest.raises(ConfigError, match=f"key {key}: expected the path of a file"):
        experiment_from_mapping(tree)
