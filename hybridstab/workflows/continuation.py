"""Continuation of attractors across a parameter (``hybridstab continue``).

``--vary KEY=a:b:n`` gives n values of one config key (dotted path, as ``--set``), evenly spaced
from a to b, in that order. At each value the survey runs in memory (:func:`~hybridstab.surveys.run_survey`,
the config's ``classify.attractors`` finding its attractors), and its attractors are **matched**
to those of the value before (the last value whose survey ran):

* the distance of two attractors (:func:`attractor_distance`) is infinite unless their kinds
  agree; otherwise it is the max-norm distance of their points (angle coordinates wrapped) in
  units of ``match_tolerance * (1 + S)``, S the longer of their sizes (longest box side), and for
  periodic orbits also |log(P / P')| in units of log(1 + ``period_tolerance``): the larger of the
  two;
* pairs are matched greedily by increasing distance (:func:`match_attractors`), each attractor at
  most once; a pair further apart than ``max_distance`` is no match, and an attractor of the
  new value left unmatched is a new one.

Matched attractors carry one **continuation name** through the whole run: the first surveyed
value's canonical names (``fp1``, ``target``, ...); a new attractor later takes its target's name
when a target names it and that name is free, else the next free name of its kind (``fp3``,
``po2``, ...). A name is never given twice. An attractor that vanishes has fraction 0 from then
on (and before it appears); ``divergence`` and ``unresolved`` are categories of their own.

A value whose config does not load (an ``equilibrium: {solve: ...}`` that finds no root, a
target expression that cannot be evaluated, a value the schema refuses) or whose survey fails
on its input (gains that cannot be computed, too many attractors) is a **failed** step with its
one-line reason; the run goes on. A text that is not ``KEY=a:b:n``, a config without
``classify.attractors``, or a key none of whose values loads is a :class:`ConfigError` before any
survey runs.
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from ..arguments import override_text
from ..attractors import Attractor, Tolerances
from ..attractors.fractions import UNRESOLVED_NAME
from ..attractors.group import wrap_angles
from ..config import ConfigError, LoadedConfig, excerpt, load_experiment
from ..errors import UserError
from ..io.atomic import atomic_write_text, refuse_existing
from ..result import json_number
from ..sampling import Fraction, fraction_of
from .sweep import key_units

__all__ = ["DEFAULT_MAX_DISTANCE", "MAX_VALUES", "ContinuationPlan", "ContinuationResult", "ContinuationStep",
           "ContinuedAttractor", "attractor_distance", "continuation_paths", "match_attractors", "parse_range",
           "prepare_continuation", "refuse_existing_outputs", "run_continuation", "write_continuation"]

#: the most values one continuation runs
MAX_VALUES = 1000
#: the largest matching distance (in tolerance units, :func:`attractor_distance`) of one attractor
#: continued from one value to the next
DEFAULT_MAX_DISTANCE = 100.0
#: the category of the escaped and diverged points
DIVERGENCE = "divergence"

_KEY = re.compile(r"[A-Za-z0-9_\-]+(\.[A-Za-z0-9_\-]+)*")
_PREFIXES = {"fixed point": "fp", "periodic orbit": "po", "set": "set"}
_RANGE_EXPECTED = "expected KEY=a:b:n (n values from a to b, both finite numbers, n an integer from 2 to"


def parse_range(text: str) -> tuple[str, np.ndarray]:
    """``'plant.params.c=0:0.6:7'`` -> ``('plant.params.c', array([0, 0.1, ..., 0.6]))``: n values
    evenly spaced from a to b (a ConfigError naming --vary otherwise)."""
    expected = f"{_RANGE_EXPECTED} {MAX_VALUES}), with KEY a dotted path such as plant.params.c"
    key, sep, raw = str(text).partition("=")
    key = key.strip()
    parts = [p.strip() for p in raw.split(":")]
    if not sep or not _KEY.fullmatch(key) or len(parts) != 3:
        raise ConfigError(f"--vary {excerpt(text)}: {expected}.")
    try:
        a, b = float(parts[0]), float(parts[1])
        n = int(parts[2])
    except ValueError:
        raise ConfigError(f"--vary {excerpt(text)}: {expected}; not all of a, b, n are numbers.") from None
    if not (math.isfinite(a) and math.isfinite(b)):
        raise ConfigError(f"--vary {excerpt(text)}: {expected}; a and b must be finite.")
    if not 2 <= n <= MAX_VALUES:
        raise ConfigError(f"--vary {excerpt(text)}: {expected}; got n = {n}.")
    return key, np.linspace(a, b, n)


# ---------------------------------------------------------------------------------------------
# matching


def _size(a: Attractor) -> float:
    """The longest side of an attractor's box (0 for a fixed point)."""
    sides = np.asarray(a.upper, dtype=float) - np.asarray(a.lower, dtype=float)
    return float(np.max(sides, initial=0.0)) if np.all(np.isfinite(sides)) else 0.0


