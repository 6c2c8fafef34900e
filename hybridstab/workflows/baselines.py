"""Basin-size baselines (``hybridstab check``): recompute outcome counts, compare with stored ones.

A baselines file (``results/baselines.yaml``) lists configs, each with the reduced resolution it
is checked at (every grid axis gets ``n = resolution``; ``set`` holds further overrides, e.g. a
shorter ``integrator.t_max``) and the expected count of each outcome.

The default tolerance is ``{kind: exact}``: the computation is deterministic (same config, same
counts, whatever the threads, tiles or cluster), so a count that moves by one point, or a
one-point basin that vanishes, fails and is looked at. Opt-ins: ``{kind: absolute, count: K}``
allows ``|c - e| <= K``; ``{kind: binomial, sigmas: S, floor: F}`` allows a count ``c`` of an
outcome whose expected count is ``e`` on ``N`` points

    |c - e| <= allowed(e, N) = max(F, S * sqrt(N p (1 - p))),   p = e / N

S standard deviations of a count of N independent Bernoulli(p) points, never tighter than F
points: for files checked across platforms, where another CPU, compiler or libm may move a few
boundary points. An entry may carry its own ``tolerance``. Config paths are relative to the
baselines file.

A sampled config (``sample:``) is checked at ``n = resolution`` points (or its own n with
``resolution: null``), and its counts are the numbers of sampled points with each outcome. Unless
the entry says otherwise its tolerance is ``{kind: interval}``: an outcome passes when its expected
fraction e / N lies within the half-width of the recomputed fraction's confidence interval,
``|c - e| <= N * half_width`` (the run's own error bar; with the same seed on the same platform
the counts are reproduced exactly, so ``{kind: exact}`` is the strict choice there).

The counts are only ever written by :func:`update` (``hybridstab check --update``), atomically.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import yaml

from .. import __version__
from ..config import ConfigError, excerpt, load_experiment, read_text_file, safe_load_unique, yaml_problem
from ..outcomes import OUTCOME_NAMES
from ..io.atomic import atomic_write_text

FORMAT = "hybridstab-baselines/1"
DEFAULT_TOLERANCE = {"kind": "exact"}
DEFAULT_RESOLUTION = 21
#: the tolerance of a sampled config's entry that does not give its own
SAMPLED_TOLERANCE = {"kind": "interval"}

HEADER = """\
# Basin-size baselines for `hybridstab check`, the CI regression of basin sizes
# (tests/test_check.py runs `hybridstab check` on this file).
#
# Each entry: `config` (path relative to this file), `resolution` (every grid axis of the config
# gets n = resolution points, so a check takes seconds), `set` (further --set overrides, e.g. a
# shorter integrator.t_max), `n_points`, and `counts`, the expected number of grid points with
# each outcome. `config_sha256` and `hybridstab_version` record what produced the counts.
#
# Tolerance (`tolerance`, an entry may carry its own). The default is `{kind: exact}`: a grid
# survey is deterministic (fixed-step RK4 without fast-math, every point independent of threads,
# tiles and cluster; noise streams seeded by point index), so on one platform its counts come out
# the same every time, and any change, even one boundary point or a one-point basin vanishing, is
# a change of behaviour that a person should look at (and accept with --update). Opt-ins:
# `{kind: absolute, count: K}` allows |c - e| <= K; `{kind: binomial, sigmas: S, floor: F}`
# allows a count c of an outcome with expected count e on N points
#     |c - e| <= max(floor, sigmas * sqrt(N * p * (1 - p))),   p = e / N
# (S standard deviations of a count of N Bernoulli(p) points, never tighter than F points), for a
# file checked across platforms whose libm or CPU may move a few boundary points. A sampled config
# (sample:) is checked with `n = resolution` points; unless its entry says otherwise, a count
# passes when |c - e| <= N * (the half-width of the recomputed fraction's confidence interval)
# (`{kind: interval}`).
#
# Written by `hybridstab check --update`. Never edit the counts by hand: when a change of the
# basin sizes is intended, rerun that command deliberately and review the diff.
"""


@dataclass
class Entry:
    config: str                       # as written in the file
    path: Path                        # resolved
    resolution: int | None
    set: dict[str, Any]
    counts: dict[str, int] | None     # None: not computed yet (a new entry for --update)
    n_points: int | None = None
    tolerance: dict | None = None     # the entry's own, else the file's
    config_sha256: str | None = None
    hybridstab_version: str | None = None

    def overrides(self) -> list[str]:
        from ..arguments import override_text
        from .sweep import resolution_overrides

        base = [override_text(k, v) for k, v in self.set.items()]
        return resolution_overrides(self.path, base, self.resolution)

    def to_yaml_obj(self) -> dict:
        d: dict[str, Any] = {"config": self.config, "resolution": self.resolution, "set": dict(self.set)}
        if self.tolerance is not None:
            d["tolerance"] = dict(self.tolerance)
        d["n_points"] = self.n_points
        d["counts"] = dict(self.counts or {})
        d["config_sha256"] = self.config_sha256
        d["hybridstab_version"] = self.hybridstab_version
        return d


@dataclass
class Baselines:
    path: Path
    tolerance: dict
    entries: list[Entry] = field(default_factory=list)

    def find(self, config: str | Path) -> Entry | None:
        target = Path(config).resolve()
        return next((e for e in self.entries if e.path == target), None)

    def dump(self) -> str:
        body = {"format": FORMAT, "tolerance": dict(self.tolerance),
                "baselines": [e.to_yaml_obj() for e in self.entries]}
        return HEADER + yaml.safe_dump(body, sort_keys=False, default_flow_style=None, width=100)

    def write(self) -> Path:
        return atomic_write_text(self.path, self.dump())


#: the keys each tolerance kind takes
TOLERANCE_KEYS = {"binomial": ("sigmas", "floor"), "absolute": ("count",), "exact": (), "interval": ()}


def _check_tolerance(tol: Any, where: str) -> dict:
    if not isinstance(tol, dict) or tol.get("kind") not in TOLERANCE_KEYS:
        raise ConfigError(f"{where}: key tolerance: expected {{kind: binomial, sigmas: S, floor: F}}, "
                          f"{{kind: absolute, count: K}}, {{kind: exact}} or {{kind: interval}} (sampled configs), "
                          f"got {excerpt(tol)}.")
    need = TOLERANCE_KEYS[tol["kind"]]
    for k in need:
        v = tol.get(k)
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not v >= 0 or not math.isfinite(v):
            raise ConfigError(f"{where}: key tolerance.{k}: expected a number >= 0, got {excerpt(v)}.")
    extra = set(tol) - {"kind", *need}
    if extra:
        raise ConfigError(f"{where}: key tolerance.{sorted(extra)[0]}: unknown key for kind {tol['kind']}.")
    return dict(tol)


def load_baselines(path: str | Path, *, missing_ok: bool = False) -> Baselines:
    """Read and check a baselines file (ConfigError, i.e. exit 2, on anything malformed)."""
    path = Path(path)
    if not path.exists():
        if missing_ok:
            return Baselines(path, dict(DEFAULT_TOLERANCE))
        raise ConfigError(f"{path}: baselines file does not exist (create it with `hybridstab check "
                          f"--update --baselines {path} CONFIG...`).")
    text = read_text_file(path, "baselines file")
    try:
        data = safe_load_unique(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: malformed YAML: {yaml_problem(exc)}.") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ConfigError(f"{path}: not a baselines file: expected a mapping with format: {FORMAT}.")
    unknown = set(data) - {"format", "tolerance", "baselines"}
    if unknown:
        raise ConfigError(f"{path}: key {excerpt(sorted(map(str, unknown))[0], 60)}: unknown key; expected format, tolerance, baselines.")
    tol = _check_tolerance(data.get("tolerance", DEFAULT_TOLERANCE), str(path))
    items = data.get("baselines") or []
    if not isinstance(items, list):
        raise ConfigError(f"{path}: key baselines: expected a list of entries, got {type(items).__name__}.")
    out = Baselines(path, tol)
    allowed = {"config", "resolution", "set", "tolerance", "n_points", "counts", "config_sha256",
               "hybridstab_version"}
    for i, item in enumerate(items):
        where = f"{path}: baselines[{i}]"
        if not isinstance(item, dict) or not isinstance(item.get("config"), str):
            raise ConfigError(f"{where}: expected a mapping with a config path.")
        unknown = set(item) - allowed
        if unknown:
            raise ConfigError(f"{where}: key {excerpt(sorted(map(str, unknown))[0], 60)}: unknown key; expected one of {', '.join(sorted(allowed))}.")
        res = item.get("resolution")
        if res is not None and (not isinstance(res, int) or isinstance(res, bool) or res < 2):
            raise ConfigError(f"{where}: key resolution: expected an integer >= 2 (or null for the config's grid), got {excerpt(res)}.")
        sets = item.get("set") or {}
        if not isinstance(sets, dict):
            raise ConfigError(f"{where}: key set: expected a mapping of dotted keys to values, got {excerpt(sets)}.")
        counts = item.get("counts")
        if counts is not None:
            if not isinstance(counts, dict) or not all(
                    isinstance(k, str) and isinstance(v, int) and not isinstance(v, bool) and v >= 0
                    for k, v in counts.items()):
                raise ConfigError(f"{where}: key counts: expected a mapping of outcome names to counts >= 0, got {excerpt(counts)}.")
            bad = sorted(set(counts) - set(OUTCOME_NAMES))
            if bad:
                raise ConfigError(f"{where}: key counts.{excerpt(bad[0], 60)}: unknown outcome; expected {', '.join(OUTCOME_NAMES)}.")
        n_points = item.get("n_points")
        if n_points is not None and (not isinstance(n_points, int) or isinstance(n_points, bool) or n_points < 1):
            raise ConfigError(f"{where}: key n_points: expected a positive integer (or none before the first "
                              f"--update), got {excerpt(n_points, 40)}.")
        config_path = Path(item["config"])
        resolved = (config_path if config_path.is_absolute() else path.parent / config_path).resolve()
        out.entries.append(Entry(
            config=item["config"], path=resolved, resolution=res, set=dict(sets),
            counts=None if counts is None else {k: int(counts.get(k, 0)) for k in OUTCOME_NAMES},
            n_points=item.get("n_points"),
            tolerance=None if item.get("tolerance") is None else _check_tolerance(item["tolerance"], where),
            config_sha256=item.get("config_sha256"), hybridstab_version=item.get("hybridstab_version")))
    return out


def allowed_deviation(expected: int, n_points: int, tol: dict, half_width: float | None = None) -> float:
    """The largest |count - expected| that passes (see the module docstring); ``half_width`` is
    the recomputed fraction's interval half-width (kind ``interval``)."""
    if tol["kind"] == "absolute":
        return float(tol["count"])
    if tol["kind"] == "exact":
        return 0.0
    if tol["kind"] == "interval":
        if half_width is None:
            raise ConfigError("tolerance {kind: interval} applies to sampled configs only (sample:); a grid "
                              "has no sampling interval: use kind binomial, absolute or exact.")
        return n_points * half_width
    p = expected / n_points if n_points else 0.0
    p = min(max(p, 0.0), 1.0)
    return max(float(tol["floor"]), float(tol["sigmas"]) * math.sqrt(n_points * p * (1.0 - p)))


