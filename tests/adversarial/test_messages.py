"""Adversarial cases about messages and CI use: figure labels, short error messages that never
echo an included file, errors blamed on the file that holds the key, ``--json`` errors, and
``check --junit``."""

from __future__ import annotations

import copy
import json

import pytest
import yaml
from click.testing import CliRunner

from hybridstab_cli.main import cli

#: an equation plant small enough to compile quickly (a damped double well)
WELL = {"model": "equations", "states": ["x", "v"], "control": "u", "params": {"delta": 0.3},
        "equations": {"x": "v", "v": "-delta*v + x - x**3 + u"}, "equilibrium": [1, 0]}


def well_config(**plant_extra) -> dict:
    """A 3 x 3 grid survey of :data:`WELL` (``plant_extra`` added to the plant) with a short horizon."""
    return {"name": "well", "plant": {**copy.deepcopy(WELL), **plant_extra},
            "integrator": {"dt": 0.05, "t_max": 1.0},
            "grid": {"axes": {"x": {"min": -2.0, "max": 2.0, "n": 3}, "v": {"min": -2.0, "max": 2.0, "n": 3}}}}


def write_yaml(path, tree) -> str:
    path.write_text(yaml.safe_dump(tree, sort_keys=False))
    return str(path)


@pytest.fixture(autouse=True)
def _plant_cache(monkeypatch, tmp_path_factory):
    """Generated plant modules go to the session's temporary folder, not the user's cache."""
    monkeypatch.setenv("HYBRIDSTAB_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "plant-cache"))


# ----------------------------------------------------------------------------- case 18


def test_case_18_unparsable_math_unit_still_draws_the_figure(tmp_path):
    """A unit that is broken mathtext (``$x^$``) is drawn as plain text: run exits 0 with the HDF5 and the figure."""
    import matplotlib.image

    config = write_yaml(tmp_path / "c.yaml", well_config(units={"x": "$x^$", "v": "$m/s$"}))
    res = CliRunner().invoke(cli, ["run", config, "-o", str(tmp_path / "out"), "--quiet"])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "out" / "well.h5").is_file()
    image = matplotlib.image.imread(tmp_path / "out" / "well.png")
    assert image.ndim == 3 and image.shape[0] > 100 and image.shape[1] > 100


def test_case_18_only_unparsable_labels_lose_mathtext():
    """Labels that parse as mathtext keep it; only the ones that do not are drawn verbatim."""
    import numpy as np

    from hybridstab.plots.basin import basin_figure
    from hybridstab.plots.output import draw_unparsable_math_verbatim

    fig = basin_figure(np.zeros((3, 3), dtype=np.int8), {"x": np.linspace(-1, 1, 3), "v": np.linspace(-1, 1, 3)},
                       units={"x": "$x^$", "v": "$s^{-1}$"})
    ax = fig.axes[0]
    assert draw_unparsable_math_verbatim(fig) == ["x [$x^$]"]
    assert not ax.xaxis.label.get_parse_math() and ax.xaxis.label.get_text() == "x [$x^$]"
    assert ax.yaxis.label.get_parse_math() and ax.yaxis.label.get_text() == "v [$s^{-1}$]"
    fig.canvas.draw()            # the whole figure renders


# ----------------------------------------------------------------------------- case 24

LINEAR = {"name": "lin", "plant": "linear_2d", "integrator": {"dt": 0.05, "t_max": 0.5},
          "grid": {"axes": {"x1": {"min": -1.0, "max": 1.0, "n": 3}}}}
#: what a fake secrets file holds; none of it may reach a message
SECRET = "SECRETHASH"


def run_bad(args) -> str:
    """The error message of ``hybridstab ARGS`` (which must exit 2 with nothing on stdout)."""
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 2, res.output
    assert res.stdout == "" and res.stderr.startswith("error: ")
    message = res.stderr.removeprefix("error: ").rstrip("\n")
    assert "\n" not in message and "Traceback" not in message
    return message


def run_config(tmp_path, tree, *extra) -> str:
    """The error message of ``hybridstab run`` on the config ``tree`` (see :func:`run_bad`)."""
    return run_bad(["run", write_yaml(tmp_path / "main.yaml", tree), "-o", str(tmp_path / "out"), "--no-plot",
                    "-q", *extra])


def test_case_24_huge_set_flag_is_not_echoed(tmp_path):
    """A 20,000-character --set flag (value or key) gives a short message, not the flag."""
    for flag in ["name.x=" + "A" * 20_000, "a." * 10_000 + "b=1", "name=" + "A" * 20_000]:
        message = run_config(tmp_path, LINEAR, "--set", flag)
        assert len(message) <= 400 and "A" * 100 not in message and "a." * 100 not in message


