"""hybridstab synthesize: the construction, the search on common random numbers, the winner's
re-measurement and verification, the files, and bad specs refused with exit 2."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from hybridstab.config import experiment_from_mapping, load_experiment
from hybridstab.initial_conditions import make_design
from hybridstab.problem import build_problem
from hybridstab.surveys import run_survey
from hybridstab.synthesis import Design, Evaluator, synthesize
from hybridstab.synthesis.search import Space, choose_step_robust, farthest_r2, ranked_distinct
from hybridstab_cli.main import cli

from .conftest import linear_tree, write_yaml

U = 1.5


def _saddle_tree(**extra) -> dict:
    """x1' = x1 + u, x2' = -x2: one real unstable eigenvalue, whose barrier pairs catch exactly the
    states with |x1| < c of the outermost pair (docs/commands.md, one unstable eigenvalue): over the
    region x1 in [-3, 3] the captured fraction grows with that control, up to the bound |x1| < U."""
    tree = linear_tree(a=(1.0, 0.0, 0.0, -1.0), b=(1.0, 0.0), integrator={"dt": 0.01, "t_max": 25.0},
                       controller={"linear": {"gains": [-3.0, 0.0], "enter_radius2": 0.002, "exit_radius2": 0.005}},
                       classify={"capture_radius2": 1e-6, "escape_radius": 20.0},
                       sample={"n": 64, "seed": 3, "method": "sobol", "scramblings": 4,
                               "region": {"x1": {"min": -3.0, "max": 3.0}, "x2": {"min": -1.0, "max": 1.0}}})
    tree.pop("grid")
    return {**tree, **extra}


def _design(outer: float) -> Design:
    return Design(controls=(0.3, outer), ratios=(2.0, 2.0), enter_r2=0.002, exit_r2=0.005)


def _evaluator(tree) -> Evaluator:
    tree = {**tree, "controller": {**tree["controller"], "u_max": U,
                                   "barriers": {"normal": "auto", "levels": [-0.1, 0.1], "controls": [0.2, -0.2]}}}
    exp = experiment_from_mapping(tree).experiment
    return Evaluator(build_problem(exp), make_design(exp).points())


def test_the_fraction_is_the_share_within_the_outer_control_and_common_to_every_candidate():
    """Common random numbers: one design evaluated twice gives identical outcomes; two designs are
    judged on the same points, and differ as the closed form says (|x1| < outer control)."""
    ev = _evaluator(_saddle_tree())
    x1 = ev.points[:, 0].copy()
    for outer in (0.6, 1.0, U):
        a, b = ev.outcomes(_design(outer)), ev.outcomes(_design(outer))
        np.testing.assert_array_equal(a, b)
        assert ev(_design(outer)) == np.mean(np.abs(x1) < outer)
    np.testing.assert_array_equal(ev.points[:, 0], x1)
    assert [f for _, f in ev.history] == sorted(f for _, f in ev.history)        # monotone in the outer control
    assert ev(Design(controls=(1.0, 1.0), ratios=(2.0, 2.0), enter_r2=0.002, exit_r2=0.005)) == -1.0  # one level


@pytest.fixture(scope="module")
def synthesized(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("synth")
    config = write_yaml(tmp / "saddle.yaml", _saddle_tree())
    seen = []
    report = synthesize(load_experiment(config), tmp / "out", u_max=U, pairs=2, budget=12, seed=1,
                        progress=lambda k, best: seen.append((k, best)))
    return report, seen, tmp


def test_the_search_reaches_the_bound_and_never_beyond(synthesized):
    report, seen, _ = synthesized
    s = report.summary
    exp = experiment_from_mapping(_saddle_tree()).experiment
    bound = float(np.mean(np.abs(make_design(exp).points()[:, 0]) < U))
    assert s["best"]["fraction"] == bound
    assert max(c["fraction"] for c in s["candidates"]) == bound and len(s["candidates"]) == s["evaluations"] <= 12
    assert all(c["constraints"]["max_abs_control_over_u_max"] <= 1 for c in s["candidates"])
    assert all(c["constraints"]["least_c_over_e_over_bound"] >= 1.25 - 1e-12 for c in s["candidates"])
    assert s["normal_form"]["dim"] == 1 and s["normal_form"]["bound"] == 1.0
    assert [k for k, _ in seen] == list(range(2, s["evaluations"] + 1))         # progress after each candidate
    assert [b for _, b in seen] == sorted(b for _, b in seen)


def test_the_winner_is_remeasured_on_fresh_points_and_verified(synthesized):
    report, _, _ = synthesized
    fresh, ver = report.summary["best"]["fresh"], report.summary["best"]["verify"]
    assert fresh["seed"] == 4 and fresh["n"] == 64
    exp = experiment_from_mapping(_saddle_tree(sample={**_saddle_tree()["sample"], "seed": 4})).experiment
    assert fresh["fraction"] == pytest.approx(np.mean(np.abs(make_design(exp).points()[:, 0]) < U))
    assert fresh["low"] <= fresh["fraction"] <= fresh["high"]
    assert ver["dt"] == 0.01 and ver["n"] == 64 and ver["flips"] == 0 and ver["passed"]


def test_the_written_config_runs_as_is_and_gives_the_best_fraction(synthesized):
    report, _, _ = synthesized
    files = report.files
    loaded = load_experiment(files["config"])
    assert loaded.experiment.controller.u_max == U
    barriers = yaml.safe_load(files["barriers"].read_text())
    assert list(loaded.experiment.controller.barriers.levels) == barriers["levels"]
    assert run_survey(loaded).fractions["captured"].fraction == report.summary["best"]["fraction"]
    stored = json.loads(files["json"].read_text())
    assert stored["best"]["fraction"] == report.summary["best"]["fraction"] and files["figure"].stat().st_size > 0


def test_the_search_is_deterministic_for_a_seed(synthesized, tmp_path):
    report, _, tmp = synthesized
    again = synthesize(load_experiment(tmp / "saddle.yaml"), tmp_path, u_max=U, pairs=2, budget=12, seed=1)
    assert again.summary["candidates"] == report.summary["candidates"]


def _refused(tmp_path, tree, *args) -> str:
    config = write_yaml(tmp_path / "c.yaml", tree)
    res = CliRunner().invoke(cli, ["synthesize", str(config), "--out", str(tmp_path / "o"), *args])
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output
    return res.output


@pytest.mark.parametrize("tree, args, names", [
    (_saddle_tree(), (), ["--u-max", "controller.u_max"]),
    (_saddle_tree(), ("--u-max", "-1"), ["--u-max"]),
    (_saddle_tree(), ("--u-max", "1", "--budget", "3"), ["--budget"]),
    (_saddle_tree(), ("--u-max", "1", "--pairs", "0"), ["--pairs"]),
    (linear_tree(a=(0.2, 1.0, -1.0, 0.1), controller={"linear": {"gains": [-1.0, -1.0]}}), ("--u-max", "1"),
     ["normal form", "unstable eigenvalues"]),
    (linear_tree(a=(1.0, 0.0, 0.0, -1.0), b=(1.0, 0.0),
                 grid={"axes": {"s": {"min": -1, "max": 1, "n": 3, "along": {"x1": 1}}}}), ("--u-max", "1"),
     ["grid.axes.s"]),
])
def test_bad_specs_are_refused(tmp_path, tree, args, names):
    output = _refused(tmp_path, tree, *args)
    for name in names:
        assert name in output, output


LIMITS = (0.8, U)


@pytest.fixture(scope="module")
def curve_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("curve")
    config = write_yaml(tmp / "saddle.yaml", _saddle_tree())
    res = CliRunner().invoke(cli, ["synthesize", str(config), "--u-max", ",".join(f"{u:g}" for u in LIMITS[::-1]),
                                   "--pairs", "2", "--budget", "12", "--seed", "1", "--out", str(tmp / "out")])
    return res, tmp


def test_the_limit_curve_gives_each_limits_verified_fraction_against_the_closed_form(curve_run):
    """One synthesis per U (in increasing order whatever the order given): the verified fraction
    on the fresh points is the share with |x1| < U there (the bound for one unstable eigenvalue),
    and each U's files are written as for one U, named by U."""
    res, tmp = curve_run
    assert res.exit_code == 0, res.output
    stored = json.loads((tmp / "out" / "lin_limit_curve.json").read_text())
    assert [r["u_max"] for r in stored["curve"]] == list(LIMITS)
    fresh = make_design(experiment_from_mapping(_saddle_tree(sample={**_saddle_tree()["sample"], "seed": 4}))
                        .experiment).points()[:, 0]
    for row in stored["curve"]:
        assert row["fraction"] == pytest.approx(np.mean(np.abs(fresh) < row["u_max"]))
        assert row["low"] <= row["fraction"] <= row["high"] and row["n"] == 64 and row["evaluations"] <= 12
        tag = f"_u{row['u_max']:g}"
        assert row["files"]["config"] == f"lin_synth{tag}.yaml"
        loaded = load_experiment(tmp / "out" / row["files"]["config"])
        assert loaded.experiment.name == f"lin_synth{tag}" and loaded.experiment.controller.u_max == row["u_max"]
        assert run_survey(loaded).fractions["captured"].fraction == row["search_fraction"]
        per_u = json.loads((tmp / "out" / row["files"]["json"]).read_text())
        assert per_u["best"]["fresh"]["fraction"] == row["fraction"]
        assert (row["step_changed"], row["step_rank"], row["step_passed"]) == (
            per_u["best"]["step_changed"], per_u["best"]["step_rank"], per_u["step_check"]["passed"])
    assert stored["step_check"]["max_share"] == 0.01 and stored["step_check"]["dt_factor"] == 0.5
    assert stored["curve"][0]["fraction"] < stored["curve"][1]["fraction"]
    assert (tmp / "out" / "lin_limit_curve.png").stat().st_size > 0
    table = [line.split() for line in res.output.splitlines() if line.split()[:1] in (["0.8"], ["1.5"])]
    assert [float(t[2]) for t in table] == pytest.approx([r["fraction"] for r in stored["curve"]], abs=5e-5)


