"""``hybridstab phase``: the §II normal form's barrier cycle by direct simulation vs the design library,
the trapping region R of Corollary 2.1, and the command (including the no-cycle case)."""

from __future__ import annotations

import json

import matplotlib.image as mpimg
import numpy as np
import pytest
from click.testing import CliRunner

from hybridstab_cli.main import cli
from hybridstab.config import ConfigError, load_experiment
from hybridstab.design import barrier_cycle, half_map, saddle_node_threshold, table1_bound
from hybridstab.kernel import engine, run_trajectory
from hybridstab.design.phase_portrait import point_to_region_distance, trapping_region
from hybridstab.workflows.normal_form_study import normal_form_pair, phase_portrait_data, study_return_map
from hybridstab.plots.phase import phase_figure
from hybridstab.problem import build_problem

from .conftest import PAPER_CONFIGS

NORMAL_FORM = PAPER_CONFIGS / "normal_form.yaml"
LAM, B = 2.0, 7.0
LIB = barrier_cycle(LAM, B, attraction=False)


@pytest.fixture(scope="module")
def portrait():
    return phase_portrait_data(load_experiment(NORMAL_FORM).experiment)


def test_pair_in_normal_form_units(portrait):
    p = portrait.pair
    assert (p.lambda1, p.lambda2, p.e, p.c, p.k) == (2.0, 1.0, 1.0, 7.0, 1.0)
    assert p.upper_patch == 1 and p.lower_patch == 0         # patch 1 (control -7) is entered at h = +1
    assert portrait.bound == pytest.approx(table1_bound(2.0)) == pytest.approx(3 + 2 * np.sqrt(2))
    assert portrait.threshold == pytest.approx(saddle_node_threshold(2.0))
    assert portrait.cycle_exists


def test_cycle_unique_return_map_converges_to_the_library_fixed_point(portrait):
    """(i) P on the segment s+ of L+, simulated with run_trajectory: one sign change of P(u) - u, slope in
    (0, 1) (a monotone contraction), and iterates from 7 starts spread over s+ all reach u*."""
    s = portrait.study
    assert s.u_grid[0] == pytest.approx(half_map(0.0, B, LAM))  # s+ = [H(0), 0] (W- lands at u = H(0))
    assert s.u_grid[-1] == 0.0 and s.u_grid.size >= 20
    assert np.isfinite(s.P_sim).all()                           # nothing on s+ escapes
    assert s.sign_changes == 1
    assert 0.0 < s.slope_range[0] <= s.slope_range[1] < 1.0
    assert s.starts.size >= 7 and np.isfinite(s.limits).all()
    np.testing.assert_allclose(s.limits, LIB.fixed_point, rtol=0, atol=1e-8)
    assert s.fixed_point == pytest.approx(LIB.fixed_point, abs=1e-8)
    # the simulated maps agree with the closed forms over the whole segment, not only at u*
    np.testing.assert_allclose(s.half_sim, s.half_lib, rtol=0, atol=1e-7)
    np.testing.assert_allclose(s.P_sim, s.P_lib, rtol=0, atol=1e-7)


def test_multiplier_and_period_from_simulation_match_the_library(portrait):
    """(ii) Central difference of the simulated return map at u* vs P'(u*) = H'(u*)^2."""
    s = portrait.study
    assert s.multiplier == pytest.approx(LIB.multiplier, abs=1e-6)
    assert s.half_multiplier == pytest.approx(LIB.half_multiplier, abs=1e-6)
    assert s.period == pytest.approx(LIB.period, abs=1e-7)
    assert 0.0 < s.multiplier < 1.0


def test_drawn_cycle_closes_and_is_symmetric(portrait):
    curve, pair = portrait.cycle_curve, portrait.pair
    start = pair.on_upper(LIB.fixed_point)
    np.testing.assert_allclose(curve[0], start)
    assert np.linalg.norm(curve[-1] - start) < 3e-3             # fine-step run over one period
    h = curve[:, 1] - curve[:, 0]
    assert h.max() < 1.0 + 1e-2 and h.min() > -1.0 - 1e-2       # stays in the strip
    assert np.abs(curve).max() < 7.0


def test_trapping_region_from_closed_forms(portrait):
    reg = portrait.region
    assert reg.exists and reg.trapping
    assert reg.a1 == pytest.approx(-half_map(0.0, B, LAM), rel=1e-10)
    np.testing.assert_allclose(reg.w_plus[0], [0.0, 1.0])
    np.testing.assert_allclose(reg.w_plus[-1], [reg.a1, reg.a1 - 1.0], atol=1e-10)
    np.testing.assert_allclose(reg.w_minus, -reg.w_plus, atol=1e-10)   # symmetric
    # the cycle lies in R
    assert point_to_region_distance(portrait.cycle_curve, reg.polygon).max() < 0.05


