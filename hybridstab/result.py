"""A finished survey's results: the per-point record, the summary and the fractions (a plain
record: the Python API's conveniences, ``save``, ``plot``, ``to_xarray``, ``to_dataframe``, are
:class:`hybridstab.api.SurveyResult`'s)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from .outcomes import OUTCOME_NAMES
from .points import PointResults, StoredPoints
from .attractors.fractions import UNRESOLVED_NAME, grid_attractor_fractions, sampled_attractor_fractions
from .sampling import Fraction, SampleDesign, fraction_of

if TYPE_CHECKING:
    from .initial_conditions import Grid

def category_fractions(points: PointResults, target_names: tuple[str, ...], design: SampleDesign,
                       confidence: float) -> tuple[dict[str, Fraction], dict[str, Fraction]]:
    """Fraction with interval of every outcome, and of capture by every target."""
    rep = design.replicate(0, points.size) if design.replicated else None
    k = design.replicates
    outcome = points.outcome.ravel()
    by_outcome = {name: fraction_of(outcome == i, rep, k, confidence) for i, name in enumerate(OUTCOME_NAMES)}
    captured_by = (outcome == 0) & (points.target.ravel()[None, :] == np.arange(len(target_names))[:, None])
    by_target = {name: fraction_of(captured_by[i], rep, k, confidence) for i, name in enumerate(target_names)}
    return by_outcome, by_target


def fraction_table(summary: dict) -> tuple[list[str], list[dict]]:
    """The categories of a sampled summary's fractions (every outcome, then ``captured_by_<target>``
    for each target) and their fraction dicts, in that order: the ``category`` dimension of files
    and datasets."""
    categories = [*summary["fractions"], *(f"captured_by_{t}" for t in summary["fractions_by_target"])]
    return categories, [*summary["fractions"].values(), *summary["fractions_by_target"].values()]


def time_unit(config_yaml: str) -> str:
    """The time unit a resolved config's plant names (``units: {t: ...}``), "" when it names none."""
    from .display import stored_plant

    units = stored_plant(config_yaml).get("units")
    unit = units.get("t") if isinstance(units, dict) else None
    return unit if isinstance(unit, str) else ""


@dataclass(frozen=True)
class SampleRun:
    """How a sampled survey chose its size: ``n_requested`` (the config's n), the ``rounds``
    run (sizes), the ``precision`` asked for (None: a fixed n) and whether it was met."""

    n_requested: int
    rounds: tuple[int, ...]
    confidence: float
    precision: float | None = None
    precision_met: bool | None = None
    n_max: int | None = None


