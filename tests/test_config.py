"""Config loading: shipped configs validate; every kind of bad input exits 2 naming file and key."""

import copy
import hashlib
import json

import pytest
import yaml
from click.testing import CliRunner

from hybridstab_cli.main import cli
from hybridstab.config import experiment_from_yaml_text, load_experiment, parse_override

from .conftest import PAPER_CONFIGS, write_yaml

GOOD = {
    "name": "nf",
    "plant": {"model": "normal_form", "params": {"lambda1": 2.0, "lambda2": 1.0}},
    "controller": {"barriers": {"normal": [-1.0, 1.0], "levels": [-1.0, 1.0], "controls": [7.0, -7.0]}},
    "integrator": {"dt": 0.01, "t_max": 1.0},
    "grid": {"axes": {"x1": {"min": -1.0, "max": 1.0, "n": 3}, "x2": {"min": -1.0, "max": 1.0, "n": 3}}},
}


def _inlined(tree, folder):
    """``tree`` with every include (a string value naming a .yaml file) replaced by that file's
    tree, read here with yaml.safe_load and inlined the same way from its own folder."""
    if isinstance(tree, dict):
        return {k: _inlined(v, folder) for k, v in tree.items()}
    if isinstance(tree, str) and tree.endswith(".yaml"):
        included = (folder / tree).resolve()
        return _inlined(yaml.safe_load(included.read_text()), included.parent)
    return tree


def _leaves(tree, prefix=()):
    if isinstance(tree, dict):
        for k, v in tree.items():
            yield from _leaves(v, (*prefix, k))
    else:
        yield prefix, tree


@pytest.mark.parametrize("path", sorted(PAPER_CONFIGS.glob("*.yaml")), ids=lambda p: p.name)
def test_shipped_configs_validate(path):
    """Each shipped config loads to its resolved text: every value of the file and of its included
    files, at its place; the hash is that text's SHA-256; the text loads again to the same experiment."""
    loaded = load_experiment(path)
    assert loaded.experiment.name == path.stem
    assert loaded.sha256 == hashlib.sha256(loaded.yaml_text.encode()).hexdigest()
    resolved = yaml.safe_load(loaded.yaml_text)
    for keys, value in _leaves(_inlined(yaml.safe_load(path.read_text()), path.parent)):
        here = resolved
        for k in keys:
            here = here[k]
        assert here == value, f"{'.'.join(keys)}: {here!r} in the resolved config, {value!r} in the files"
    assert experiment_from_yaml_text(loaded.yaml_text) == loaded.experiment


def test_includes_are_inlined_and_hash_is_of_the_resolved_config(tmp_path):
    loaded = load_experiment(PAPER_CONFIGS / "double_pendulum_literal.yaml")
    exp = loaded.experiment
    assert exp.plant.params == {"l1": 0.5, "l2": 0.75, "m1": 2.0, "m2": 1.0}
    assert exp.controller.linear.poles == [-0.4, -0.5, -0.6, -0.7]
    assert exp.controller.barriers.controls == [5.0, 3.0, 1.0, -1.0, -3.0, -5.0]
    # the same experiment written out inline has the same hash
    inline = write_yaml(tmp_path / "double_pendulum_literal.yaml", yaml.safe_load(loaded.yaml_text))
    assert load_experiment(inline).sha256 == loaded.sha256
    # an override changes it
    assert load_experiment(PAPER_CONFIGS / "double_pendulum_literal.yaml",
                           ["grid.axes.q1.n=5"]).sha256 != loaded.sha256


def test_set_overrides_parse_values_as_yaml():
    assert parse_override("grid.axes.q1.n=41") == (("grid", "axes", "q1", "n"), 41)
    assert parse_override("controller.barriers.controls=[1, -1]")[1] == [1, -1]
    loaded = load_experiment(PAPER_CONFIGS / "double_pendulum_literal.yaml",
                             ["grid.axes.q1.n=7", "controller.barriers.controls=[4, 2, 1, -1, -2, -4]"])
    assert loaded.experiment.grid.axes["q1"].n == 7
    assert loaded.experiment.controller.barriers.controls[0] == 4.0


def _mutate(tree, path, value):
    tree = copy.deepcopy(tree)
    node = tree
    for k in path[:-1]:
        node = node[k]
    if value is _DELETE:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return tree


_DELETE = object()

