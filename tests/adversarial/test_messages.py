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