def test_a_limit_curve_refuses_an_existing_file_before_any_search(tmp_path):
    config = write_yaml(tmp_path / "saddle.yaml", _saddle_tree())
    out = tmp_path / "out"
    out.mkdir()
    (out / "lin_synth_u1.5.json").write_text("{}")
    res = CliRunner().invoke(cli, ["synthesize", str(config), "--u-max", "0.8,1.5", "--budget", "5",
                                   "--out", str(out)])
    assert res.exit_code == 2 and "lin_synth_u1.5.json" in res.output, res.output
    assert sorted(p.name for p in out.iterdir()) == ["lin_synth_u1.5.json"]


@pytest.mark.parametrize("limits, shown", [("1,x", "1,x"), ("1,1", "given twice"), ("2,0", "0"), ("1,inf", "inf")])
def test_bad_limit_lists_are_refused(tmp_path, limits, shown):
    output = _refused(tmp_path, _saddle_tree(), "--u-max", limits)
    assert "--u-max" in output and shown in output, output


B_LOW, B_HIGH = 0.5, 1.0


def _uncertain_saddle_tree() -> dict:
    """The saddle with its control gain drawn per point, b1 ~ uniform[0.5, 1]: x1' = x1 + b1 u, so a
    barrier pair with c b1 / e > 1 traps the states with |x1| < b1 c of its outer control."""
    return _saddle_tree(uncertain={"plant.params.b1": {"uniform": [B_LOW, B_HIGH]}})


