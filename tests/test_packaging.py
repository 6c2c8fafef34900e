"""What the wheel installs: the library's packages and the CLI under its own import name."""

from __future__ import annotations

import tomllib
from pathlib import Path

from .conftest import REPO


def _setuptools() -> dict:
    return tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]


def test_every_library_package_is_installed():
    found = {".".join(init.parent.relative_to(REPO).parts) for init in (REPO / "hybridstab").rglob("__init__.py")}
    listed = set(_setuptools()["packages"])
    assert found == listed - {"hybridstab_cli", "hybridstab_configs"}


def test_the_cli_installs_as_hybridstab_cli():
    conf = _setuptools()
    assert conf["package-dir"] == {"hybridstab_cli": "cli", "hybridstab_configs": "configs"}
    assert "cli" not in conf["packages"] and "configs" not in conf["packages"]
    scripts = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts == {"hybridstab": "hybridstab_cli.main:main"}
    import hybridstab_cli.main

    assert hybridstab_cli.main.__file__.startswith(str(REPO / "cli"))


def test_the_library_imports_no_click():
    import ast

    for path in (REPO / "hybridstab").rglob("*.py"):
        if path.name == "__main__.py":        # python -m hybridstab: the CLI's entry, by design
            continue
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            assert not any(n == "click" or n.startswith(("click.", "hybridstab_cli", "cli.")) for n in names), path


def test_plants_lists_the_registered_plants_and_the_shipped_plant_files(monkeypatch):
    import json

    import yaml
    from click.testing import CliRunner

    from hybridstab_cli.main import cli

    monkeypatch.chdir(REPO)
    res = CliRunner().invoke(cli, ["plants", "--json"])
    assert res.exit_code == 0, res.output
    entries = json.loads(res.stdout)["plants"]
    registered = {e["name"]: e for e in entries if e["source"] == "registered"}
    assert {"double_pendulum_cart", "normal_form", "linear_2d"} <= set(registered)
    dp = registered["double_pendulum_cart"]
    assert [s["name"] for s in dp["states"]] == ["q1", "q2", "p1", "p2"] and dp["angles"] == ["q1", "q2"]
    files = {Path(e["source"]).name: e for e in entries if e["source"] != "registered"}
    shipped = sorted(p.name for p in (REPO / "configs" / "plants").glob("*.yaml"))
    assert sorted(files) == shipped
    for name in shipped:
        tree = yaml.safe_load((REPO / "configs" / "plants" / name).read_text())
        if "states" in tree:                            # an equation plant: its own states and params
            assert [s["name"] for s in files[name]["states"]] == tree["states"], name
        for k, v in (tree.get("params") or {}).items():
            assert files[name]["params"][k] == v, (name, k)
    text = CliRunner().invoke(cli, ["plants"]).output
    assert "q1 [rad], q2 [rad], p1 [rad/s], p2 [rad/s]" in text and "control: none (uncontrolled)" in text
    missing = CliRunner().invoke(cli, ["plants", "--dir", "no/such/folder"])
    assert missing.exit_code == 2 and "no such folder" in missing.output


def test_examples_lists_and_copies_the_shipped_configs(tmp_path):
    import json

    import yaml
    from click.testing import CliRunner

    from hybridstab_cli.main import cli

    res = CliRunner().invoke(cli, ["examples", "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    listed = sorted(e["config"] for e in doc["examples"])
    shipped = sorted(f"{d}/{p.name}" for d in ("paper", "examples", "examples/attractors")
                     for p in (REPO / "configs" / d).glob("*.yaml"))
    assert listed == shipped
    kinds = {e["config"]: e["kind"] for e in doc["examples"]}
    assert kinds["examples/double_pendulum_hybrid_4d_sample.yaml"] == "sample"
    assert kinds["paper/double_pendulum_hybrid.yaml"] == "grid"
    # the wheel ships the same tree (package data of hybridstab_configs)
    globs = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    assert globs == {"hybridstab_configs": ["*/*.yaml", "*/*/*.yaml"]}
    copy = CliRunner().invoke(cli, ["examples", "--copy", str(tmp_path / "cfg")])
    assert copy.exit_code == 0, copy.output
    for src in (REPO / "configs").rglob("*.yaml"):
        assert (tmp_path / "cfg" / src.relative_to(REPO / "configs")).read_bytes() == src.read_bytes()
    from hybridstab.config import load_experiment

    copied = load_experiment(tmp_path / "cfg" / "paper" / "double_pendulum_hybrid.yaml")   # includes resolve
    assert copied.sha256 == load_experiment(REPO / "configs" / "paper" / "double_pendulum_hybrid.yaml").sha256
    again = CliRunner().invoke(cli, ["examples", "--copy", str(tmp_path / "cfg")])
    assert again.exit_code == 2 and "already exists" in again.output
    assert yaml.safe_load((tmp_path / "cfg" / "gains" / "paper_poles.yaml").read_text())["poles"]


def test_shell_completion_is_clicks():
    import os
    import subprocess
    import sys

    env = os.environ | {"COMP_WORDS": "hybridstab pl", "COMP_CWORD": "1", "_HYBRIDSTAB_COMPLETE": "bash_complete"}
    code = "import sys; sys.argv[0] = 'hybridstab'; from hybridstab_cli.main import main; main()"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60).stdout
    assert "plants" in out and "plot" in out