def test_trajectories_starting_in_R_stay_in_R(portrait):
    """(iii) Starts in the flow tubes of s+ / s- (each in its tube's patch: the hybrid states of Corollary
    2.1) stay in R within one RK4 step (a switch overshoots its line by less than a step). Uniform starts
    in R with the nearest-level patch all end on the cycle."""
    rc = portrait.region_check
    assert rc is not None and rc.n_tube >= 40 and rc.n_any >= 100
    assert rc.tube_starts_inside
    assert rc.tube_worst_steps <= 1.0
    assert rc.any_all_bounded
    assert rc.horizon >= 4.0


def test_a_point_of_R_in_the_other_patch_leaves_R_before_its_first_switch(portrait):
    """R is trapping for the hybrid states of Corollary 2.1, not for every (point, patch): (2.65, 2.35) lies
    in R, but in the +c patch (the one the nearest-level rule gives it, h = -0.3) it first crosses W+ and
    reaches L+ right of (0, e), outside s+; it comes back and ends on the cycle."""
    reg, pair = portrait.region, portrait.pair
    x0 = np.array([2.649, 2.354])
    assert point_to_region_distance(x0, reg.polygon)[0] == 0.0
    problem = build_problem(load_experiment(NORMAL_FORM).experiment)
    tr = run_trajectory(problem, x0, n_steps=1000)
    assert tr.mode[0] == pair.lower_patch
    step = np.linalg.norm(np.diff(tr.x, axis=0), axis=1).max()
    assert point_to_region_distance(tr.x, reg.polygon).max() > 2 * step
    first = np.flatnonzero(tr.mode != tr.mode[0])[0]
    assert tr.x[first, 0] > 0                                   # switched on L+ at x1 > 0: not on s+
    assert tr.outcome == engine.BOUNDED


@pytest.mark.parametrize("overrides, factor_e, lam2", [
    # e = 0.5, c = 3.5 (same c/e), lambda = (1, 0.5) (same ratio): lengths x e, times / lambda2
    (["controller.barriers.levels=[-0.5, 0.5]", "controller.barriers.controls=[3.5, -3.5]",
      "plant.params={lambda1: 1.0, lambda2: 0.5}", "integrator.dt=0.005"], 0.5, 0.5),
    # h = x1 - x2 (k = -1): the patch entered at x2 - x1 = +1 is patch 0 (the patch order reversed)
    (["controller.barriers.normal=[1.0, -1.0]", "controller.barriers.controls=[-7.0, 7.0]"], 1.0, 1.0),
])
def test_units_and_orientation(overrides, factor_e, lam2):
    exp = load_experiment(NORMAL_FORM, overrides).experiment
    pair = normal_form_pair(exp)
    assert pair.c_over_e == pytest.approx(B) and pair.lam == pytest.approx(LAM)
    assert pair.e == pytest.approx(factor_e)
    if pair.k < 0:
        assert pair.upper_patch == 0
    s = study_return_map(build_problem(exp), pair, -4.0, 0.0, n_grid=5, n_starts=2, tol=1e-9)
    assert s.fixed_point == pytest.approx(LIB.fixed_point, abs=1e-6)
    assert s.multiplier == pytest.approx(LIB.multiplier, abs=1e-5)
    assert s.period == pytest.approx(LIB.period / lam2, rel=1e-6)


@pytest.mark.parametrize("overrides, message", [
    (["controller.barriers.controls=[7.0, -5.0]"], "symmetric pair"),
    (["controller.barriers.controls=[-7.0, 7.0]"], "push back into the strip"),
    (["controller.barriers.normal=[-1.0, 0.5]"], "parallel to (-1, 1)"),
    (["controller.barriers.levels=[-1.0, 0.0, 1.0]", "controller.barriers.controls=[7.0, 0.0, -7.0]"],
     "exactly one barrier pair"),
    (["controller.linear={gains: [1.0, 1.0], enter_radius2: 0.01, exit_radius2: 0.02}"], "remove controller.linear"),
    (["target=[1.0, 1.0]"], "is not an equilibrium"),
])
def test_not_a_normal_form_pair_is_a_config_error(overrides, message):
    with pytest.raises(ConfigError, match=message.replace("(", r"\(").replace(")", r"\)")):
        normal_form_pair(load_experiment(NORMAL_FORM, overrides).experiment)