def _drawn_gain(exp, n) -> np.ndarray:
    return build_problem(exp).point_parameters(0, n)[:, exp.plant_model.param_names.index("b1")]


def test_a_robust_evaluation_meets_every_candidate_with_the_same_drawn_plants():
    """Common random numbers over plants: each point keeps its own drawn gain for every
    candidate, and the outcomes follow the closed form |x1| < b1 x outer control."""
    tree = _uncertain_saddle_tree()
    ev = _evaluator(tree)
    exp = experiment_from_mapping({**tree, "controller": {**tree["controller"], "u_max": U}}).experiment
    b = _drawn_gain(exp, ev.points.shape[0])
    assert b.min() >= B_LOW and b.max() < B_HIGH and np.unique(b).size == b.size
    strong = lambda outer: Design(controls=(0.3, outer), ratios=(10.0, 10.0), enter_r2=0.002, exit_r2=0.005)
    for outer in (0.8, U):
        np.testing.assert_array_equal(ev.outcomes(strong(outer)) == 0, np.abs(ev.points[:, 0]) < b * outer)
        np.testing.assert_array_equal(ev.outcomes(strong(outer)), ev.outcomes(strong(outer)))


def test_synthesize_robust_reaches_the_robust_bound_and_writes_a_config_that_measures_it(tmp_path):
    tree = _uncertain_saddle_tree()
    config = write_yaml(tmp_path / "saddle.yaml", tree)
    report = synthesize(load_experiment(config), tmp_path / "out", u_max=U, pairs=2, budget=40, seed=1, robust=True)
    s = report.summary
    exp = experiment_from_mapping(tree).experiment
    x1 = make_design(exp).points()[:, 0]
    bound = float(np.mean(np.abs(x1) < _drawn_gain(exp, x1.size) * U))
    assert s["robust"] and s["uncertain"] == tree["uncertain"]
    assert max(c["fraction"] for c in s["candidates"]) <= bound < float(np.mean(np.abs(x1) < U))
    assert s["best"]["fraction"] >= bound - 3 / x1.size
    loaded = load_experiment(report.files["config"])
    assert loaded.experiment.uncertain                           # the written config is the robust survey
    assert run_survey(loaded).fractions["captured"].fraction == s["best"]["fraction"]
    nominal = synthesize(load_experiment(config), tmp_path / "nominal", u_max=U, pairs=2, budget=12, seed=1)
    assert not nominal.summary["robust"] and nominal.summary["uncertain"] is None
    assert not load_experiment(nominal.files["config"]).experiment.uncertain
    assert nominal.summary["best"]["fraction"] > s["best"]["fraction"]