def test_case_24_many_decreasing_levels_give_a_short_message(tmp_path):
    """5000 decreasing barrier levels: the message names the first offending level, not the list."""
    levels = [5000.0 - i + 0.125 for i in range(5000)]
    barriers = {"normal": [1.0, 0.0], "levels": levels, "controls": [1.0] * 5000}
    tree = LINEAR | {"controller": {"barriers": barriers}}
    message = run_config(tmp_path, tree)
    assert len(message) <= 400 and "level 1 is not above level 0" in message
    (tmp_path / "bar.yaml").write_text(yaml.safe_dump(barriers))
    message = run_config(tmp_path, LINEAR | {"controller": {"barriers": "bar.yaml"}})
    assert str(tmp_path / "bar.yaml") in message and "level 1 is not above level 0" in message
    assert "4999.125" not in message and "5000.125" not in message       # an included file's values


@pytest.mark.parametrize("key, text", [
    ("plant", f"root:{SECRET}1:19000:0:99999:7:::\ndaemon:*:19000:0:99999:7:::\nuser:$6${SECRET}2$x:1:::\n"),
    ("plant", f"db_password: {SECRET}3\napi_token: {SECRET}4\n"),
    ("plant.model", f"db_password: {SECRET}3\n"),
    ("controller.barriers", f"root:{SECRET}5:19000:0:99999:7:::\n"),
    ("controller.linear", f"password: {SECRET}6\n"),
], ids=["shadow-as-plant", "secrets-as-plant", "secrets-as-plant-model", "shadow-as-barriers", "secrets-as-gains"])
def test_case_24_included_non_plant_file_is_never_echoed(tmp_path, key, text):
    """A file included by mistake (a fake shadow or secrets file) is named, its keys and values never shown."""
    secrets = tmp_path / "secrets"
    secrets.write_text(text)
    tree = copy.deepcopy(LINEAR)
    if key == "plant.model":
        tree["plant"] = {"model": str(secrets) + ".yaml"}
        secrets = secrets.rename(tmp_path / "secrets.yaml")
    elif key == "plant":
        tree["plant"] = str(secrets)
    else:
        tree["controller"] = {key.split(".")[1]: str(secrets)}
    message = run_config(tmp_path, tree)
    kind = {"plant": "plant", "plant.model": "plant", "controller.barriers": "barrier", "controller.linear": "gains"}
    assert f"{secrets} is not a {kind[key]} file (expected a mapping with the key" in message
    assert SECRET not in message and "password" not in message and "root:" not in message


def test_case_24_included_plant_file_values_and_odd_keys_are_not_echoed(tmp_path):
    """In a real plant file, a bad value is not echoed and a key that is not a name is shown as <key>."""
    plant = tmp_path / "plant.yaml"
    plant.write_text(f"model: linear_2d\nroot:{SECRET}1:19000:0:99999:7::: 1\n")
    message = run_config(tmp_path, LINEAR | {"plant": str(plant)})
    assert f"{plant}: key plant.<key>: unknown key" in message and SECRET not in message
    plant.write_text(f"model: {SECRET}2\n")
    message = run_config(tmp_path, LINEAR | {"plant": str(plant)})
    assert f"{plant}: key plant.model: unknown plant; expected one of" in message and SECRET not in message
    bar = tmp_path / "bar.yaml"
    bar.write_text(f"normal: [1, 0]\nlevels: [0.5, {SECRET}]\ncontrols: [1, 2]\n")
    message = run_config(tmp_path, LINEAR | {"controller": {"barriers": str(bar)}})
    assert f"{bar}: key controller.barriers.levels.1:" in message and SECRET not in message


def test_case_24_every_config_error_is_at_most_1000_characters():
    """A ConfigError's message is cut to 1000 characters after its last whole sentence that fits."""
    from hybridstab.config import ConfigError

    message = str(ConfigError(" ".join(f"Problem number {i} is bad." for i in range(500))))
    assert len(message) <= 1000 and message.endswith("is bad. ... (message shortened)")
    assert message.startswith("Problem number 0 is bad. Problem number 1 is bad.")
    assert str(ConfigError("short.")) == "short."


# ----------------------------------------------------------------------------- case 25


def test_case_25_plant_file_name_with_a_space_gives_a_valid_plant_name(tmp_path):
    """An equation plant from ``my plant.yaml`` (no name key) is called my_plant, not an error about plant.name."""
    from hybridstab.config import load_experiment

    write_yaml(tmp_path / "my plant.yaml", WELL)
    for plant in ["my plant.yaml", {"model": "my plant.yaml"}]:
        loaded = load_experiment(write_yaml(tmp_path / "main.yaml", well_config() | {"plant": plant}))
        assert loaded.experiment.plant.name == "my_plant"
        assert loaded.experiment.plant_model.name == "my_plant"


