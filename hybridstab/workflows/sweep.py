"""Parameter sweeps (``hybridstab sweep``): one survey per combination of config overrides.

``--vary KEY=V1,V2,...`` gives the values of one key by dotted path (as ``--set``); several
``--vary`` flags give their cartesian product (the first key varies slowest). The values are
parsed as one YAML flow sequence, ``[V1,V2,...]``, so commas inside brackets or braces do not split:
``controller.barriers.controls=[5,3,1,-1,-3,-5],[4,2,1,-1,-2,-4]`` is two lists. Each
combination runs in this process (the compiled kernel is shared) at a reduced grid resolution
(every grid axis gets ``n = resolution`` points) and its captured fraction and outcome counts
form one row of the table, with each named target's and each attractor's fraction when the
config has them (:mod:`.fraction_columns`). With exactly two varied keys the table is also drawn
as a heat map (of the captured fraction).
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
import yaml

from ..arguments import override_text
from ..config import ConfigError, excerpt, load_experiment, safe_load_unique
from ..outcomes import OUTCOME_NAMES
from ..io.atomic import atomic_write_text
from .fraction_columns import (ATTRACTOR_PREFIX, TARGET_PREFIX, fraction_cells, fraction_header, summary_fractions,
                               union_names)

_KEY = re.compile(r"[A-Za-z0-9_\-]+(\.[A-Za-z0-9_\-]+)*")


def parse_vary(text: str) -> tuple[str, list[Any]]:
    """``'a.b=1,[2,3],x'`` -> ``('a.b', [1, [2, 3], 'x'])`` (a YAML flow sequence of the values)."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not _KEY.fullmatch(key):
        raise ConfigError(f"--vary {excerpt(text)}: expected KEY=V1,V2,... with KEY a dotted path such as "
                          "controller.barriers.controls.")
    try:
        values = safe_load_unique(f"[{raw}]")
    except yaml.YAMLError as exc:
        problem = getattr(exc, "problem", None) or str(exc)
        raise ConfigError(f"--vary {excerpt(text)}: the values are not a valid comma-separated YAML list "
                          f"({problem}); quote the flag for the shell and balance brackets.") from None
    if not isinstance(values, list) or not values:
        raise ConfigError(f"--vary {excerpt(text)}: expected at least one value after '='.")
    return key, values


def value_label(value: Any) -> str:
    """Short text for a value in tables and on axes: ``5``, ``0.25``, ``[5, 3, 1]``, ``auto``."""
    if isinstance(value, str):
        return value
    return json.dumps(value, separators=(", ", ": "))


def resolution_overrides(config: str | Path, overrides: Sequence[str], resolution: int | None) -> list[str]:
    """``overrides`` plus ``grid.axes.<axis>.n=resolution`` for every grid axis (after ``overrides``);
    for a sampled config, ``sample.n=resolution`` (the number of points)."""
    overrides = list(overrides)
    if resolution is None:
        return overrides
    if resolution < 2:
        raise ConfigError(f"--resolution: expected an integer >= 2 (points per grid axis), got {resolution}.")
    exp = load_experiment(config, overrides).experiment
    if exp.sampled:
        return overrides + [f"sample.n={int(resolution)}"]
    return overrides + [f"grid.axes.{a}.n={int(resolution)}" for a in exp.grid.axes]


@dataclass
class SweepRow:
    index: int
    values: dict[str, Any]
    name: str
    n_points: int
    counts: dict[str, int]
    captured_fraction: float
    wall_seconds: float
    config_sha256: str
    output: str | None = None
    #: a sampled survey's captured fraction with its interval (keys fraction, low, high, method)
    captured: dict | None = None
    confidence: float | None = None
    #: with named targets: each target's captured fraction (name -> fraction, low, high, method)
    target_fractions: dict[str, dict] | None = None
    #: with attractors: each attractor's fraction, then ``unresolved`` (as ``target_fractions``)
    attractor_fractions: dict[str, dict] | None = None

    def fractions_json(self) -> dict:
        """``target_fractions`` and ``attractor_fractions`` of the row's JSON, where it has them."""
        return {key: value for key, value in (("target_fractions", self.target_fractions),
                                              ("attractor_fractions", self.attractor_fractions)) if value is not None}