def test_robust_without_uncertain_plants_is_refused(tmp_path):
    output = _refused(tmp_path, _saddle_tree(), "--u-max", "1", "--robust")
    assert "--robust" in output and "uncertain" in output, output


def _named(i: int) -> Design:
    return Design(controls=(0.1 * (i + 1), 1.0), ratios=(2.0, 2.0), enter_r2=0.002, exit_r2=0.005)


def test_the_best_candidates_are_ranked_by_fraction_once_each_without_infeasible_ones():
    a, b, c, d = (_named(i) for i in range(4))
    history = [(a, 0.5), (b, 0.9), (a, 0.5), (c, -1.0), (d, 0.9), (b, 0.9)]
    assert ranked_distinct(history, 10) == [(b, 0.9), (d, 0.9), (a, 0.5)]
    assert ranked_distinct(history, 2) == [(b, 0.9), (d, 0.9)]


def test_a_step_artifact_loses_to_the_first_robust_candidate_and_the_rest_are_not_checked():
    """The best at dt changes 244 of 256 outcomes at dt/2 (a basin of the step) and is rejected;
    the next one changes 2 (within 1% of 256) and wins; the third is never checked."""
    a, b, c = (_named(i) for i in range(3))
    changes = {a: 244, b: 2, c: 0}
    asked = []

    def changed(design):
        asked.append(design)
        return changes[design], 256

    winner, checks = choose_step_robust([(a, 1.0), (b, 0.98), (c, 0.97)], changed, 0.01)
    assert winner.design == b and winner.fraction == 0.98 and winner.rank == 1 and asked == [a, b]
    assert [c.as_dict(0.01, c is winner)["verdict"] for c in checks] == [
        "rejected: 244 of 256 outcomes change at dt/2 (over 1%)", "kept"]


def test_when_no_candidate_is_robust_the_one_with_fewest_changes_wins_and_fails():
    a, b, c = (_named(i) for i in range(3))
    changes = {a: 40, b: 5, c: 5}
    winner, checks = choose_step_robust([(a, 1.0), (b, 0.9), (c, 0.95)], lambda d: (changes[d], 256), 0.01)
    assert winner.design == b and len(checks) == 3 and not winner.passes(0.01)
    assert winner.as_dict(0.01, True)["verdict"].startswith("kept: no checked candidate passes")


def _outcomes_at(config, dt: float | None = None) -> np.ndarray:
    overrides = [] if dt is None else [f"integrator.dt={dt!r}"]
    return run_survey(load_experiment(config, overrides)).points.outcome