def test_phase_command_writes_the_figure(tmp_path, portrait, monkeypatch):
    import hybridstab.workflows.normal_form_study as normal_form_study

    monkeypatch.setattr(normal_form_study, "phase_portrait_data", lambda exp: portrait)   # computed once (fixture)
    png = tmp_path / "nf.png"
    res = CliRunner().invoke(cli, ["phase", str(NORMAL_FORM), "--out", str(png), "--json"], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    out = json.loads(res.output)
    assert out["cycle_exists"] and out["c_over_e"] == 7.0 and out["figure"] == str(png)
    assert out["simulation"]["multiplier"] == pytest.approx(LIB.multiplier, abs=1e-6)
    assert out["trapping_region"]["trapping"]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and mpimg.imread(png).shape[0] > 500
    again = CliRunner().invoke(cli, ["phase", str(NORMAL_FORM), "--out", str(png)])
    assert again.exit_code == 2 and "already exists" in again.output


def test_figure_annotations(portrait):
    fig = phase_figure(portrait)
    texts = fig.get_suptitle() + " ".join(t.get_text() for ax in fig.axes for t in ax.texts)
    for needle in ("λ = λ1/λ2 = 2", "c/e = 7.000", "Table I bound 5.828", "threshold 3.330",
                   f"period T = {LIB.period:.6f}", f"multiplier P'(u*) = {LIB.multiplier:.6f}"):
        assert needle in texts, needle


def test_no_cycle_below_the_threshold(tmp_path):
    """c/e = 3 < b_sn(2) = 3.330: the command exits 0, says there is no cycle and draws without one."""
    png = tmp_path / "low.png"
    args = ["phase", str(NORMAL_FORM), "--set", "controller.barriers.controls=[3.0, -3.0]", "--out", str(png)]
    res = CliRunner().invoke(cli, args, catch_exceptions=False)
    assert res.exit_code == 0, res.output
    assert "no attracting barrier cycle" in res.output and "below the threshold 3.3302" in res.output
    assert png.exists()
    as_json = CliRunner().invoke(cli, args + ["--force", "--json"], catch_exceptions=False)
    assert as_json.exit_code == 0
    out = json.loads(as_json.output)                              # strict JSON: no NaN
    assert out["cycle_exists"] is False and out["library"] is None
    pp = phase_portrait_data(load_experiment(NORMAL_FORM, ["controller.barriers.controls=[3.0, -3.0]"]).experiment)
    assert not pp.cycle_exists and pp.cycle_curve is None and pp.study.fixed_point is None
    assert pp.study.sign_changes == 0
    assert not np.isfinite(pp.study.limits).any()                 # every iterate escapes
    assert not pp.region.trapping
    g = pp.study.half_sim[np.isfinite(pp.study.half_sim)] - pp.study.u_grid[np.isfinite(pp.study.half_sim)]
    assert (g < 0).all()                                          # H(u) < u: no fixed point
    assert "NO attracting barrier cycle" in " ".join(t.get_text() for ax in phase_figure(pp).axes for t in ax.texts)


def test_phase_rejects_other_plants(tmp_path):
    res = CliRunner().invoke(cli, ["phase", str(PAPER_CONFIGS / "double_pendulum_literal.yaml"),
                                   "--out", str(tmp_path / "x.png")])
    assert res.exit_code == 2 and "plant normal_form" in res.output
    assert not (tmp_path / "x.png").exists()


def test_trapping_region_absent_or_not_trapping_is_reported():
    exp = load_experiment(NORMAL_FORM, ["controller.barriers.controls=[4.0, -4.0]"]).experiment
    reg = trapping_region(normal_form_pair(exp))
    assert reg.exists and not reg.trapping       # c/e = 4: a cycle exists, but R is not trapping
    assert barrier_cycle(LAM, 4.0, attraction=False).exists


def test_points_in_polygon_agrees_with_matplotlib_paths(portrait):
    """The design library's crossing test against matplotlib's ``Path.contains_points`` (an independent
    implementation) on the trapping region R and on a non-convex star, for points away from the edges."""
    from matplotlib.path import Path as MplPath

    from hybridstab.design.phase_portrait import points_in_polygon

    rng = np.random.default_rng(3)
    angles = np.linspace(0.0, 2 * np.pi, 11)[:-1]
    star = np.stack([np.cos(angles), np.sin(angles)], axis=1) * np.where(np.arange(10) % 2, 0.4, 1.0)[:, None]
    for polygon in (portrait.region.polygon, star):
        lo, hi = polygon.min(axis=0), polygon.max(axis=0)
        pts = rng.uniform(lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo), size=(4000, 2))
        expected = MplPath(polygon).contains_points(pts)
        assert 0 < expected.sum() < len(pts)
        np.testing.assert_array_equal(points_in_polygon(pts, polygon), expected)