def attractor_distance(a: Attractor, b: Attractor, tolerances: Tolerances, angle_mask) -> float:
    """The descriptor distance of two attractors in units of their tolerances (module docstring):
    inf for different kinds or a divergence."""
    if a.kind != b.kind or a.kind == DIVERGENCE:
        return math.inf
    mask = np.asarray(angle_mask, dtype=bool).ravel()
    diff = wrap_angles(np.asarray(a.point, dtype=float) - np.asarray(b.point, dtype=float), mask)
    scale = tolerances.match_tolerance * (1.0 + max(_size(a), _size(b)))
    distance = float(np.max(np.abs(diff), initial=0.0)) / scale
    if a.kind == "periodic orbit":
        distance = max(distance, abs(math.log(a.period / b.period)) / math.log1p(tolerances.period_tolerance))
    return distance


def match_attractors(previous: Sequence[Attractor], current: Sequence[Attractor], tolerances: Tolerances,
                     angle_mask, max_distance: float = DEFAULT_MAX_DISTANCE) -> dict[int, tuple[int, float]]:
    """``{index in current: (index in previous, distance)}``: pairs within ``max_distance`` taken
    greedily by increasing distance (ties: the earlier attractors first), each attractor once."""
    pairs = sorted((d, i, j) for j, b in enumerate(previous) for i, a in enumerate(current)
                   if (d := attractor_distance(a, b, tolerances, angle_mask)) <= max_distance)
    matched: dict[int, tuple[int, float]] = {}
    taken: set[int] = set()
    for d, i, j in pairs:
        if i not in matched and j not in taken:
            matched[i] = (j, d)
            taken.add(j)
    return matched


# ---------------------------------------------------------------------------------------------
# the run


@dataclass(frozen=True)
class ContinuedAttractor:
    """One continued attractor at one value: its kind, period (NaN unless periodic), point, its
    ``fraction``, its name in that value's survey (``survey_name``) and its matching distance to
    the value before (None: new there)."""

    kind: str
    period: float
    point: tuple[float, ...]
    fraction: Fraction
    survey_name: str
    distance: float | None


@dataclass
class ContinuationStep:
    """One value of the continuation: ``reason`` says why it failed (None when its survey ran);
    ``attractors`` the continued attractors present, by continuation name; ``absent`` the
    fraction of a category no point reaches (0, with its interval for a sampled survey)."""

    index: int
    value: float
    reason: str | None = None
    n_points: int = 0
    wall_seconds: float = 0.0
    attractors: dict[str, ContinuedAttractor] = field(default_factory=dict)
    divergence: Fraction | None = None
    unresolved: Fraction | None = None
    absent: Fraction | None = None

    @property
    def ok(self) -> bool:
        return self.reason is None

    def fraction(self, name: str) -> Fraction | None:
        """The fraction of a category (a continuation name, ``divergence``, ``unresolved``); None
        for a failed step."""
        if not self.ok:
            return None
        if name == DIVERGENCE:
            return self.divergence
        if name == UNRESOLVED_NAME:
            return self.unresolved
        present = self.attractors.get(name)
        return present.fraction if present is not None else self.absent