@pytest.mark.parametrize("where", ["main", "file"])
def test_case_25_bad_value_is_blamed_on_the_file_that_holds_it(tmp_path, where):
    """A bad plant parameter written beside ``model: FILE`` blames the main config; one in FILE blames FILE."""
    from hybridstab.config import ConfigError, load_experiment

    plant_file = tmp_path / "well.yaml"
    main = tmp_path / "main.yaml"
    write_yaml(plant_file, WELL | ({"params": {"delta": True}} if where == "file" else {}))
    write_yaml(main, well_config() | {"plant": {"model": "well.yaml", **({"params": {"delta": True}}
                                                                          if where == "main" else {})}})
    with pytest.raises(ConfigError) as info:
        load_experiment(main)
    blamed = main if where == "main" else plant_file
    assert str(info.value).startswith(f"{blamed}: key plant.params.delta: Input should be a valid number")


def test_case_25_non_mapping_params_beside_a_plant_file_is_a_config_error(tmp_path):
    """``params: 5`` beside ``model: FILE`` is a ConfigError blaming the main config (not a TypeError)."""
    from hybridstab.config import ConfigError, load_experiment

    write_yaml(tmp_path / "well.yaml", WELL)
    main = write_yaml(tmp_path / "main.yaml", well_config() | {"plant": {"model": "well.yaml", "params": 5}})
    with pytest.raises(ConfigError, match=rf"^{main}: key plant.params: Input should be a valid dictionary"):
        load_experiment(main)


# ----------------------------------------------------------------------------- case 26


def json_error(args) -> tuple[dict, str, int]:
    """(the ``error`` object on stdout, the message on stderr, the exit code) of ``hybridstab ARGS``."""
    res = CliRunner().invoke(cli, args)
    doc = json.loads(res.stdout)                    # exactly one JSON object, nothing else
    assert set(doc) == {"error"} and set(doc["error"]) == {"type", "message", "exit_code"}
    assert doc["error"]["exit_code"] == res.exit_code != 0
    return doc["error"], res.stderr, res.exit_code


@pytest.mark.parametrize("command", ["run", "show", "check", "design", "sweep", "batch", "trajectory", "phase",
                                     "verify", "plot", "export", "plants"])
def test_case_26_json_error_object_on_every_command(tmp_path, command):
    """With --json, a command's bad input is one JSON error object on stdout (exit 2, same message as stderr)."""
    bad = write_yaml(tmp_path / "bad.yaml", LINEAR | {"integrator": {"dt": 0.05, "t_max": -1.0}})
    good = write_yaml(tmp_path / "good.yaml", LINEAR)
    missing = str(tmp_path / "missing.h5")
    args = {"run": ["run", bad, "-o", str(tmp_path / "out")],
            "show": ["show", missing],
            "check": ["check", "--baselines", str(tmp_path / "missing.yaml")],
            "design": ["design", bad],
            "sweep": ["sweep", good, "--vary", "no-equals-sign"],
            "batch": ["batch", good, "-o", str(tmp_path / "out"), "--threads", "0"],
            "trajectory": ["trajectory", good, "--x0", "1,2,3"],
            "phase": ["phase", bad],
            "verify": ["verify", missing],
            "plot": ["plot", missing],
            "export": ["export", missing, "--csv", str(tmp_path / "x.csv")],
            "plants": ["plants", "--dir", str(tmp_path / "no-such-folder")]}[command]
    error, stderr, code = json_error([*args, "--json"])
    assert code == 2 and error["type"] == "config"
    assert stderr == f"error: {error['message']}\n"
    assert CliRunner().invoke(cli, args).stdout == ""            # without --json, stdout stays empty


def test_case_26_usage_exists_and_io_errors_as_json(tmp_path):
    """A bad option value is type usage (exit 2), an existing result type exists (2), a refused write type io (1)."""
    good = write_yaml(tmp_path / "good.yaml", LINEAR)
    error, stderr, _ = json_error(["run", good, "--threads", "abc", "--json"])
    assert error == {"type": "usage", "exit_code": 2,
                     "message": "Invalid value for '--threads': 'abc' is not a valid integer."}
    assert error["message"] in stderr
    out = str(tmp_path / "out")
    first = CliRunner().invoke(cli, ["run", good, "-o", out, "--no-plot", "-j"])
    assert first.exit_code == 0 and "error" not in json.loads(first.stdout)
    error, _, _ = json_error(["run", good, "-o", out, "--no-plot", "-j"])
    assert error["type"] == "exists" and error["exit_code"] == 2 and "already exists" in error["message"]
    (tmp_path / "a-file").write_text("")
    error, stderr, _ = json_error(["export", str(tmp_path / "out" / "lin.h5"), "--csv",
                                   str(tmp_path / "a-file" / "x.csv"), "--json"])
    assert error["type"] == "io" and error["exit_code"] == 1 and str(tmp_path / "a-file") in error["message"]