BAD = [
    # (mutation path, value, key named in the message, words expected in the message)
    (("grid", "axes", "x1", "nn"), 3, "grid.axes.x1.nn", "unknown key"),
    (("integrator", "dt"), "fast", "integrator.dt", "number"),
    (("integrator", "dt"), 0.0, "integrator.dt", "greater than 0"),
    (("integrator", "dt"), -0.1, "integrator.dt", "greater than 0"),
    (("integrator", "t_max"), 0.001, "integrator", "t_max >= dt"),
    (("controller", "barriers", "levels"), [1.0, -1.0], "controller.barriers.levels", "strictly increasing"),
    (("controller", "barriers", "controls"), [7.0], "controller.barriers", "equal length"),
    (("grid", "axes"), {}, "grid.axes", "at least 1"),
    (("grid", "axes", "x1", "n"), 1, "grid.axes.x1.n", "greater than or equal to 2"),
    (("grid", "axes", "x1", "max"), -1.0, "grid.axes.x1", "max > min"),
    (("grid", "axes", "q1"), {"min": 0, "max": 1, "n": 3}, "grid.axes.q1", "not a state coordinate"),
    (("plant", "model"), "triple_pendulum", "plant.model", "unknown plant"),
    (("plant", "params", "lambda3"), 1.0, "plant.params.lambda3", "unknown parameter"),
    (("plant", "params", "lambda2"), 3.0, "plant.params", "lambda1 > lambda2 > 0"),
    (("integrator",), _DELETE, "integrator", "required key is missing"),
    (("controller", "barriers", "normal"), [1.0, 2.0, 3.0], "controller.barriers.normal", "expected 2"),
]


@pytest.mark.parametrize("path, value, key, words", BAD, ids=[b[2] + ":" + b[3] for b in BAD])
def test_bad_config_exits_2_naming_file_and_key(tmp_path, path, value, key, words):
    cfg = write_yaml(tmp_path / "bad.yaml", _mutate(GOOD, path, value))
    result = CliRunner().invoke(cli, ["run", str(cfg), "--out", str(tmp_path / "out"), "--json"])
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    error = json.loads(result.stdout)["error"]            # --json: the error as one object on stdout
    assert error["type"] == "config" and error["exit_code"] == 2 and error["message"] in result.stderr
    message = result.stderr
    assert str(cfg) in message and f"key {key}" in message and words in message, message
    assert not (tmp_path / "out").exists()


def test_missing_and_malformed_files(tmp_path):
    runner = CliRunner()
    missing = runner.invoke(cli, ["run", str(tmp_path / "nope.yaml")])
    assert missing.exit_code == 2 and "does not exist" in missing.stderr
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\ngrid: {axes: [1, 2\n")
    malformed = runner.invoke(cli, ["run", str(bad)])
    assert malformed.exit_code == 2 and "malformed YAML" in malformed.stderr and str(bad) in malformed.stderr
    scalar = tmp_path / "scalar.yaml"
    scalar.write_text("just a string\n")
    res = runner.invoke(cli, ["run", str(scalar)])
    assert res.exit_code == 2 and "mapping" in res.stderr


def test_error_in_an_included_file_names_that_file(tmp_path):
    barriers = write_yaml(tmp_path / "barriers.yaml", {"normal": [-1.0, 1.0], "levels": [1.0, 0.5],
                                                       "controls": [7.0, -7.0]})
    tree = _mutate(GOOD, ("controller", "barriers"), "barriers.yaml")
    cfg = write_yaml(tmp_path / "exp.yaml", tree)
    res = CliRunner().invoke(cli, ["run", str(cfg)])
    assert res.exit_code == 2
    assert str(barriers) in res.stderr and "controller.barriers.levels" in res.stderr
    missing = write_yaml(tmp_path / "exp2.yaml", _mutate(GOOD, ("controller", "barriers"), "gone.yaml"))
    res = CliRunner().invoke(cli, ["run", str(missing)])
    assert res.exit_code == 2 and "gone.yaml" in res.stderr and "controller.barriers" in res.stderr


def test_bad_overrides(tmp_path):
    cfg = write_yaml(tmp_path / "ok.yaml", GOOD)
    runner = CliRunner()
    for flag, words in [("noequals", "KEY=VALUE"), ("grid.axes.x1.n=zero", "--set grid.axes.x1.n"),
                        ("integrator.dt.sub=1", "not a mapping"), ("grid.bogus=1", "unknown key")]:
        res = runner.invoke(cli, ["run", str(cfg), "--set", flag, "--out", str(tmp_path / "o")])
        assert res.exit_code == 2, (flag, res.output)
        assert words in res.stderr, (flag, res.stderr)
        assert "Traceback" not in res.output


def test_threads_out_of_range_is_bad_input(tmp_path):
    cfg = write_yaml(tmp_path / "ok.yaml", GOOD)
    res = CliRunner().invoke(cli, ["run", str(cfg), "--threads", "0", "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and "--threads" in res.stderr