def test_the_json_records_the_winners_step_check_against_surveys_at_both_steps(synthesized):
    """The winner's changed count is the number of the search's points whose outcome differs
    between surveys of the written config at dt and at dt/2."""
    report, _, _ = synthesized
    stored = json.loads(report.files["json"].read_text())
    step, best = stored["step_check"], stored["best"]
    kept = [c for c in step["checked"] if c["verdict"].startswith("kept")]
    assert len(kept) == 1 and kept[0]["levels"] == best["levels"] and kept[0]["rank"] == best["step_rank"]
    changed = int(np.sum(_outcomes_at(report.files["config"]) != _outcomes_at(report.files["config"], 0.005)))
    assert best["step_changed"] == kept[0]["changed"] == changed and kept[0]["n"] == stored["points"] == 64
    assert step["dt"] == 0.01 and step["max_share"] == 0.01 and step["passed"] == (changed <= 0.64)


def test_a_rejected_best_leaves_the_next_robust_candidate_as_the_written_design(tmp_path, monkeypatch):
    """With the best candidate at dt reported as changing every outcome at dt/2, the written design
    and the JSON's best are the second ranked candidate, and the rejection is recorded."""
    import hybridstab.synthesis.report as report_module

    measured = report_module._changed_at_half_step
    calls = []

    def first_is_an_artifact(evaluate, half, design):
        calls.append(design)
        k, n = measured(evaluate, half, design)
        return (n, n) if len(calls) == 1 else (k, n)

    monkeypatch.setattr(report_module, "_changed_at_half_step", first_is_an_artifact)
    config = write_yaml(tmp_path / "saddle.yaml", _saddle_tree())
    report = synthesize(load_experiment(config), tmp_path / "out", u_max=U, pairs=2, budget=12, seed=1)
    s = report.summary
    first, second = s["step_check"]["checked"][:2]
    assert first["rank"] == 0 and first["verdict"] == "rejected: 64 of 64 outcomes change at dt/2 (over 1%)"
    assert second["rank"] == 1 and second["verdict"] == "kept" and s["best"]["step_rank"] == 1
    assert s["best"]["levels"] == second["levels"] != first["levels"]
    assert run_survey(load_experiment(report.files["config"])).fractions["captured"].fraction == second["fraction"]


def test_the_enter_radius_may_reach_the_farthest_search_point_where_the_linear_law_acts_alone(synthesized):
    """The search's enter radius range reaches the farthest point's |x - target|^2 (here beyond
    the config's radius x 10), and a design at the top of that range hands every nearer point to
    the saturated linear law from the start: its outcomes are the linear law's alone."""
    report, _, _ = synthesized
    s = report.summary
    ev = _evaluator(_saddle_tree())
    farthest = float(np.max(np.sum(ev.points ** 2, axis=1)))
    low, high = s["enter_radius2_range"]
    assert low == pytest.approx(0.002 / 10) and high == pytest.approx(farthest) and farthest > 0.002 * 10
    space = Space(pairs=2, u_max=U, ratio_low=1.25, ratio_high=30.0, enter_r2=0.002,
                  region_r2=farthest_r2(ev.problem, ev.points))
    widest = space.design(np.array([hi for _, hi in space.bounds()]))
    assert widest.enter_r2 == pytest.approx(farthest)
    top = Design(controls=(0.3, U), ratios=(2.0, 2.0), enter_r2=widest.enter_r2, exit_r2=widest.exit_r2)
    inside = np.sum(ev.points ** 2, axis=1) < top.enter_r2
    assert inside.sum() == ev.points.shape[0] - 1
    np.testing.assert_array_equal(ev.outcomes(top)[inside], ev.outcomes(None)[inside])
    assert not np.array_equal(ev.outcomes(top), ev.outcomes(_design(0.6)))


def test_the_farthest_point_is_measured_with_angles_wrapped_as_the_kernel_does():
    from types import SimpleNamespace

    problem = SimpleNamespace(target=np.array([0.0, 1.0]), angle_mask=np.array([1, 0], dtype=np.uint8), wrap=True)
    points = np.array([[1.5 * np.pi, 1.0], [0.5, 2.0]])          # 3 pi / 2 is -pi / 2 from 0 on the circle
    assert farthest_r2(problem, points) == pytest.approx((np.pi / 2) ** 2)
    assert farthest_r2(SimpleNamespace(**{**vars(problem), "wrap": False}), points) == pytest.approx((1.5 * np.pi) ** 2)