# ----------------------------------------------------------------------------- case 30


@pytest.fixture
def two_baselines(tmp_path):
    """A baselines file of two tiny configs (``lin_a``, ``lin_b``) with their true counts."""
    configs = []
    for name, t_max in (("lin_a", 0.5), ("lin_b", 0.25)):
        configs.append(write_yaml(tmp_path / f"{name}.yaml", LINEAR | {"name": name, "integrator": {
            "dt": 0.05, "t_max": t_max}}))
    baselines = tmp_path / "baselines.yaml"
    res = CliRunner().invoke(cli, ["check", "--update", "--baselines", str(baselines), *configs, "--resolution", "3"])
    assert res.exit_code == 0, res.output
    return baselines


def parse_junit(path) -> dict:
    """testcase name -> (failure message or None, the failure text or system-out)."""
    import xml.etree.ElementTree as ET

    root = ET.parse(path).getroot()
    suites = root.findall("testsuite")
    assert root.tag == "testsuites" and len(suites) == 1
    cases = {}
    for case in suites[0].findall("testcase"):
        failure = case.find("failure")
        cases[case.get("name")] = (None if failure is None else failure.get("message"),
                                   (failure if failure is not None else case.find("system-out")).text)
    assert int(suites[0].get("tests")) == len(cases)
    assert int(suites[0].get("failures")) == sum(m is not None for m, _ in cases.values())
    return cases


def test_case_30_junit_report_of_a_passing_check(tmp_path, two_baselines):
    """check --junit FILE on matching baselines: exit 0, one passing test case per entry, no figures."""
    junit, figures = tmp_path / "reports" / "check.xml", tmp_path / "figures"
    res = CliRunner().invoke(cli, ["check", "--baselines", str(two_baselines), "--junit", str(junit),
                                   "--figures", str(figures)])
    assert res.exit_code == 0, res.output
    cases = parse_junit(junit)
    assert sorted(name.split(" ")[0] for name in cases) == ["lin_a", "lin_b"]
    assert all(message is None for message, _ in cases.values())
    assert not figures.exists() or not any(figures.iterdir())


def test_case_30_junit_report_and_figure_of_a_failing_entry(tmp_path, two_baselines):
    """A drifting entry is a JUnit failure naming measured and expected counts, and its figure is written."""
    import matplotlib.image

    data = yaml.safe_load(two_baselines.read_text())
    counts = data["baselines"][1]["counts"]
    measured = dict(counts)                              # the true counts, as --update measured them
    moved = max(counts, key=counts.get)
    other = next(k for k in counts if k != moved)
    counts[moved] -= 1
    counts[other] += 1
    two_baselines.write_text(yaml.safe_dump(data, sort_keys=False))
    junit, figures = tmp_path / "check.xml", tmp_path / "figures"
    res = CliRunner().invoke(cli, ["check", "--baselines", str(two_baselines), "--junit", str(junit),
                                   "--figures", str(figures), "--json"])
    assert res.exit_code == 1, res.output
    cases = parse_junit(junit)
    failing = {name: mt for name, mt in cases.items() if mt[0] is not None}
    assert list(failing) == [n for n in cases if n.startswith("lin_b ")]
    message, text = failing[next(iter(failing))]
    assert f"{moved}: measured {measured[moved]}, expected {counts[moved]} (+1, allowed ±0.0)" in message
    assert f"{other}: measured {measured[other]}, expected {counts[other]} (-1, allowed ±0.0)" in message
    assert str(figures / "lin_b.png") in text
    assert [p.name for p in figures.iterdir()] == ["lin_b.png"]
    assert matplotlib.image.imread(figures / "lin_b.png").ndim == 3
    doc = json.loads(res.stdout)
    assert doc["junit"] == str(junit) and doc["entries"][1]["figure"] == str(figures / "lin_b.png")
    assert "figure" not in doc["entries"][0]


def test_case_30_junit_is_refused_with_update(tmp_path, two_baselines):
    """--junit and --figures report a check, so with --update they are bad input (exit 2)."""
    for option in ("--junit", "--figures"):
        message = run_bad(["check", "--update", "--baselines", str(two_baselines), option, str(tmp_path / "x")])
        assert message.startswith(f"{option}: only used without --update")
        assert not (tmp_path / "x").exists()