@dataclass
class SweepResult:
    config: str
    name: str
    keys: list[str]
    values: dict[str, list[Any]]
    resolution: int | None
    rows: list[SweepRow] = field(default_factory=list)
    wall_seconds: float = 0.0
    #: the unit of each varied key that is a state coordinate's value ("" for the others)
    units: dict[str, str] = field(default_factory=dict)

    def to_json(self) -> dict:
        return {
            "config": self.config, "name": self.name, "resolution": self.resolution,
            "vary": {k: self.values[k] for k in self.keys}, "units": dict(self.units),
            "n_combinations": len(self.rows),
            "wall_seconds": self.wall_seconds,
            "rows": [{"index": r.index, "values": r.values, "name": r.name, "n_points": r.n_points,
                      "counts": r.counts, "captured_fraction": r.captured_fraction,
                      **({"captured": r.captured, "confidence": r.confidence} if r.captured is not None else {}),
                      **r.fractions_json(),
                      "wall_seconds": r.wall_seconds, "config_sha256": r.config_sha256, "output": r.output}
                     for r in self.rows],
        }

    @classmethod
    def from_json(cls, doc: dict) -> "SweepResult":
        """The sweep written by :func:`write_sweep` as ``<stem>.json`` (to redraw its figure)."""
        keys = list(doc["vary"])
        rows = [SweepRow(index=r["index"], values=r["values"], name=r["name"], n_points=r["n_points"],
                         counts=r["counts"], captured_fraction=r["captured_fraction"],
                         wall_seconds=r["wall_seconds"], config_sha256=r["config_sha256"], output=r.get("output"),
                         captured=r.get("captured"), confidence=r.get("confidence"),
                         target_fractions=r.get("target_fractions"), attractor_fractions=r.get("attractor_fractions"))
                for r in doc["rows"]]
        return cls(config=doc["config"], name=doc["name"], keys=keys, values=dict(doc["vary"]),
                   resolution=doc.get("resolution"), rows=rows, wall_seconds=doc.get("wall_seconds", 0.0),
                   units=dict(doc.get("units") or {}))

    def figure(self):
        """The sweep's figure: a curve for one varied key, a heat map for two (ValueError otherwise)."""
        from ..plots.sweep import curve_figure, heatmap_figure

        if len(self.keys) == 1:
            return curve_figure(self)
        if len(self.keys) == 2:
            return heatmap_figure(self)
        raise ValueError(f"a sweep of {len(self.keys)} keys has no figure (one key: a curve, two: a heat map)")

    def value_labels(self, key: str) -> list[str]:
        """:func:`value_label` of each value of the varied ``key``, in sweep order."""
        return [value_label(v) for v in self.values[key]]

    def to_csv(self) -> str:
        """The table as CSV: one line per combination; with named targets or attractors, their
        fraction columns (the union over the rows: ``fraction_columns``)."""
        targets = union_names(r.target_fractions for r in self.rows)
        attractors = union_names(r.attractor_fractions for r in self.rows)
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["index", *self.keys, "n_points", "captured_fraction", "captured_low", "captured_high",
                    "interval_method", *OUTCOME_NAMES, *fraction_header(TARGET_PREFIX, targets),
                    *fraction_header(ATTRACTOR_PREFIX, attractors), "wall_seconds"])
        for r in self.rows:
            c = r.captured
            interval = ["", "", ""] if c is None else [repr(c["low"]), repr(c["high"]), c["method"]]
            w.writerow([r.index, *[value_label(r.values[k]) for k in self.keys], r.n_points,
                        repr(r.captured_fraction), *interval, *[r.counts[k] for k in OUTCOME_NAMES],
                        *fraction_cells(r.target_fractions, targets), *fraction_cells(r.attractor_fractions, attractors),
                        f"{r.wall_seconds:.3f}"])
        return buf.getvalue()

    def fraction_grid(self) -> np.ndarray:
        """Captured fraction as an array over the varied keys' values (first key first)."""
        shape = tuple(len(self.values[k]) for k in self.keys)
        return np.array([r.captured_fraction for r in self.rows]).reshape(shape)