@dataclass
class Comparison:
    outcome: str
    expected: int
    got: int
    allowed: float

    @property
    def delta(self) -> int:
        return self.got - self.expected

    @property
    def ok(self) -> bool:
        return abs(self.delta) <= self.allowed + 1e-9


@dataclass
class Measured:
    entry: Entry
    counts: dict[str, int]
    n_points: int
    config_sha256: str
    wall_seconds: float
    comparisons: list[Comparison]
    shape: tuple[int, ...]
    name: str = ""
    #: the reduced survey's result (for the figure of a failing entry)
    result: Any = field(default=None, repr=False, compare=False)

    @property
    def label(self) -> str:
        """``name (config path relative to the working folder)`` for messages."""
        import os

        try:
            shown = os.path.relpath(self.entry.path)
        except ValueError:
            shown = str(self.entry.path)
        if shown.startswith(".." + os.sep + ".."):
            shown = str(self.entry.path)
        return f"{self.name} ({shown})"

    @property
    def ok(self) -> bool:
        return all(c.ok for c in self.comparisons) and (
            self.entry.n_points is None or self.entry.n_points == self.n_points)


def measure(entry: Entry, tolerance: dict, *, threads: int | None = None, backend=None,
            should_stop: Callable[[], bool] | None = None) -> Measured:
    """Run the entry's reduced survey and compare its counts with the entry's (if any);
    ``backend``: where its tiles run (:mod:`hybridstab.execution`). When ``should_stop()`` turns
    true the survey ends with :class:`hybridstab.surveys.SurveyInterrupted`."""
    from ..surveys import run_survey

    t0 = time.perf_counter()
    try:
        loaded = load_experiment(entry.path, entry.overrides())
    except ConfigError as exc:
        raise ConfigError(f"baselines entry {entry.config}: {exc}") from None
    result = run_survey(loaded, threads=threads, backend=backend, should_stop=should_stop)
    counts = result.counts
    n = int(result.outcome.size)
    comps = []
    if entry.counts is not None:
        ref_n = entry.n_points or n
        tol = entry.tolerance or (SAMPLED_TOLERANCE if result.sampled else tolerance)
        half = ({k: f.half_width for k, f in result.fractions.items()} if result.sampled
                else dict.fromkeys(OUTCOME_NAMES))
        try:
            comps = [Comparison(k, entry.counts.get(k, 0), counts[k],
                                allowed_deviation(entry.counts.get(k, 0), ref_n, tol, half[k]))
                     for k in OUTCOME_NAMES]
        except ConfigError as exc:
            raise ConfigError(f"{entry.path}: {exc}") from None
    return Measured(entry, counts, n, loaded.sha256, time.perf_counter() - t0, comps, result.outcome.shape,
                    loaded.experiment.name, result)