@dataclass(frozen=True)
class RefineRun:
    """How a refined grid (``grid.refine``) was computed: ``computed`` (grid-shaped bool) marks
    the points integrated, the others were inferred (:mod:`hybridstab.refine`); ``by_level`` the
    points computed at each level 0 .. ``levels``."""

    levels: int
    computed: np.ndarray
    by_level: tuple[int, ...] = ()

    @property
    def computed_points(self) -> int:
        return int(np.count_nonzero(self.computed))

    def summary(self) -> dict:
        """``refine`` of the JSON summary: levels, computed and full points, the computed share."""
        full = int(self.computed.size)
        return {"levels": self.levels, "coarse_shape": [(n - 1) // 2 ** self.levels + 1 for n in self.computed.shape],
                "computed_points": self.computed_points, "full_points": full,
                "computed_share": self.computed_points / full if full else 1.0,
                "computed_by_level": list(self.by_level)}


@dataclass(frozen=True)
class SurveyResult:
    """A finished survey: per-point results shaped like the grid, or flat over the sample
    (``points``: arrays in memory, or, for a result read from or written to a file, its
    :class:`~hybridstab.points.StoredPoints`, each field read when asked for), and its summary. ``design`` is the :class:`Grid` or the :class:`SampleDesign`.

    ``targets`` (m, n) are the states a trajectory can be captured by, named ``target_names``:
    row 0 the controller's target (``target``), further rows ``classify.targets``;
    ``points.target`` holds the capturing row per point (-1 where not captured).
    """

    name: str
    config_yaml: str
    config_sha256: str
    design: "Grid | SampleDesign"
    state_names: tuple[str, ...]
    state_units: tuple[str, ...]
    target: np.ndarray
    gains: np.ndarray | None
    normal: np.ndarray | None
    points: "PointResults | StoredPoints"
    wall_seconds: float
    threads: int
    target_names: tuple[str, ...] = ("target",)
    targets: np.ndarray | None = None
    #: names of the automaton's modes 0, 1, ... (barrier patches, then the linear patch)
    mode_names: tuple[str, ...] = ()
    extra: dict = field(default_factory=dict)
    #: for a sampled survey: how its size was chosen
    sample_run: SampleRun | None = None
    #: what fixes the per-point results (:func:`points_sha256`; a run reuses points only of its own)
    points_sha256: str = ""
    #: for a refined grid: which points were computed (the others inferred)
    refine: RefineRun | None = None
    #: with ``classify.attractors``: the attractors found (:class:`hybridstab.attractors.Attractor`,
    #: canonical order) and each point's label (shaped like the points; -1 unresolved)
    attractors: tuple | None = None
    attractor_labels: np.ndarray | None = None
    #: with ``classify.templates``: the name of the attractor each template reaches (None: unresolved)
    templates: dict | None = None

    outcome = property(lambda self: self.points.outcome)
    time_to_capture = property(lambda self: self.points.time_to_capture)
    final_state = property(lambda self: self.points.final_state)
    final_mode = property(lambda self: self.points.final_mode)
    switches = property(lambda self: self.points.switches)
    steps = property(lambda self: self.points.steps)
    target_index = property(lambda self: self.points.target)

    @property
    def sampled(self) -> bool:
        return isinstance(self.design, SampleDesign)

    @property
    def grid(self) -> "Grid":
        """The grid of a grid survey (AttributeError for a sampled one)."""
        if self.sampled:
            raise AttributeError("a sampled survey has no grid (see .design)")
        return self.design

    @property
    def fractions(self) -> dict[str, Fraction]:
        """The fraction of every outcome: with its confidence interval for a sampled survey; for a
        grid the fraction of its points, a deterministic area estimate without a sampling error
        (method ``grid``, low = high = fraction)."""
        return self._fractions()[0]

    @property
    def fractions_by_target(self) -> dict[str, Fraction]:
        """The fraction captured by each target (as :attr:`fractions`)."""
        return self._fractions()[1]

    def _fractions(self) -> tuple[dict[str, Fraction], dict[str, Fraction]]:
        if self.sampled:
            return category_fractions(self.points, self.target_names, self.design, self.sample_run.confidence)
        n = self.points.size

        def exact(count):
            return Fraction(count / n, count / n, count / n, "grid")

        return ({k: exact(v) for k, v in self.counts.items()},
                {k: exact(v) for k, v in self.captured_by_target.items()})

    @property
    def attractor_fractions(self) -> dict[str, Fraction]:
        """The fraction of the points that reaches each attractor, then ``unresolved`` (as
        :attr:`fractions`: with its interval for a sampled survey); {} without attractors."""
        if self.attractors is None:
            return {}
        if self.sampled:
            return sampled_attractor_fractions(self.attractor_labels, self.attractors, self.design,
                                               self.sample_run.confidence)
        return grid_attractor_fractions(self.attractor_labels, self.attractors)

    def attractor_summary(self) -> list[dict]:
        """Each attractor as JSON: name, kind, period, point, box, spread, count and fraction
        (with ``low``, ``high``, ``method``), then the unresolved points' count and fraction."""
        fractions = self.attractor_fractions
        out = []
        for a in self.attractors or ():
            out.append({"name": a.name, "kind": a.kind, "period": json_number(a.period), "point": _numbers(a.point),
                        "lower": _numbers(a.lower), "upper": _numbers(a.upper), "spread": _numbers(a.spread),
                        "count": a.count, "fraction": fractions[a.name].as_dict()})
        if self.attractors is not None:
            unresolved = fractions[UNRESOLVED_NAME]
            out.append({"name": UNRESOLVED_NAME, "kind": None,
                        "count": int((np.asarray(self.attractor_labels) < 0).sum()),
                        "fraction": unresolved.as_dict()})
        return out

    @property
    def counts(self) -> dict[str, int]:
        """Points per outcome name, counted block by block (:func:`block_counts`)."""
        c = block_counts(self.points.blocks("outcome"), len(OUTCOME_NAMES))
        return {name: int(c[i]) for i, name in enumerate(OUTCOME_NAMES)}

    @property
    def captured_by_target(self) -> dict[str, int]:
        """Captured points per target name (they add up to ``counts['captured']``), counted block
        by block."""
        captured = (target[outcome == 0] for outcome, target in zip(self.points.blocks("outcome"),
                                                                     self.points.blocks("target")))
        c = block_counts(captured, len(self.target_names))
        return {name: int(c[i]) for i, name in enumerate(self.target_names)}

    @property
    def captured_fraction(self) -> float:
        return self.counts["captured"] / self.points.size

    def summary(self) -> dict:
        """The JSON summary (``run --json`` prints it with ``output`` added).

        A grid survey gives its shape and axes; a sampled one its design (``sample``) and the
        ``fractions`` of every outcome (and ``fractions_by_target``), each with the keys
        ``fraction``, ``low``, ``high`` and ``method``.
        """
        # inferred points of a refined grid hold -1; read block by block (the points may be in a file)
        steps = sum(int(block[block > 0].sum()) for block in self.points.blocks("steps"))
        head = {"name": self.name, "n_points": int(self.points.size)}
        if self.sampled:
            run = self.sample_run
            by_outcome, by_target = self._fractions()
            head |= {
                "sample": self.design.spec() | {"n_requested": run.n_requested, "confidence": run.confidence,
                                                "precision": run.precision, "n_max": run.n_max,
                                                "precision_met": run.precision_met, "rounds": list(run.rounds)},
                "fractions": {k: f.as_dict() for k, f in by_outcome.items()},
                "fractions_by_target": {k: f.as_dict() for k, f in by_target.items()},
            }
        else:
            head |= {"grid_shape": list(self.grid.shape),
                     "axes": {n: [float(v[0]), float(v[-1]), len(v)] for n, v in zip(self.grid.names, self.grid.values)}}
            if self.refine is not None:
                head["refine"] = self.refine.summary()
        if self.attractors is not None:
            head["attractors"] = self.attractor_summary()
        if self.templates is not None:
            head["templates"] = dict(self.templates)
        return head | {
            "counts": self.counts,
            "captured_fraction": self.captured_fraction,
            "captured_by_target": self.captured_by_target,
            "wall_seconds": self.wall_seconds,
            "threads": self.threads,
            "rk4_steps": steps,
            "steps_per_second": steps / self.wall_seconds if self.wall_seconds > 0 else None,
            "config_sha256": self.config_sha256,
        }

    # -- how it shows (one line, a notebook's table)

    def _points_text(self) -> str:
        """How many points and how they were chosen: ``"1681 (grid q1 x q2 = 41 x 41)"``."""
        from .display import grid_text, sample_text

        if self.sampled:
            where = sample_text(self.design.method, self.design.names)
        else:
            where = grid_text(self.grid.names, self.grid.shape)
            if self.refine is not None:
                where += f", refined: {self.refine.computed_points} computed"
        return f"{self.points.size} ({where})"

    def _outcome_texts(self) -> dict[str, str]:
        """Each outcome's share: the count and percentage of a grid, the fraction and its
        interval of a sample."""
        from .display import interval, percent

        if self.sampled:
            return {k: interval(f) for k, f in self.fractions.items()}
        return {k: percent(v, self.points.size) for k, v in self.counts.items()}

    def __repr__(self) -> str:
        """One short line: name, plant, points and each outcome's share (not the config)."""
        from .display import clip, one_line, plant_label

        return one_line("SurveyResult", {"name": clip(self.name), "plant": plant_label(self.config_yaml),
                                         "points": self._points_text(), **self._outcome_texts()})

    def _repr_html_(self) -> str:
        """A notebook's table: name, plant, points, each outcome's share, the targets."""
        from .display import TARGETS_LISTED, clip, html_table, percent, plant_label

        rows = [("name", clip(self.name)), ("plant", plant_label(self.config_yaml)), ("points", self._points_text()),
                *self._outcome_texts().items()]
        if len(self.target_names) > 1:
            counts = list(self.captured_by_target.values())
            rows += [(f"captured by {clip(t, 24)}", percent(c, self.points.size))
                     for t, c in zip(self.target_names[:TARGETS_LISTED], counts)]
            if len(counts) > TARGETS_LISTED:
                rows.append((f"captured by the {len(counts) - TARGETS_LISTED} other targets",
                             percent(sum(counts[TARGETS_LISTED:]), self.points.size)))
        rows.append(("config_sha256", self.config_sha256[:16]))
        return html_table("SurveyResult", rows)


def block_counts(blocks, n_codes: int) -> np.ndarray:
    """How many of the values of ``blocks`` (arrays of codes 0 .. ``n_codes`` - 1) hold each code
    (int64, ``n_codes`` long at least): ``np.bincount`` of each block, added up, so no widened
    copy of more than one block is made."""
    total = np.zeros(n_codes, dtype=np.int64)
    for block in blocks:
        c = np.bincount(np.asarray(block).reshape(-1), minlength=n_codes)
        if c.size > total.size:
            total = np.concatenate([total, np.zeros(c.size - total.size, dtype=np.int64)])
        total[:c.size] += c
    return total


def json_number(x: float | None) -> float | None:
    """``x`` for JSON: None where it is None, NaN or infinite (JSON has no such numbers)."""
    return None if x is None or not math.isfinite(x) else float(x)


def _numbers(xs) -> list:
    return [json_number(float(x)) for x in xs]
