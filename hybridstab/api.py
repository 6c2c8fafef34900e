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
import sys
from contextlib import contextmanager
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping, Sequence

from . import result as _result
from .arguments import (figure_path_argument, flag_argument, override_strings, path_argument, positive_int_argument,
                        real_argument)
from .config import ConfigError, LoadedConfig, experiment_from_mapping, load_experiment

ConfigLike = LoadedConfig | str | Path | Mapping[str, Any]


@dataclass(frozen=True, repr=False)
class SurveyResult(_result.SurveyResult):
    """A finished survey (:class:`hybridstab.result.SurveyResult`, what :func:`survey` and
    :func:`open_result` return) with the Python API's conveniences: :meth:`to_xarray`,
    :meth:`to_dataframe`, :meth:`plot` and :meth:`save`."""

    @classmethod
    def of(cls, result: _result.SurveyResult) -> "SurveyResult":
        """``result``'s record with these conveniences."""
        return cls(**{f.name: getattr(result, f.name) for f in fields(_result.SurveyResult)})

    def to_xarray(self):
        """The result as an :class:`xarray.Dataset` laid out like the file's ``/basin`` (or
        ``/samples``) group: coordinates, CF flag attributes, per-point variables (needs xarray)."""
        from .io.frames import to_dataset

        return to_dataset(self)

    def to_dataframe(self):
        """One row per point (needs pandas): the initial state, ``outcome`` (categorical),
        ``time_to_capture``, ``final_<state>``, ``final_mode`` and ``target`` (categoricals),
        ``switches``, ``steps`` (and the grid axes, or the sample's ``replicate``)."""
        from .io.frames import to_dataframe

        return to_dataframe(self)

    def plot(self, path=None):
        """The basin map (grid) or the samples figure as a matplotlib Figure; written to ``path``
        too when given (format from its suffix: .png, .svg or .pdf)."""
        from .plots.basin import result_figure
        from .plots.output import save_figure

        if path is not None:
            path = figure_path_argument(path, "SurveyResult.plot: path")
        fig = result_figure(self)
        if path is not None:
            save_figure(fig, path)
        return fig

    def save(self, path, *, force: bool = False):
        """Write the result file (netCDF-4 layout, atomically); refuses to overwrite unless ``force``.
        Holds the file's run lock while it writes, so a live run's output is never replaced
        (:class:`~hybridstab.errors.RunLockedError` instead, the files untouched)."""
        from .io.lock import run_lock
        from .io.results import write_result

        path = path_argument(path, "SurveyResult.save", "a result file")
        force = flag_argument(force, "SurveyResult.save: force")
        with run_lock(path):
            return write_result(path, self, force=force)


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
           threads: int | None = None, scheduler: str | None = None, cluster: str | None = None,
           progress: bool | None = None) -> SurveyResult:
    """Run the survey of ``config`` (a path, a mapping or a :func:`load_config` result) in memory:
    every grid point, or the sample (in rounds with ``precision``), on ``threads`` threads (default
    all). Same config and seed, same numbers as ``hybridstab run``. ``scheduler`` (a dask
    scheduler's address) or ``cluster`` (``"local:N"``) run the tiles on dask.distributed, as the
    command's flags do (the config's ``execution:`` block otherwise).

    ``progress``: a progress bar of the points finished (``tqdm.auto``: a widget in a notebook, text
    on stderr elsewhere). ``None`` (the default) shows it in a notebook (:func:`in_notebook`) or
    when stderr is a terminal; ``True`` always, ``False`` never (nothing is printed)."""
    from .execution.cluster import open_backend
    from .config import execution_for
    from .surveys import run_survey

    threads = positive_int_argument(threads, "survey: threads")
    progress = flag_argument(progress, "survey: progress")
    loaded = load_config(config, set=set)
    with open_backend(execution_for(loaded.execution, scheduler, cluster), threads) as backend, \
            progress_bar(loaded, show_progress(progress)) as advance:
        return SurveyResult.of(run_survey(loaded, threads=threads, backend=backend, progress=advance))


def in_notebook() -> bool:
    """Whether this runs in a Jupyter kernel (notebook, JupyterLab, VS Code, Colab, JupyterLite):
    the test ``tqdm.auto`` makes to choose its notebook widget."""
    return "ipykernel.zmqshell" in sys.modules or "IPython.utils._process_emscripten" in sys.modules


def show_progress(progress: bool | None) -> bool:
    """``progress``, or for None: in a notebook or when stderr is a terminal."""
    if progress is not None:
        return progress
    return in_notebook() or bool(getattr(sys.stderr, "isatty", lambda: False)())


def progress_total(loaded: LoadedConfig) -> int | None:
    """The points a survey of ``loaded`` computes, when known before it runs: a grid's, or a fixed
    sample's (None for a refined grid or a sample run in rounds to a precision)."""
    from .initial_conditions import make_grid, sample_rounds

    exp = loaded.experiment
    if exp.sampled:
        rounds = sample_rounds(exp)
        return rounds[0] if len(rounds) == 1 else None
    return None if exp.grid.refine is not None else make_grid(exp).n_points


@contextmanager
def progress_bar(loaded: LoadedConfig, show: bool) -> Iterator[Callable[[int], None] | None]:
    """A ``tqdm.auto`` bar over the points of ``loaded`` while the block runs, its ``update`` the
    progress callback (None, and no bar, when not ``show``)."""
    if not show:
        yield None
        return
    from tqdm.auto import tqdm

    with tqdm(total=progress_total(loaded), desc=loaded.experiment.name[:40], unit="pt") as bar:
        yield bar.update


def open_result(path: str | Path) -> SurveyResult:
    """The :class:`SurveyResult` stored in a result file (``hybridstab run``'s ``.h5``)."""
    from .io.results import open_survey

    return SurveyResult.of(open_survey(path_argument(path, "open_result", "a result file")))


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