def measure_all(entries: Sequence[Entry], tolerance: dict, *, threads: int | None = None, backend=None,
                should_stop: Callable[[], bool] | None = None):
    """:func:`measure` of each entry, yielded in order. On a distributed ``backend`` the entries
    run at once (each from a thread of this process), so the cluster has all their tiles.
    ``should_stop`` is every survey's (the first stopped one raises SurveyInterrupted)."""
    if backend is None or not backend.distributed:
        for e in entries:
            yield measure(e, tolerance, threads=threads, should_stop=should_stop)
        return
    from ..execution.backends import surveys_at_once

    stopped = threading.Event()

    def stop_now() -> bool:
        return stopped.is_set() or (should_stop is not None and should_stop())

    yield from surveys_at_once(lambda e: measure(e, tolerance, threads=threads, backend=backend,
                                                 should_stop=stop_now), entries, on_interrupt=stopped.set)


def select(baselines: Baselines, configs: Sequence[str | Path], *, add_missing: bool = False,
           resolution: int | None = None) -> list[Entry]:
    """The entries for ``configs`` (all when empty); unknown configs are added if ``add_missing``,
    at ``resolution`` (default: :data:`DEFAULT_RESOLUTION` points per grid axis, a sampled
    config's own n)."""
    if not configs:
        return list(baselines.entries)
    chosen = []
    for c in configs:
        e = baselines.find(c)
        if e is None:
            if not add_missing:
                raise ConfigError(f"{c}: no baseline for this config in {baselines.path} (add one with "
                                  f"`hybridstab check --update --baselines {baselines.path} {c}`).")
            p = Path(c).resolve()
            if not p.is_file():
                raise ConfigError(f"{c}: config file does not exist.")
            rel = Path(_relpath(p, baselines.path.parent.resolve()))
            res = resolution
            if res is None and not load_experiment(p).experiment.sampled:
                res = DEFAULT_RESOLUTION
            e = Entry(config=rel.as_posix(), path=p, resolution=res, set={}, counts=None)
            baselines.entries.append(e)
        chosen.append(e)
    return chosen


def _relpath(p: Path, start: Path) -> str:
    import os

    try:
        return os.path.relpath(p, start)
    except ValueError:          # another drive (Windows)
        return str(p)


def update(baselines: Baselines, measured: Sequence[Measured]) -> Path:
    """Store the measured counts in their entries and rewrite the file atomically."""
    for m in measured:
        e = m.entry
        e.counts = dict(m.counts)
        e.n_points = m.n_points
        e.config_sha256 = m.config_sha256
        e.hybridstab_version = __version__
    return baselines.write()