def _lqr_saddle_tree(q: tuple[float, float] | None = None, t_max: float = 8.0) -> dict:
    """The saddle with a short horizon and the linear patch covering the whole region: x1 reaches
    the capture radius within t_max only when the saturated law's gain is strong, so the law's
    LQR weights decide outcomes. With ``q``, its linear law is LQR with Q = diag(q), R = 1."""
    tree = _saddle_tree(integrator={"dt": 0.01, "t_max": t_max})
    lin = {"gains": [-3.0, 0.0]} if q is None else {"lqr": {"Q": list(q), "R": 1.0}}
    tree["controller"] = {"linear": {**lin, "enter_radius2": 100.0, "exit_radius2": 400.0}, "u_max": U,
                          "barriers": {"normal": "auto", "levels": [-0.1, 0.1], "controls": [0.2, -0.2]}}
    return tree


def test_a_design_with_lqr_weights_runs_the_gains_the_config_resolves_for_them():
    """A candidate that chooses its linear law (Q = diag(q), R = 1) is judged with the gains a
    config with controller.linear.lqr of those weights resolves to: outcomes equal to that
    config's survey, weak and strong weights differing (so the gains do decide), and the gain on
    x1 the scalar Riccati solution -(1 + sqrt(1 + q1)), none on the uncontrolled x2."""
    from hybridstab.synthesis.report import _lqr_law

    exp = experiment_from_mapping(_lqr_saddle_tree()).experiment
    ev = Evaluator(build_problem(exp), make_design(exp).points(), lqr_gains=_lqr_law(exp))
    seen = {}
    for q in ((0.01, 1.0), (1e4, 1.0)):
        np.testing.assert_allclose(_lqr_law(exp)(q), [-(1 + np.sqrt(1 + q[0])), 0.0], rtol=1e-9, atol=1e-12)
        design = Design(controls=(0.3, U), ratios=(2.0, 2.0), enter_r2=100.0, exit_r2=400.0, lqr_q=q)
        seen[q] = ev.outcomes(design)
        reference = run_survey(experiment_from_mapping(_lqr_saddle_tree(q))).points.outcome
        np.testing.assert_array_equal(seen[q], reference)
    assert np.sum(seen[(1e4, 1.0)] == 0) > np.sum(seen[(0.01, 1.0)] == 0)


def test_a_search_of_the_linear_law_writes_the_lqr_weights_it_found(tmp_path):
    config = write_yaml(tmp_path / "saddle.yaml", _lqr_saddle_tree())
    report = synthesize(load_experiment(config), tmp_path / "out", u_max=U, pairs=2, budget=12, seed=1,
                        search_linear=True)
    s = report.summary
    assert s["search_linear"] and s["first"]["lqr_q"] == [1.0, 1.0]
    assert all(1e-2 <= q <= 1e4 for c in s["candidates"] for q in c["lqr_q"])
    written = load_experiment(report.files["config"]).experiment.controller.linear
    assert written.gains is None and written.poles is None
    assert np.diag(written.lqr.Q).tolist() == s["best"]["lqr_q"] and written.lqr.R == 1.0
    assert run_survey(load_experiment(report.files["config"])).fractions["captured"].fraction == s["best"]["fraction"]
    kept = synthesize(load_experiment(config), tmp_path / "kept", u_max=U, pairs=2, budget=12, seed=1)
    assert not kept.summary["search_linear"] and kept.summary["best"]["lqr_q"] is None
    assert load_experiment(kept.files["config"]).experiment.controller.linear.gains == [-3.0, 0.0]


def test_the_command_searches_the_linear_law_with_search_linear(tmp_path):
    config = write_yaml(tmp_path / "saddle.yaml", _lqr_saddle_tree())
    res = CliRunner().invoke(cli, ["synthesize", str(config), "--u-max", str(U), "--pairs", "2", "--budget", "6",
                                   "--search-linear", "--out", str(tmp_path / "o")])
    assert res.exit_code == 0, res.output
    stored = json.loads((tmp_path / "o" / "lin_synth.json").read_text())
    assert stored["search_linear"] and len(stored["best"]["lqr_q"]) == 2
    shown = ", ".join(f"{q:.4g}" for q in stored["best"]["lqr_q"])
    assert f"linear law: LQR with Q = diag({shown}), R = 1" in res.output