@dataclass
class ContinuationResult:
    """A finished continuation: the varied ``key`` and its ``values``, the continued attractors'
    ``names`` (in order of first appearance) and ``kinds``, one step per value."""

    config: str
    name: str
    key: str
    values: list[float]
    unit: str
    max_distance: float
    names: list[str] = field(default_factory=list)
    kinds: dict[str, str] = field(default_factory=dict)
    steps: list[ContinuationStep] = field(default_factory=list)
    wall_seconds: float = 0.0

    @property
    def categories(self) -> list[str]:
        """Every category of the fractions: the continued attractors, ``divergence``, ``unresolved``."""
        return [*self.names, DIVERGENCE, UNRESOLVED_NAME]

    @property
    def sampled(self) -> bool:
        """Whether the surveys are sampled (their fractions have intervals)."""
        return any(s.ok and s.unresolved.method != "grid" for s in self.steps)

    def to_json(self) -> dict:
        return {"config": self.config, "name": self.name, "key": self.key, "unit": self.unit,
                "values": list(self.values), "max_distance": self.max_distance,
                "attractors": [{"name": n, "kind": self.kinds[n]} for n in self.names],
                "categories": self.categories, "wall_seconds": self.wall_seconds,
                "steps": [self._step_json(s) for s in self.steps]}

    def _step_json(self, s: ContinuationStep) -> dict:
        head = {"index": s.index, "value": s.value, "status": "ok" if s.ok else "failed", "reason": s.reason}
        if not s.ok:
            return head
        return head | {
            "n_points": s.n_points, "wall_seconds": s.wall_seconds,
            "fractions": {c: s.fraction(c).as_dict() for c in self.categories},
            "attractors": {n: {"kind": a.kind, "period": json_number(a.period), "point": [json_number(x) for x in a.point],
                               "fraction": a.fraction.as_dict(), "survey_name": a.survey_name,
                               "distance": a.distance}
                           for n, a in s.attractors.items()}}

    def to_csv(self) -> str:
        """One row per value: index, the value, status, points, then each category's fraction
        (empty for a failed value)."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["index", self.key, "status", "n_points", *self.categories])
        for s in self.steps:
            cells = [repr(s.fraction(c).fraction) for c in self.categories] if s.ok else [""] * len(self.categories)
            w.writerow([s.index, repr(s.value), "ok" if s.ok else "failed", s.n_points if s.ok else "", *cells])
        return buf.getvalue()

    def figure(self):
        """The stacked fractions against the parameter (:func:`hybridstab.plots.continuation.continuation_figure`)."""
        from ..plots.continuation import continuation_figure

        return continuation_figure(self)


@dataclass(frozen=True)
class ContinuationPlan:
    """What :func:`prepare_continuation` found: the key, its values, and each value's loaded
    config or the one-line reason it does not load."""

    config: str
    key: str
    values: np.ndarray
    loaded: tuple[LoadedConfig | str, ...]

    @property
    def first(self) -> LoadedConfig:
        """The first value's config that loads."""
        return next(x for x in self.loaded if isinstance(x, LoadedConfig))

    @property
    def name(self) -> str:
        return self.first.experiment.name


def _one_line(exc: BaseException) -> str:
    """An error's message on one line."""
    return " ".join(str(exc).split())


def prepare_continuation(config: str | Path, vary: str, overrides: Sequence[str] = ()) -> ContinuationPlan:
    """Parse ``vary`` and load every value's config before anything runs (module docstring)."""
    key, values = parse_range(vary)
    loaded: list[LoadedConfig | str] = []
    for value in values:
        try:
            loaded.append(load_experiment(config, [*overrides, override_text(key, float(value))]))
        except ConfigError as exc:
            loaded.append(_one_line(exc))
    plan = ContinuationPlan(str(config), key, values, tuple(loaded))
    if not any(isinstance(x, LoadedConfig) for x in loaded):
        raise ConfigError(f"--vary {excerpt(vary)}: the config loads at none of the {len(values)} values; at "
                          f"{key}={float(values[0])!r}: {loaded[0]}")
    if plan.first.experiment.classify.attractors is None:
        raise ConfigError(f"{config}: key classify.attractors: continue follows the attractors a survey finds; "
                          "expected classify.attractors in the config (e.g. classify: {attractors: auto}, or "
                          "--set classify.attractors=auto).")
    return plan


def run_continuation(plan: ContinuationPlan, *, threads: int | None = None,
                     max_distance: float = DEFAULT_MAX_DISTANCE,
                     progress_factory: Callable[[int], Callable[[int], None]] | None = None) -> ContinuationResult:
    """Run the survey of every value of ``plan`` in memory, in order, and continue its attractors."""
    from ..execution.backends import set_threads
    from ..initial_conditions import initial_conditions

    if not (isinstance(max_distance, (int, float)) and math.isfinite(max_distance) and max_distance > 0):
        raise ConfigError(f"--max-distance: expected a positive finite number, got {excerpt(max_distance)}.")
    set_threads(threads)
    first = plan.first
    out = ContinuationResult(config=plan.config, name=plan.name, key=plan.key, values=[float(v) for v in plan.values],
                             unit=key_units([plan.key], first.experiment.plant_model)[plan.key],
                             max_distance=float(max_distance))
    total = sum(initial_conditions(x.experiment).n_points for x in plan.loaded if isinstance(x, LoadedConfig))
    progress = progress_factory(total) if progress_factory else None
    namer = _Namer()
    t0 = time.perf_counter()
    for index, (value, loaded) in enumerate(zip(plan.values, plan.loaded)):
        step = ContinuationStep(index=index, value=float(value))
        out.steps.append(step)
        if not isinstance(loaded, LoadedConfig):
            step.reason = loaded
            continue
        try:
            result = _survey(loaded, threads, progress)
        except UserError as exc:
            step.reason = _one_line(exc)
            continue
        _continue_step(step, result, loaded, namer, max_distance)
    out.names, out.kinds = namer.names, namer.kinds
    out.wall_seconds = time.perf_counter() - t0
    return out


