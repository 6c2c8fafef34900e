"""Orbit summaries grouped into attractors (hybridstab.attractors): synthetic summaries whose
attractors are known by construction, checked against that construction."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hybridstab.attractors import (Tolerances, attractor_counts, find_attractors, grid_attractor_fractions,
                                   sampled_attractor_fractions)
from hybridstab.errors import ConfigError
from hybridstab.orbits import OrbitSummary
from hybridstab.outcomes import Outcome
from hybridstab.sampling.design import SampleDesign

TOL = Tolerances(match_tolerance=1e-3, period_tolerance=1e-2, set_tolerance=0.1)
NO_ANGLES = np.array([False, False])


def summaries(kind, point, *, period=None, spread=None, lower=None, upper=None) -> OrbitSummary:
    """Summaries with the given kinds and points; boxes default to the point, spreads to 0."""
    point = np.asarray(point, dtype=float)
    n = len(kind)
    return OrbitSummary(kind=np.asarray(kind, dtype=np.int8),
                        period=np.full(n, np.nan) if period is None else np.asarray(period, dtype=float),
                        point=point, spread=np.zeros_like(point) if spread is None else spread,
                        lower=point.copy() if lower is None else lower, upper=point.copy() if upper is None else upper)


def bounded(n):
    return np.full(n, int(Outcome.BOUNDED), dtype=np.int8), np.full(n, -1, dtype=np.int8)


def two_fixed_points_and_a_cycle(n, seed):
    """``n`` points: fixed points at (1, 0) and (-1, 0) and a cycle of period 2 pi around (0, 0.5)
    of spread 0.3 and box +-0.5, each with noise a tenth of the tolerance; which one each point
    reaches (0, 1, 2)."""
    rng = np.random.default_rng(seed)
    which = rng.integers(0, 3, n)
    noise = 1e-4
    centers = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 0.5]])
    cycle = (which == 2)[:, None]
    point = centers[which] + rng.uniform(-noise, noise, (n, 2))
    spread = np.where(cycle, 0.3 + rng.uniform(-noise, noise, (n, 2)), 0.0)
    half = np.where(cycle, 0.5, 0.0)
    summary = summaries(np.where(which == 2, 1, 0), point, period=np.where(which == 2, 2 * math.pi, np.nan)
                        * (1 + rng.uniform(-1e-4, 1e-4, n)), spread=spread, lower=point - half, upper=point + half)
    return summary, which


def subset(s: OrbitSummary, idx) -> OrbitSummary:
    return OrbitSummary(*(a[idx] for a in s.arrays()))


def test_two_fixed_points_and_a_cycle_are_three_attractors_with_the_right_labels():
    s, which = two_fixed_points_and_a_cycle(600, seed=1)
    attractors, labels = find_attractors(s, *bounded(600), (), np.zeros((0, 2)), NO_ANGLES, TOL)
    assert [(a.name, a.kind) for a in attractors] == [("fp1", "fixed point"), ("fp2", "fixed point"),
                                                      ("po1", "periodic orbit")]
    # canonical order: the fixed point at x = -1 before the one at x = +1
    expected = np.array([1, 0, 2])[which]
    np.testing.assert_array_equal(labels, expected)
    assert labels.dtype == np.int16
    np.testing.assert_allclose(attractors[0].point, [-1.0, 0.0], atol=1e-4)
    np.testing.assert_allclose(attractors[2].period, 2 * math.pi, rtol=1e-4)
    np.testing.assert_allclose(attractors[2].spread, [0.3, 0.3], atol=1e-4)
    assert [a.count for a in attractors] == np.bincount(expected).tolist()


def test_points_farther_apart_than_twice_the_tolerance_are_separate_fixed_points():
    s = summaries([0, 0, 0], [[0.0, 0.0], [2.5e-3, 0.0], [0.4e-3, 0.9e-3]])
    attractors, labels = find_attractors(s, *bounded(3), (), np.zeros((0, 2)), NO_ANGLES, TOL)
    assert len(attractors) == 2
    assert labels[0] == labels[2] != labels[1]


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_labels_and_names_do_not_depend_on_the_order_or_the_subset_of_points(seed):
    s, _ = two_fixed_points_and_a_cycle(300, seed=seed)
    out, tgt = bounded(300)
    attractors, labels = find_attractors(s, out, tgt, (), np.zeros((0, 2)), NO_ANGLES, TOL)
    rng = np.random.default_rng(seed)
    perm = rng.permutation(300)
    permuted, plabels = find_attractors(subset(s, perm), out, tgt, (), np.zeros((0, 2)), NO_ANGLES, TOL)
    assert [a.name for a in permuted] == [a.name for a in attractors]
    assert plabels.tobytes() == labels[perm].tobytes()
    part = rng.choice(300, size=60, replace=False)
    if len(np.unique(labels[part])) == len(attractors):      # the subset reaches every attractor
        some, slabels = find_attractors(subset(s, part), *bounded(60), (), np.zeros((0, 2)), NO_ANGLES, TOL)
        assert [a.name for a in some] == [a.name for a in attractors]
        assert slabels.tobytes() == labels[part].tobytes()


def test_a_target_names_the_fixed_point_it_lies_on_and_captured_points_join_it():
    s, which = two_fixed_points_and_a_cycle(300, seed=2)
    out, tgt = bounded(300)
    out[:20], tgt[:20] = int(Outcome.CAPTURED), 0          # captured by "up": at (1, 0)
    out[20:30], tgt[20:30] = int(Outcome.CAPTURED), 1      # "far": no summary anywhere near it
    targets = np.array([[1.0 + 5e-4, 0.0], [5.0, 5.0]])
    attractors, labels = find_attractors(s, out, tgt, ("up", "far"), targets, NO_ANGLES, TOL)
    names = [a.name for a in attractors]
    assert names == ["fp1", "up", "far", "po1"]             # fixed points by x: -1, 1, 5
    up, far = names.index("up"), names.index("far")
    assert (labels[:20] == up).all() and (labels[20:30] == far).all()
    reached_up = (which == 0) & (out == int(Outcome.BOUNDED))
    assert (labels[reached_up] == up).all()
    assert attractors[up].count == 20 + reached_up.sum()
    assert attractors[far].point == (5.0, 5.0) and attractors[far].count == 10


def test_a_fixed_point_at_the_seam_of_an_angle_is_one_attractor():
    eps = 1e-4
    theta = np.array([math.pi - eps, -math.pi + eps, math.pi - 2 * eps, 3 * math.pi - eps])  # the last: wound once
    s = summaries([0] * 4, np.stack([theta, np.zeros(4)], axis=1))
    angles = np.array([True, False])
    attractors, labels = find_attractors(s, *bounded(4), (), np.zeros((0, 2)), angles, TOL)
    assert len(attractors) == 1 and (labels == 0).all()
    a = attractors[0]
    assert -math.pi <= a.point[0] < math.pi and abs(abs(a.point[0]) - math.pi) < 2 * eps
    assert a.upper[0] - a.lower[0] < 4 * eps                 # an arc across the seam, not the whole circle
    assert a.lower[0] <= a.point[0] <= a.upper[0]
    # without the angle mask they are three separate points
    assert len(find_attractors(s, *bounded(4), (), np.zeros((0, 2)), NO_ANGLES, TOL)[0]) == 3


def test_two_symmetric_chaotic_sets_stay_two():
    rng = np.random.default_rng(3)
    n = 400
    side = rng.choice([-1.0, 1.0], n)
    mean = np.stack([0.2 * side, np.zeros(n)], axis=1) + rng.normal(0, 0.002, (n, 2))
    spread = 0.5 * (1 + rng.normal(0, 0.01, (n, 2)))
    s = summaries([2] * n, mean, spread=spread, lower=mean - 1.5, upper=mean + 1.5)
    attractors, labels = find_attractors(s, *bounded(n), (), np.zeros((0, 2)), NO_ANGLES, TOL)
    assert [a.name for a in attractors] == ["set1", "set2"]
    np.testing.assert_array_equal(labels, (side > 0).astype(np.int16))
    assert attractors[0].point[0] == pytest.approx(-0.2, abs=0.01)


def test_escaped_and_diverged_points_reach_divergence_and_unsummarized_ones_are_unresolved():
    point = np.array([[0.0, 0.0]] * 5)
    s = summaries([0, -1, -1, -1, 0], point)
    s.point[1:4] = np.nan
    out = np.array([Outcome.BOUNDED, Outcome.BOUNDED, Outcome.ESCAPED, Outcome.DIVERGED, Outcome.ESCAPED],
                   dtype=np.int8)
    attractors, labels = find_attractors(s, out, np.full(5, -1, np.int8), (), np.zeros((0, 2)), NO_ANGLES, TOL)
    assert [(a.name, a.kind, a.count) for a in attractors] == [("fp1", "fixed point", 1),
                                                               ("divergence", "divergence", 3)]
    assert labels.tolist() == [0, -1, 1, 1, 1]
    none, _ = find_attractors(s, bounded(5)[0], np.full(5, -1, np.int8), (), np.zeros((0, 2)), NO_ANGLES, TOL)
    assert [a.name for a in none] == ["fp1"]                  # no divergence pseudo-attractor without escapes


def test_periodic_orbits_of_a_section_compare_their_section_points_and_periods():
    point = np.array([[0.3, 0.1], [0.3 + 2e-4, 0.1], [0.3, 0.1], [0.9, 0.0]])
    s = summaries([1] * 4, point, period=[2.0, 2.0, 4.0, 2.0])
    attractors, labels = find_attractors(s, *bounded(4), (), np.zeros((0, 2)), NO_ANGLES, TOL, section=True)
    assert len(attractors) == 3 and labels[0] == labels[1] and len(set(labels[[0, 2, 3]].tolist())) == 3
    assert sorted(a.period for a in attractors) == [2.0, 2.0, 4.0]


def test_a_hundred_thousand_random_summaries_are_grouped():
    rng = np.random.default_rng(4)
    n = 100_000
    kind = rng.integers(-1, 3, n)
    point = rng.uniform(-1, 1, (n, 3))
    spread = np.where((kind > 0)[:, None], rng.uniform(0.1, 0.2, (n, 3)), 0.0)
    s = summaries(kind, point, period=np.where(kind == 1, rng.uniform(1, 2, n), np.nan), spread=spread,
                  lower=point - spread, upper=point + spread)
    out = rng.choice([Outcome.BOUNDED, Outcome.ESCAPED], n, p=[0.9, 0.1]).astype(np.int8)
    tol = Tolerances(match_tolerance=0.05, period_tolerance=0.05, set_tolerance=0.5)
    attractors, labels = find_attractors(s, out, np.full(n, -1, np.int8), (), np.zeros((0, 3)),
                                         np.array([True, False, False]), tol)
    assert sum(a.count for a in attractors) == int((labels >= 0).sum())
    assert ((labels == -1) == ((kind == -1) & (out == Outcome.BOUNDED))).all()


def test_tolerances_far_below_the_spread_are_a_clear_error():
    rng = np.random.default_rng(5)
    s = summaries([0] * 40_000, rng.uniform(-1, 1, (40_000, 2)))
    with pytest.raises(ConfigError, match="attractors found, more than the 32767"):
        find_attractors(s, *bounded(40_000), (), np.zeros((0, 2)), NO_ANGLES, Tolerances(1e-6, 1e-2, 0.1))


def test_grid_fractions_sum_to_one_and_match_the_counts():
    s, which = two_fixed_points_and_a_cycle(500, seed=6)
    s.kind[:37] = -1
    attractors, labels = find_attractors(s, *bounded(500), (), np.zeros((0, 2)), NO_ANGLES, TOL)
    counts = attractor_counts(labels, attractors)
    assert list(counts) == ["fp1", "fp2", "po1", "unresolved"] and counts["unresolved"] == 37
    assert sum(counts.values()) == 500
    fractions = grid_attractor_fractions(labels, attractors)
    assert math.isclose(sum(f.fraction for f in fractions.values()), 1.0)
    assert all(f.fraction == counts[name] / 500 and f.method == "grid" for name, f in fractions.items())


@pytest.mark.parametrize("method", ["uniform", "sobol"])
def test_sampled_fractions_have_intervals_around_the_counted_fraction(method):
    s, which = two_fixed_points_and_a_cycle(512, seed=7)
    attractors, labels = find_attractors(s, *bounded(512), (), np.zeros((0, 2)), NO_ANGLES, TOL)
    design = SampleDesign(method=method, seed=0, names=("x",), axis_index=(0,), law=("uniform",), a=np.zeros(1),
                          b=np.ones(1), base_state=np.zeros(2), replicates=1 if method == "uniform" else 8,
                          n_points=512)
    fractions = sampled_attractor_fractions(labels, attractors, design, 0.95)
    counts = attractor_counts(labels, attractors)
    assert math.isclose(sum(f.fraction for f in fractions.values()), 1.0)
    for name, f in fractions.items():
        assert f.fraction == pytest.approx(counts[name] / 512)
        assert f.low <= f.fraction <= f.high
        assert f.method == ("wilson" if method == "uniform" or counts[name] == 0 else "student_t")


def test_a_cycle_measured_at_multiples_of_its_period_is_one_attractor_of_the_fundamental_period():
    """Without a section, a trajectory whose return missed the tolerance once measures 2P or 3P
    on the same orbit: one attractor, period P; a cycle elsewhere stays apart."""
    s, which = two_fixed_points_and_a_cycle(300, seed=4)
    cycle = np.flatnonzero(which == 2)
    s.period[cycle[::3]] *= 2.0
    s.period[cycle[1::7]] *= 3.0
    attractors, labels = find_attractors(s, *bounded(300), (), np.zeros((0, 2)), NO_ANGLES, TOL)
    assert [a.kind for a in attractors] == ["fixed point", "fixed point", "periodic orbit"]
    np.testing.assert_allclose(attractors[2].period, 2 * math.pi, rtol=1e-3)
    np.testing.assert_array_equal(labels, np.array([1, 0, 2])[which])
    moved = summaries([1], [[3.0, 0.5]], period=[4 * math.pi], spread=np.array([[0.3, 0.3]]),
                      lower=np.array([[2.5, 0.0]]), upper=np.array([[3.5, 1.0]]))
    both = OrbitSummary(*(np.concatenate([a, b]) for a, b in zip(s.arrays(), moved.arrays())))
    attractors, _ = find_attractors(both, *bounded(301), (), np.zeros((0, 2)), NO_ANGLES, TOL)
    assert [a.kind for a in attractors].count("periodic orbit") == 2


def test_attractors_that_share_a_mean_are_named_by_their_boxes_whatever_the_noise():
    """Three cycles that a cyclic permutation of the coordinates maps onto each other (as the
    Thomas system's): their means all lie within noise of the origin, so the rounded means tie and
    the boxes must decide the names, the same for every noise draw."""
    boxes = [((-1.0, -0.5, -0.2), (0.2, 0.5, 1.0)), ((-0.2, -1.0, -0.5), (1.0, 0.2, 0.5)),
             ((-0.5, -0.2, -1.0), (0.5, 1.0, 0.2))]
    names_by_box = []
    for seed in range(6):
        rng = np.random.default_rng(seed)
        which = np.repeat([0, 1, 2], 40)
        point = rng.uniform(-1e-5, 1e-5, (120, 3))
        lower = np.array([boxes[k][0] for k in which]) + rng.uniform(-1e-5, 1e-5, (120, 3))
        upper = np.array([boxes[k][1] for k in which]) + rng.uniform(-1e-5, 1e-5, (120, 3))
        s = OrbitSummary(kind=np.ones(120, dtype=np.int8), period=np.full(120, 37.2), point=point,
                         spread=np.full((120, 3), 0.4), lower=lower, upper=upper)
        attractors, labels = find_attractors(s, *bounded(120), (), np.zeros((0, 3)), np.zeros(3, dtype=bool), TOL)
        assert len(attractors) == 3
        names_by_box.append([attractors[labels[40 * k]].name for k in range(3)])
    assert all(names == names_by_box[0] for names in names_by_box), names_by_box