#: the most combinations one sweep runs (each is validated before anything runs)
MAX_COMBINATIONS = 10_000


def prepare_sweep(config: str | Path, vary: Sequence[str], resolution: int | None = None,
                  overrides: Sequence[str] = ()):
    """Parse ``vary`` and load (validate) every combination before anything runs.

    Returns ``(keys, values, [(combination, LoadedConfig), ...])``; a combination that does not
    validate is a :class:`ConfigError` naming it.
    """
    if not vary:
        raise ConfigError("sweep: give at least one --vary KEY=V1,V2,...")
    parsed = [parse_vary(v) for v in vary]
    keys = [k for k, _ in parsed]
    dup = sorted({k for k in keys if keys.count(k) > 1})
    if dup:
        raise ConfigError(f"--vary: key {dup[0]} is given more than once; list all its values in one --vary.")
    values = dict(parsed)
    total = math.prod(len(v) for v in values.values())
    if total > MAX_COMBINATIONS:
        raise ConfigError(f"--vary: {' x '.join(str(len(values[k])) for k in keys)} = {total} combinations; a sweep "
                          f"runs at most {MAX_COMBINATIONS} (split it into several sweeps).")
    runs = []
    for combo in itertools.product(*(values[k] for k in keys)):
        combination = dict(zip(keys, combo))
        combo = [*overrides, *(override_text(k, v) for k, v in combination.items())]
        try:
            loaded = load_experiment(config, resolution_overrides(config, combo, resolution))
        except ConfigError as exc:
            what = ", ".join(f"{k}={value_label(v)}" for k, v in combination.items())
            raise ConfigError(f"sweep combination {what}: {exc}") from None
        runs.append((combination, loaded))
    return keys, values, runs


def run_sweep(config: str | Path, vary: Sequence[str], *, resolution: int | None = None,
              overrides: Sequence[str] = (),
              threads: int | None = None, progress_factory: Callable[[int], Callable[[int], None]] | None = None,
              save_dir: str | Path | None = None, backend=None, prepared=None) -> SweepResult:
    """Run every combination in memory; with ``save_dir`` also write ``save_dir/<name>_sweep/<index>.h5``.

    ``backend`` (:mod:`hybridstab.execution`): on a distributed one the combinations run at once
    (:func:`~hybridstab.execution.backends.surveys_at_once`), so the cluster has all their tiles to work on;
    the rows come out in combination order either way. ``prepared``: what :func:`prepare_sweep`
    returned for these arguments (it is called otherwise).
    """
    import threading
    from ..io.lock import run_lock
    from ..io.results import write_result
    from ..initial_conditions import initial_conditions
    from ..surveys import run_survey

    keys, values, runs = prepared or prepare_sweep(config, vary, resolution, overrides)
    distributed = backend is not None and backend.distributed
    if not distributed:
        from ..execution.backends import set_threads

        set_threads(threads)
    name = runs[0][1].experiment.name
    sweep = SweepResult(config=str(config), name=name, keys=keys, values=values, resolution=resolution,
                        units=key_units(keys, runs[0][1].experiment.plant_model))
    total = sum(initial_conditions(loaded.experiment).n_points for _, loaded in runs)
    progress = progress_factory(total) if progress_factory else None
    if progress is not None and distributed:
        progress = _serialized(progress)

    stop = threading.Event()

    def one(index: int, combination: dict, loaded) -> SweepRow:
        result = run_survey(loaded, threads=threads, progress=progress, backend=backend, should_stop=stop.is_set)
        output = None
        if save_dir is not None:
            path = Path(save_dir) / f"{name}_sweep" / f"{index:03d}.h5"
            with run_lock(path):                  # never replaces a live run's output
                output = str(write_result(path, result, force=True, extra_summary={"sweep_values": combination}))
        captured = result.fractions["captured"].as_dict() if result.sampled else None
        by_target, by_attractor = summary_fractions(result.summary())
        return SweepRow(index=index, values=combination, name=result.name, n_points=int(result.outcome.size),
                        counts=result.counts,
                        captured_fraction=captured["fraction"] if captured else result.captured_fraction,
                        wall_seconds=result.wall_seconds, config_sha256=result.config_sha256, output=output,
                        captured=captured, confidence=result.sample_run.confidence if result.sampled else None,
                        target_fractions=by_target, attractor_fractions=by_attractor)

    t0 = time.perf_counter()
    jobs = [(index, combination, loaded) for index, (combination, loaded) in enumerate(runs)]
    if distributed:
        from ..execution.backends import surveys_at_once

        sweep.rows.extend(surveys_at_once(lambda job: one(*job), jobs, on_interrupt=stop.set))
    else:
        sweep.rows.extend(one(*job) for job in jobs)
    sweep.wall_seconds = time.perf_counter() - t0
    return sweep