def _survey(loaded: LoadedConfig, threads, progress):
    from ..surveys import run_survey

    return run_survey(loaded, threads=threads, progress=progress)


class _Namer:
    """The continuation names given so far, and the attractors present at the last value surveyed."""

    def __init__(self):
        self.names: list[str] = []
        self.kinds: dict[str, str] = {}
        self.last: dict[str, Attractor] = {}
        self.started = False

    def new_name(self, a: Attractor, target_names: Sequence[str]) -> str:
        """The first surveyed value's canonical name; later a free target name, else the next free
        name of the kind."""
        taken = {*self.names, DIVERGENCE, UNRESOLVED_NAME}
        if a.name not in taken and (not self.started or a.name in target_names):
            name = a.name
        else:
            number = 1
            while (name := f"{_PREFIXES[a.kind]}{number}") in taken:
                number += 1
        self.names.append(name)
        self.kinds[name] = a.kind
        return name


def _continue_step(step: ContinuationStep, result, loaded: LoadedConfig, namer: _Namer, max_distance: float) -> None:
    """Fill ``step`` from its survey ``result``: match its attractors to the last value's and name them."""
    spec = loaded.experiment.classify.attractors
    tolerances = Tolerances(float(spec.match_tolerance), float(spec.period_tolerance), float(spec.set_tolerance))
    mask = loaded.experiment.plant_model.angle_mask().astype(bool)
    fractions = result.attractor_fractions
    current = [a for a in result.attractors if a.kind != DIVERGENCE]
    before = list(namer.last.items())
    matched = match_attractors([a for _, a in before], current, tolerances, mask, max_distance)
    present: dict[str, ContinuedAttractor] = {}
    for i, a in enumerate(current):
        if i in matched:
            name, distance = before[matched[i][0]][0], matched[i][1]
        else:
            name, distance = namer.new_name(a, result.target_names), None
        present[name] = ContinuedAttractor(a.kind, a.period, a.point, fractions[a.name], a.name, distance)
    namer.started = True
    namer.last = {n: a for n, a in zip(present, current)}
    step.attractors = present
    step.n_points = int(result.outcome.size)
    step.wall_seconds = float(result.wall_seconds)
    step.absent = _absent_fraction(result)
    step.divergence = fractions.get(DIVERGENCE, step.absent)
    step.unresolved = fractions[UNRESOLVED_NAME]


def _absent_fraction(result) -> Fraction:
    """The fraction of a category no point of ``result`` reaches: 0 (a sampled survey: with the
    interval of no hit among its points)."""
    if not result.sampled:
        return Fraction(0.0, 0.0, 0.0, "grid")
    design, n = result.design, result.outcome.size
    replicate = design.replicate(0, n) if design.replicated else None
    return fraction_of(np.zeros(n, dtype=bool), replicate, design.replicates, result.sample_run.confidence)


# ---------------------------------------------------------------------------------------------
# files


def continuation_paths(out_dir: str | Path) -> dict[str, Path]:
    """The files a continuation writes in ``out_dir``: continuation.json, .csv, .png."""
    out_dir = Path(out_dir)
    return {kind: out_dir / f"continuation.{suffix}" for kind, suffix in (("json", "json"), ("csv", "csv"),
                                                                           ("figure", "png"))}


def refuse_existing_outputs(out_dir: str | Path, *, force: bool) -> None:
    """Before any work: an existing output without ``force`` (or one that is not a regular file
    or symlink, even with it) is a ResultExistsError."""
    for path in continuation_paths(out_dir).values():
        refuse_existing(path, force=force)


def write_continuation(cont: ContinuationResult, out_dir: str | Path) -> dict[str, Path]:
    """Write continuation.csv, continuation.png and continuation.json in ``out_dir``, each
    atomically (the JSON last, naming the other two)."""
    from ..plots.continuation import plot_continuation

    paths = continuation_paths(out_dir)
    atomic_write_text(paths["csv"], cont.to_csv())
    plot_continuation(paths["figure"], cont)
    doc = cont.to_json() | {"csv": str(paths["csv"]), "figure": str(paths["figure"])}
    atomic_write_text(paths["json"], json.dumps(doc, indent=2, allow_nan=False) + "\n")
    return paths
