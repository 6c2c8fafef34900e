"""The Python API: configs from files or dicts, surveys, stored results, design (re-exported flat
by :mod:`hybridstab`).

    >>> import hybridstab as hs
    >>> cfg = hs.load_config("configs/paper/double_pendulum_hybrid.yaml", set={"grid.axes.q1.n": 5})
    >>> result = hs.survey(cfg)                  # a SurveyResult: .counts, .fractions, .to_xarray(), ...
    >>> result.save("results/mine.h5")           # doctest: +SKIP
    >>> hs.open_result("results/mine.h5")        # doctest: +SKIP

Configs are validated exactly as ``hybridstab run`` validates them: bad input raises
:class:`hybridstab.config.ConfigError` with the same one-paragraph message.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Mapping, Sequence

from .arguments import override_strings, path_argument, positive_int_argument, real_argument
from .config import ConfigError, LoadedConfig, experiment_from_mapping, load_experiment
from .result import SurveyResult

ConfigLike = LoadedConfig | str | Path | Mapping[str, Any]


def load_config(source: ConfigLike, *, set: Mapping[str, Any] | Sequence[str] | None = None,
                base_dir: str | Path | None = None) -> LoadedConfig:
    """A validated config from a YAML path, or from a mapping with the YAML's structure (relative
    include paths then resolve from ``base_dir``, default the working folder); ``set`` overrides
    keys by dotted path like ``--set`` (``{"grid.axes.q1.n": 81}``). A :class:`LoadedConfig` given
    with ``set`` is reloaded from its own resolved text with the overrides."""
    overrides = override_strings(set)
    if isinstance(source, LoadedConfig):
        if not overrides:
            return source
        from .config import safe_load_unique

        return experiment_from_mapping(safe_load_unique(source.yaml_text), overrides=overrides,
                                       base_dir=source.path.parent, origin=str(source.path))
    if isinstance(source, Mapping):
        base = "." if base_dir is None else path_argument(base_dir, "load_config: base_dir", "a folder")
        return experiment_from_mapping(source, base_dir=base, overrides=overrides)
    if not isinstance(source, (str, os.PathLike)):
        raise ConfigError(f"load_config: expected a path to a YAML config or a mapping (the config's keys), "
                          f"got {type(source).__name__}.")
    return load_experiment(path_argument(source, "load_config", "a YAML config"), overrides)


def survey(config: ConfigLike, *, set: Mapping[str, Any] | Sequence[str] | None = None,
           threads: int | None = None, scheduler: str | None = None, cluster: str | None = None) -> SurveyResult:
    """Run the survey of ``config`` (a path, a mapping or a :func:`load_config` result) in memory:
    every grid point, or the sample (in rounds with ``precision``), on ``threads`` threads (default
    all). Same config and seed, same numbers as ``hybridstab run``. ``scheduler`` (a dask
    scheduler's address) or ``cluster`` (``"local:N"``) run the tiles on dask.distributed, as the
    command's flags do (the config's ``execution:`` block otherwise)."""
    from .execution.cluster import open_backend
    from .execution.options import execution_for
    from .surveying import run_survey

    threads = positive_int_argument(threads, "survey: threads")
    loaded = load_config(config, set=set)
    with open_backend(execution_for(loaded.execution, scheduler, cluster), threads) as backend:
        return run_survey(loaded, threads=threads, backend=backend)


def open_result(path: str | Path) -> SurveyResult:
    """The :class:`SurveyResult` stored in a result file (``hybridstab run``'s ``.h5``)."""
    from .io.results import open_survey

    return open_survey(path_argument(path, "open_result", "a result file"))


def design_for(config: ConfigLike, *, set: Mapping[str, Any] | Sequence[str] | None = None) -> dict:
    """The design report of ``hybridstab design`` for ``config``: linearization, gains, closed-loop
    eigenvalues, switching normal, normal form and each barrier pair's c/e against Table I.

    (Not called ``design``: that is the name of the :mod:`hybridstab.design` package, the design
    computations on plant objects, which this runs on the config's plant, target and controller.)"""
    from .workflows.design import design_from_experiment

    return design_from_experiment(load_config(config, set=set).experiment)


def bound(eigenvalue_ratio: float) -> float:
    """Table I of the paper: the least c/e > 1 of Theorem 2.1 for lambda = lambda1 / lambda2 > 1."""
    from .design.table1 import table1_bound

    lam = real_argument(eigenvalue_ratio, "bound: eigenvalue_ratio")
    if lam <= 1.0:
        raise ConfigError(f"bound: eigenvalue_ratio: expected lambda = lambda1/lambda2 > 1, got {lam!r}.")
    return table1_bound(lam)