def _serialized(progress: Callable[[int], None]) -> Callable[[int], None]:
    """``progress`` callable from several threads (one call at a time)."""
    import threading

    lock = threading.Lock()

    def call(k: int) -> None:
        with lock:
            progress(k)

    return call


def write_sweep(sweep: SweepResult, out_dir: str | Path, stem: str | None = None) -> dict[str, Path | None]:
    """Write ``<stem>.csv``, ``<stem>.json`` and, with one or two varied keys, ``<stem>.png`` in
    ``out_dir`` (a curve of the captured fraction, with its intervals for a sampled survey, or a
    heat map)."""
    out_dir = Path(out_dir)
    stem = stem or f"{sweep.name}_sweep"
    paths: dict[str, Path | None] = {"csv": out_dir / f"{stem}.csv", "json": out_dir / f"{stem}.json",
                                     "figure": out_dir / f"{stem}.png" if len(sweep.keys) in (1, 2) else None}
    if paths["figure"] is not None:
        from ..plots.sweep import plot_curve, plot_heatmap

        plot_heatmap(paths["figure"], sweep) if len(sweep.keys) == 2 else plot_curve(paths["figure"], sweep)
    else:            # no figure for this many keys: an earlier sweep's must not sit beside these numbers
        (out_dir / f"{stem}.png").unlink(missing_ok=True)
    doc = sweep.to_json() | {"csv": str(paths["csv"]),
                             "figure": None if paths["figure"] is None else str(paths["figure"])}
    atomic_write_text(paths["csv"], sweep.to_csv())
    atomic_write_text(paths["json"], json.dumps(doc, indent=2, allow_nan=False) + "\n")
    return paths


def key_units(keys, plant) -> dict[str, str]:
    """The unit of each varied key that is a value of one state coordinate (``grid.fixed.p1``,
    ``grid.axes.q1.min``, ``sample.region.q1.max``, ``classify.bounds.q1``...), else none."""
    units = dict(zip(plant.state_names, plant.state_units))
    out = {}
    for key in keys:
        parts = key.split(".")
        named = [p for p in parts[1:] if p in units]
        plain = parts[0] in ("grid", "sample", "classify") and named and parts[-1] not in ("n", "along")
        out[key] = units[named[-1]] if plain else ""
    return out


__all__ = ["SweepResult", "SweepRow", "parse_vary", "prepare_sweep", "run_sweep", "write_sweep",
           "value_label", "resolution_overrides", "key_units"]
