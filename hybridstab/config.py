"""Experiment configuration: YAML in, typed immutable objects out, errors that name file and key.

Loading is three steps, each of which can fail with a :class:`ConfigError` (one paragraph, naming
the file, the dotted key path and what was expected):

1. **read** the experiment YAML (``yaml.safe_load``) and inline the files it references by
   relative path: ``plant`` (or ``plant.model``) may name a plant YAML, ``controller.linear`` a gains
   YAML, ``controller.barriers`` a barrier YAML;
2. **override** keys by dotted path (``--set grid.axes.q1.n=41``; the value is parsed as YAML);
3. **validate** into :class:`Experiment` (pydantic v2, frozen, unknown keys forbidden) and check it
   against the plant (axis names are state coordinates, parameters exist, ...).

The resolved configuration (includes inlined, overrides applied) serializes back to YAML text;
its SHA-256 identifies a result.
"""

from __future__ import annotations

import copy
import functools
import hashlib
import json
import math
import re
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal, Mapping, Sequence, Union

import numpy as np
import yaml
from pydantic import (AllowInfNan, BaseModel, ConfigDict, Field, Strict, StrictFloat, StrictInt, StrictStr,
                      ValidationError, field_validator, model_serializer, model_validator)

from .plants import EQUATIONS, Plant, PlantLoadError, get_plant, is_registered, load_plant_file, plant_names
from .errors import ConfigError
from .execution.options import ExecutionOptions


class _ValueProblem(ValueError):
    """A validator's message that shows excerpts of the user's values, and ``problem``, the same
    without them (what is shown for values read from an included file)."""

    def __init__(self, message: str, problem: str):
        super().__init__(message)
        self.problem = problem


# ----------------------------------------------------------------------------- models


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


#: a finite number: YAML booleans (``true`` is not 1), strings, NaN and infinities are refused
Real = Annotated[float, Strict(), AllowInfNan(False)]
#: a number that may be infinite (radii and bounds that stand for "everywhere")
ExtendedReal = Annotated[float, Strict()]
#: an integer (not a boolean)
Integer = Annotated[int, Strict()]


#: a number or an expression (text) in a config: YAML booleans are refused, not read as 0/1
NumberOrExpression = Union[StrictInt, StrictFloat, StrictStr]


class EquilibriumSolve(_Model):
    """``equilibrium: {solve: [guess, ...]}``: F(x, u = 0) = 0 solved from the guess."""

    solve: list[NumberOrExpression] = Field(min_length=1)


_EQUATION_KEYS = ("states", "angles", "control", "equations", "equilibrium", "units")


class PlantConfig(_Model):
    """``plant``: which plant, and its parameter values (defaults fill the rest).

    ``model`` is a registered name (built in, or from an installed package's
    ``hybridstab.plants`` entry point), or ``equations`` with the plant written out here
    (``states``, ``angles``, ``control``, ``params``, ``equations``, ``equilibrium``, ``units``;
    see :mod:`hybridstab.plants.equations.plant`). ``python`` instead of ``model`` names a
    Python file defining ``PLANT``.
    """

    model: str | None = None
    python: str | None = None
    params: dict[str, Real] = {}
    name: str | None = Field(default=None, pattern=r"^[A-Za-z0-9_.\-]+$")
    description: str = ""
    states: list[StrictStr] | None = Field(default=None, min_length=1, max_length=64)
    angles: list[StrictStr] = []
    control: StrictStr | None = None
    equations: dict[str, NumberOrExpression] | None = None
    equilibrium: list[NumberOrExpression] | EquilibriumSolve | None = None
    units: dict[str, str] = {}

    @model_validator(mode="after")
    def _one_route(self) -> "PlantConfig":
        if (self.model is None) == (self.python is None):
            raise ValueError("expected exactly one of model (a registered plant name, equations, or a path "
                             "to a plant YAML file) or python (a path to a Python file defining PLANT)")
        if self.model == EQUATIONS:
            missing = [k for k in ("states", "equations") if getattr(self, k) is None]
            if missing:
                raise ValueError(f"model: equations needs {' and '.join(missing)}")
        else:
            given = [k for k in _EQUATION_KEYS if k in self.model_fields_set]
            if given:
                raise ValueError(f"{', '.join(given)} belong to model: equations, not to "
                                 + (f"model: {self.model}" if self.model else "python:"))
        return self

    @field_validator("model")
    @classmethod
    def _known(cls, v: str | None) -> str | None:
        if v is not None and v != EQUATIONS and not is_registered(v):
            expected = (f"expected one of: {', '.join(plant_names())}, {EQUATIONS} (a plant written as "
                        "equations) or a path to a plant YAML file")
            raise _ValueProblem(f"unknown plant {excerpt(v)}; {expected}", f"unknown plant; {expected}")
        return v

    @model_serializer(mode="wrap")
    def _only_what_applies(self, handler):
        """Dump only the keys of the route taken (``model`` and ``params`` for a registered
        plant), so a config's canonical text and hash do not depend on the other routes' fields."""
        data = handler(self)
        keep = {"params"} | ({"model"} if self.model is not None else {"python"})
        if self.model == EQUATIONS:
            keep |= {"name", "description", *_EQUATION_KEYS}
        elif self.description:
            keep.add("description")
        return {k: v for k, v in data.items() if k in keep and not (k == "name" and v is None)}

    @field_validator("params")
    @classmethod
    def _finite(cls, v: dict[str, float]) -> dict[str, float]:
        for k, x in v.items():
            if not math.isfinite(x):
                raise _ValueProblem(f"parameter {excerpt(k, 40)} must be finite, got {x}",
                                    f"parameter {excerpt(k, 40)} must be finite")
        return v


class LQRConfig(_Model):
    """``controller.linear.lqr``: weights of the cost integral of x'Qx + u'Ru. ``Q`` is the n x n
    matrix (n rows of n numbers) or its diagonal (a list of n numbers, read as the matrix with
    those numbers on its diagonal); ``R`` a positive number (or the 1 x 1 matrix ``[[r]]``)."""

    Q: list[list[Real]]
    R: list[list[Real]] | Real

    @field_validator("Q", mode="before")
    @classmethod
    def _diagonal(cls, q: Any) -> Any:
        """A list without rows, ``[q1, ..., qn]``, is the diagonal matrix diag(q1, ..., qn)."""
        if isinstance(q, list) and q and not any(isinstance(x, list) for x in q):
            return [[x if i == j else 0.0 for j in range(len(q))] for i, x in enumerate(q)]
        return q

    @field_validator("Q")
    @classmethod
    def _square(cls, q: list[list[float]]) -> list[list[float]]:
        if not q or any(len(row) != len(q) for row in q):
            got = (f"{len(q)} rows of lengths {excerpt(sorted({len(r) for r in q}))}" if q else "an empty list")
            raise ValueError(f"expected a square matrix (n rows of n numbers) or its diagonal (a list of n "
                             f"numbers), got {got}")
        return q


class LinearConfig(_Model):
    """``controller.linear``: alpha = gains . features(x), applied inside the linear patch.

    Exactly one of ``gains``, ``poles`` (paper §IV pole placement), ``lqr`` or ``K`` gives the
    gains. The sign is the paper's, alpha = +gains . f(x): a gain matrix K of python-control or
    scipy (u = -K x) is entered as ``K: [...]`` (stored as gains = -K) or as ``gains`` = -K.
    ``features: sine`` uses sin(x_i - target_i) for angle coordinates (= -sin q at q = pi, the
    paper's choice) and x_i - target_i for the others; ``identity`` uses x - target throughout.
    The patch is entered when |x - target|^2 < enter_radius2 and left when it exceeds
    exit_radius2 (hysteresis, paper §III); without barriers the linear law acts everywhere.
    """

    gains: list[Real] | None = None
    poles: list[Real] | None = None
    lqr: LQRConfig | None = None
    features: Literal["identity", "sine"] = "identity"
    enter_radius2: ExtendedReal | None = Field(default=None, gt=0)
    exit_radius2: ExtendedReal | None = Field(default=None, gt=0)

    @model_validator(mode="before")
    @classmethod
    def _python_control_k(cls, data: Any) -> Any:
        """``K: [...]`` (python-control's and scipy's u = -K x, a list or a 1 x n matrix) is
        read as ``gains = -K``: the tool's law is alpha = +gains . features(x)."""
        if not isinstance(data, dict) or "K" not in data:
            return data
        if "gains" in data:
            raise ValueError("give either gains (alpha = +gains . features) or K (u = -K x), not both")
        k = data["K"]
        if isinstance(k, list) and len(k) == 1 and isinstance(k[0], list):
            k = k[0]
        if not isinstance(k, list) or not k or not all(
                isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in k):
            expected = "K: expected a list of finite numbers (or a 1 x n matrix [[...]]), the feedback u = -K x"
            raise _ValueProblem(f"{expected}, got {excerpt(data['K'])}", expected)
        return {key: v for key, v in data.items() if key != "K"} | {"gains": [-float(x) for x in k]}

    @model_validator(mode="after")
    def _one_source_and_hysteresis(self) -> "LinearConfig":
        given = [k for k in ("gains", "poles", "lqr") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError("expected exactly one of gains, poles or lqr, got "
                             + (", ".join(given) if given else "none"))
        if (self.enter_radius2 is None) != (self.exit_radius2 is None):
            raise ValueError("enter_radius2 and exit_radius2 must be given together")
        if self.enter_radius2 is not None and self.exit_radius2 < self.enter_radius2:
            expected = "expected exit_radius2 >= enter_radius2 (hysteresis)"
            raise _ValueProblem(f"{expected}, got enter_radius2={self.enter_radius2}, "
                                f"exit_radius2={self.exit_radius2}", expected)
        return self


class BarrierConfig(_Model):
    """``controller.barriers``: the chain of barrier patches of paper §III.

    With levels l_0 < ... < l_{K-1} of h = normal . (x - target), patch i is active while
    l_{i-1} < h < l_{i+1} (l_{-1} = -inf, l_K = +inf) with the constant control ``controls[i]``;
    leaving through the upper edge enters patch i+1, the lower edge patch i-1.
    ``initial_patch`` picks the patch of a state in the overlap of two patches (at the start and
    when the linear patch is left): ``nearest`` the patch whose own level l_i is nearest to h,
    ``lower`` / ``upper`` the one with the smaller / larger index.
    """

    normal: list[Real] | Literal["auto"]
    levels: list[Real] = Field(min_length=1)
    controls: list[Real] = Field(min_length=1)
    initial_patch: Literal["nearest", "lower", "upper"] = "nearest"

    @field_validator("levels")
    @classmethod
    def _increasing(cls, v: list[float]) -> list[float]:
        for i, (a, b) in enumerate(zip(v, v[1:])):
            if not b > a:
                problem = f"levels must be strictly increasing; level {i + 1} is not above level {i}"
                raise _ValueProblem(f"{problem}, got {b:g} after {a:g}", problem)
        for i, x in enumerate(v):
            if not math.isfinite(x):
                raise ValueError(f"levels must be finite; level {i} is not")
        return v

    @model_validator(mode="after")
    def _same_length(self) -> "BarrierConfig":
        if len(self.levels) != len(self.controls):
            raise ValueError(f"levels and controls must have equal length, got "
                             f"{len(self.levels)} levels and {len(self.controls)} controls")
        return self


class ControllerConfig(_Model):
    """``controller``: a linear patch, a barrier chain, both, or neither (open loop, u = 0).

    ``wrap_angles`` wraps angle coordinates of x - target into [-pi, pi) before computing h, the
    squared distance of the linear patch and identity features.
    """

    linear: LinearConfig | None = None
    barriers: BarrierConfig | None = None
    wrap_angles: bool = False

    @model_validator(mode="after")
    def _radii_with_barriers(self) -> "ControllerConfig":
        if self.linear is not None and self.barriers is not None and self.linear.enter_radius2 is None:
            raise ValueError("with barriers, controller.linear needs enter_radius2 and exit_radius2")
        return self


#: the most RK4 steps one trajectory may take (t_max / dt): beyond, int64 step counters and any
#: horizon a run could reach are exceeded
MAX_STEPS = 1e12


class IntegratorConfig(_Model):
    """``integrator``: fixed-step classical RK4 with step ``dt`` up to the horizon ``t_max``.

    ``kernel`` says how the same arithmetic is scheduled, not what is computed: ``lanes`` (the
    default) integrates blocks of 128 trajectories in lockstep through the plant's vectorizable
    ``rhs_lanes``; ``reference`` integrates one trajectory at a time through ``rhs``. Every plant's
    ``rhs_lanes`` computes exactly what its ``rhs`` computes, so both give bitwise the same
    results (tests/test_lanes.py); ``lanes`` is several times faster.
    """

    method: Literal["rk4"] = "rk4"
    kernel: Literal["lanes", "reference"] = "lanes"
    dt: Real = Field(gt=0)
    t_max: Real = Field(gt=0)

    @model_validator(mode="after")
    def _horizon(self) -> "IntegratorConfig":
        if self.t_max < self.dt:
            raise ValueError(f"expected t_max >= dt, got t_max={self.t_max}, dt={self.dt}")
        if not self.t_max / self.dt <= MAX_STEPS:
            raise ValueError(f"expected at most {MAX_STEPS:.0e} RK4 steps per trajectory (t_max / dt), got "
                             f"t_max={self.t_max:g}, dt={self.dt:g} ({self.t_max / self.dt:.3g} steps)")
        return self

    @property
    def n_steps(self) -> int:
        return int(math.ceil(self.t_max / self.dt - 1e-9))


#: a name that becomes an HDF5 (netCDF) name or word of the result file (a swept axis, a target):
#: an ASCII identifier of at most 64 characters, never a path
SAFE_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}")
SAFE_NAME_RULE = "a letter or _, then letters, digits or _ (at most 64 characters)"


class AxisConfig(_Model):
    """One swept axis: ``n`` evenly spaced values from ``min`` to ``max`` inclusive.

    Without ``along`` the axis is the state coordinate it is named after. With ``along`` (a
    direction in state coordinates, e.g. ``{q1: 1, q2: -1}``, normalized to unit length) it is a
    line through the fixed/target state: value s starts at base + s * along / |along|; its name is
    then a free label (not a state coordinate), e.g. the distance across the diagonal.
    """

    min: Real
    max: Real
    n: Integer = Field(ge=2)
    along: dict[str, Real] | None = None

    @model_validator(mode="after")
    def _nondegenerate(self) -> "AxisConfig":
        if not self.max > self.min:
            raise ValueError(f"expected max > min, got min={self.min}, max={self.max}")
        width = _finite_width(self.min, self.max)
        spacing = width / (self.n - 1)
        if not spacing >= 2.0 * math.ulp(max(abs(self.min), abs(self.max))):
            raise ValueError(f"the {self.n} values from min={self.min!r} to max={self.max!r} are {spacing:.3g} apart, "
                             "closer than double precision tells apart; widen the axis or lower n")
        return self


def _finite_width(low: float, high: float) -> float:
    """``high - low``, or ValueError when that difference overflows (both near the largest double)."""
    width = high - low
    if not math.isfinite(width):
        raise ValueError(f"the width max - min = {high!r} - ({low!r}) overflows double precision (at most "
                         "1.8e308); choose bounds whose difference is a finite number")
    return width


#: the most refinement levels (``grid.refine.levels``): 2^12 + 1 points per axis at the least
MAX_REFINE_LEVELS = 12
#: grid dimensions a refinement works on (:mod:`hybridstab.refine`)
REFINE_DIMS = (1, 2, 3)


class RefineConfig(_Model):
    """``grid.refine``: adaptive refinement of the basin boundaries (:mod:`hybridstab.refine`).

    The axes' ``n`` is the final resolution; each ``n - 1`` must be divisible by 2^``levels``. The
    coarse lattice (every 2^levels-th point) is computed first; each level then computes the points
    of the next finer lattice inside the cells whose corners disagree (and one cell around them);
    the points of cells whose corners all agree are inferred.
    """

    levels: Integer = Field(ge=1, le=MAX_REFINE_LEVELS)


class GridConfig(_Model):
    """``grid``: 1 to 4 swept state coordinates (in this order) and fixed values of others.

    State coordinates neither swept nor fixed start at their target value. ``refine`` (optional)
    computes only the points near the basin boundaries (:class:`RefineConfig`).
    """

    axes: dict[str, AxisConfig] = Field(min_length=1, max_length=4)
    fixed: dict[str, Real] = {}
    refine: RefineConfig | None = None

    @model_serializer(mode="wrap")
    def _drop_no_refine(self, handler):
        """Dump ``refine`` only when given (grid configs without it keep their hashes)."""
        data = handler(self)
        return {k: v for k, v in data.items() if not (k == "refine" and v is None)}

    @model_validator(mode="after")
    def _size(self) -> "GridConfig":
        n = math.prod(a.n for a in self.axes.values())
        if n > MAX_SAMPLES:
            raise ValueError(f"expected at most {MAX_SAMPLES:.0e} grid points (a run preallocates its partial "
                             f"file), got {' x '.join(str(a.n) for a in self.axes.values())} = {n:.3g}; use "
                             "sample: for large regions")
        return self


#: ways to draw the initial conditions of ``sample`` (scipy.stats.qmc for the quasi-random ones)
SAMPLE_METHODS = ("uniform", "sobol", "halton", "latin")
#: the most points a sampled survey may use (``n``, ``n_max``): a run preallocates its partial file
MAX_SAMPLES = 100_000_000


#: the most standard deviations a Gaussian coordinate reaches: the unit points are clipped to
#: [2^-54, 1 - 2^-53] (hybridstab.sampling.design), and -ndtri(2^-54) = 8.29
NORMAL_REACH = 8.3


class NormalSpec(_Model):
    """``normal: {mean, std}``: a Gaussian coordinate."""

    mean: Real
    std: Real = Field(gt=0)


class RegionSpec(_Model):
    """One sampled coordinate: uniform on [min, max) (``min``, ``max``) or Gaussian (``normal``)."""

    min: Real | None = None
    max: Real | None = None
    normal: NormalSpec | None = None

    @model_validator(mode="after")
    def _one_law(self) -> "RegionSpec":
        if self.normal is not None:
            if self.min is not None or self.max is not None:
                raise ValueError("expected either {min, max} or {normal: {mean, std}}, not both")
        elif self.min is None or self.max is None:
            raise ValueError("expected {min: A, max: B} (uniform on [A, B)) or {normal: {mean: M, std: S}}")
        elif not self.max > self.min:
            raise ValueError(f"expected max > min, got min={self.min}, max={self.max}")
        else:
            _finite_width(self.min, self.max)
        if self.normal is not None and not math.isfinite(abs(self.normal.mean) + NORMAL_REACH * self.normal.std):
            raise ValueError(f"normal: mean {self.normal.mean!r} and std {self.normal.std!r} draw values beyond double "
                             f"precision (a draw reaches mean +- {NORMAL_REACH:g} std)")
        return self


class SampleConfig(_Model):
    """``sample``: ``n`` initial conditions drawn from ``region`` (instead of a ``grid``).

    Point i is a pure function of (``seed``, i) (:mod:`hybridstab.sampling.design`): ``uniform``
    draws independent uniform (or normal) coordinates; ``sobol``, ``halton`` and ``latin`` are
    scrambled quasi-random designs from ``scipy.stats.qmc`` in ``scramblings`` independent
    replicates (point i belongs to replicate i mod k), whose spread gives the error bar. Fractions
    carry ``confidence`` intervals (Wilson for ``uniform``, Student t over the replicates
    otherwise). With ``precision`` the run doubles n in rounds until every interval's half-width
    is at most ``precision`` or ``n_max`` is reached.
    """

    n: Integer = Field(ge=1, le=MAX_SAMPLES)
    seed: Integer = Field(default=0, ge=0, lt=2**63)
    method: Literal["uniform", "sobol", "halton", "latin"] = "uniform"
    region: dict[str, RegionSpec] = Field(min_length=1, max_length=64)
    fixed: dict[str, Real] = {}
    scramblings: Integer = Field(default=8, ge=2, le=1024)
    confidence: Real = Field(default=0.95, gt=0.5, lt=1)
    precision: Real | None = Field(default=None, gt=0, lt=0.5)
    n_max: Integer | None = Field(default=None, ge=1, le=MAX_SAMPLES)

    @model_validator(mode="after")
    def _sizes(self) -> "SampleConfig":
        from .sampling.design import largest_size_within, planned_size

        size = planned_size(self.method, self.n, self.scramblings)
        if size > MAX_SAMPLES:
            within = largest_size_within(self.method, MAX_SAMPLES, self.scramblings)
            raise ValueError(f"expected at most {MAX_SAMPLES:.0e} points as run: n = {self.n} rounds up to {size} "
                             f"(method {self.method} with {self.scramblings} scramblings keeps every replicate "
                             f"whole), which is more; the largest n that fits is {within}")
        if self.n_max is not None:
            if self.precision is None:
                raise ValueError("n_max is the limit of precision mode: set precision too (or drop n_max)")
            if self.n_max < self.n:
                raise ValueError(f"expected n_max >= n, got n={self.n}, n_max={self.n_max}")
        return self


class ClassifyConfig(_Model):
    """``classify``: capture when in the linear patch with |x - target|^2 < capture_radius2, or,
    with ``hold_time`` set, when the trajectory has stayed in the linear patch for hold_time (the
    rule under noise, where exact convergence cannot happen); without a controller, when
    |x - target|^2 < capture_radius2 (the classical basin of the target); escape when
    |x - target| > escape_radius or a coordinate leaves its ``bounds``.

    ``targets`` names further states (numbers or expressions of the plant's parameters): a
    trajectory inside the bounds that comes within capture_radius2 of one is captured by it.
    The controller's target comes first; it takes the name of a listed target equal to it, and
    is called ``target`` otherwise."""

    capture_radius2: Real = Field(default=1e-8, gt=0)
    escape_radius: ExtendedReal = Field(default=10.0, gt=0)
    bounds: dict[str, tuple[ExtendedReal, ExtendedReal]] = {}
    hold_time: Real | None = Field(default=None, ge=0)
    targets: dict[str, list[NumberOrExpression]] = Field(default={}, max_length=100)

    @field_validator("targets")
    @classmethod
    def _target_names(cls, v: dict) -> dict:
        for name in v:
            if not SAFE_NAME.fullmatch(name):
                raise ValueError(f"target name {name[:40]!r} must be an identifier (letters, digits, _)")
        return v


class NoiseConfig(_Model):
    """``noise``: additive noise dx_j = ... + sigma_j dW_j (Euler-Maruyama on top of each RK4 step).

    ``sigma`` is one value for every state coordinate or a mapping of coordinate names to values;
    point i of the grid draws from its own stream derived from (seed, i).
    """

    sigma: Real | dict[str, Real] = 0.0
    seed: Integer = Field(default=0, ge=0, lt=2**63)

    @field_validator("sigma")
    @classmethod
    def _nonnegative(cls, v):
        values = v.values() if isinstance(v, dict) else [v]
        if not all(math.isfinite(x) and x >= 0 for x in values):
            raise ValueError(f"expected sigma >= 0 (a number or a mapping of state names to numbers), got {excerpt(v)}")
        return v

    @property
    def active(self) -> bool:
        return any(x > 0 for x in (self.sigma.values() if isinstance(self.sigma, dict) else [self.sigma]))

    def sigma_by_state(self, state_names) -> dict[str, float]:
        if isinstance(self.sigma, dict):
            return dict(self.sigma)
        return {name: float(self.sigma) for name in state_names}


class Experiment(_Model):
    """One experiment: plant, target, controller, integrator, grid, outcome rules."""

    name: str = Field(pattern=r"^[A-Za-z0-9_.\-]+$", max_length=120)   # a file stem: well below NAME_MAX
    description: str = ""
    plant: PlantConfig
    target: list[Real] | None = None
    controller: ControllerConfig = ControllerConfig()
    integrator: IntegratorConfig
    grid: GridConfig | None = None
    classify: ClassifyConfig = ClassifyConfig()
    noise: NoiseConfig = NoiseConfig()
    sample: SampleConfig | None = None

    @model_validator(mode="after")
    def _grid_or_sample(self) -> "Experiment":
        if (self.grid is None) == (self.sample is None):
            raise ValueError("expected exactly one of grid (a lattice of initial conditions) or sample "
                             "(random or quasi-random initial conditions)"
                             + (", got both" if self.grid is not None else ""))
        return self

    @model_serializer(mode="wrap")
    def _drop_absent(self, handler):
        """Dump ``grid`` or ``sample``, whichever is given (grid configs keep their hashes)."""
        data = handler(self)
        return {k: v for k, v in data.items() if not (k in ("grid", "sample") and v is None)}

    @property
    def sampled(self) -> bool:
        return self.sample is not None

    @property
    def plant_model(self) -> Plant:
        return resolve_plant(self.plant)


@functools.lru_cache(maxsize=64)
def _resolve_plant_json(text: str) -> Plant:
    cfg = PlantConfig.model_validate(json.loads(text))
    if cfg.python is not None:
        return load_plant_file(cfg.python)
    if cfg.model != EQUATIONS:
        return get_plant(cfg.model)
    from .plants.equations.plant import build_equation_plant

    return build_equation_plant(equation_spec(cfg))


def equation_spec(cfg: PlantConfig):
    """The :class:`~hybridstab.plants.equations.plant.EquationSpec` of a ``model: equations`` config."""
    from .plants.equations.plant import EquationSpec, SolveSpec

    eq = cfg.equilibrium
    return EquationSpec(
        states=tuple(cfg.states), equations=dict(cfg.equations), angles=tuple(cfg.angles), control=cfg.control,
        params=dict(cfg.params),
        equilibrium=SolveSpec(tuple(eq.solve)) if isinstance(eq, EquilibriumSolve) else
        (tuple(eq) if eq is not None else None),
        units=dict(cfg.units), name=cfg.name or EQUATIONS, description=cfg.description)


def resolve_plant(cfg: PlantConfig) -> Plant:
    """The :class:`Plant` of a ``plant`` config (built once per process and spec; an equation
    plant's code comes from the cache when it was generated before). Raises PlantSpecError
    (equations) or PlantLoadError (python files, entry points)."""
    return _resolve_plant_json(json.dumps(cfg.model_dump(mode="json")))


# ----------------------------------------------------------------------------- loading


@dataclass(frozen=True)
class LoadedConfig:
    """A validated experiment with where it came from (and where its config asks it to run)."""

    experiment: Experiment
    path: Path
    yaml_text: str          # resolved config, canonical YAML
    sha256: str
    #: the config's ``execution:`` block (where tiles run; not part of the experiment or its hash)
    execution: ExecutionOptions | None = None

    def __repr__(self) -> str:
        """One short line: name, plant, points, path and hash (``.yaml_text`` holds the config)."""
        from .display import config_fields, one_line

        return one_line("LoadedConfig", config_fields(self))

    def _repr_html_(self) -> str:
        """A notebook's table of the fields of :meth:`__repr__`."""
        from .display import config_fields, html_table

        return html_table("LoadedConfig", config_fields(self).items())


class _ExecutionBlock(BaseModel):
    model_config = ConfigDict(extra="forbid")
    execution: ExecutionOptions


def _pop_execution(tree: Any, sources: _Sources) -> ExecutionOptions | None:
    """Remove and validate the ``execution:`` block of ``tree`` (a mapping), if it has one."""
    if not isinstance(tree, dict) or "execution" not in tree:
        return None
    block = tree.pop("execution")
    if block is None:
        return None
    try:
        return _ExecutionBlock.model_validate({"execution": block}).execution
    except ValidationError as err:
        raise ConfigError(_format_validation(err, sources)) from None


_INCLUDABLE = (("plant",), ("controller", "linear"), ("controller", "barriers"))
#: what an included file at each includable key is, and the keys of which it needs at least one
_INCLUDE_KINDS = {("plant",): ("plant", ("model", "python")),
                  ("controller", "linear"): ("gains", ("gains", "poles", "lqr", "K")),
                  ("controller", "barriers"): ("barrier", ("normal", "levels", "controls"))}


class _Sources:
    """Which file (or --set flag) each key path came from, for error messages."""

    def __init__(self, main: str):
        self.main = main
        self.prefixes: list[tuple[tuple, str]] = []

    def add(self, prefix: tuple, origin: str) -> None:
        self.prefixes.append((prefix, origin))

    def origin(self, loc: Sequence) -> str:
        best, best_len = self.main, -1
        for prefix, origin in self.prefixes:
            if tuple(loc[: len(prefix)]) == prefix and len(prefix) >= best_len:
                best, best_len = origin, len(prefix)
        return best


#: the most values (scalars and collections) the aliases of one YAML document may add to it: an
#: anchor repeats a small piece (a "billion laughs" of nested aliases expands to 10^9 values)
MAX_ALIAS_VALUES = 10_000
#: the longest integer a config may write (seeds and sizes need 20 digits; Python refuses to read
#: integers of more than 4300 decimal digits, and formats beyond 10^308 as floats fail)
MAX_INT_CHARS = 64


class _UniqueKeyLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that refuses a mapping with a repeated key (plain YAML keeps the last
    one silently, so a config would run with a value its author did not mean), aliases that
    expand the document by more than :data:`MAX_ALIAS_VALUES` values or refer to the collection
    they are in, and integers longer than :data:`MAX_INT_CHARS` characters."""

    def __init__(self, stream):
        super().__init__(stream)
        self._expanded_size: dict[int, int] = {}     # id(node) -> values of the node, aliases expanded
        self._alias_values = 0                       # values the aliases met so far add

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            self._count_alias(self.peek_event())
            return super().compose_node(parent, index)
        node = super().compose_node(parent, index)
        self._expanded_size[id(node)] = 1 + sum(self._expanded_size[id(child)] for child in _children(node))
        return node

    def _count_alias(self, event) -> None:
        target = self.anchors.get(event.anchor)
        if target is None:                           # an undefined alias: the base class reports it
            return
        size = self._expanded_size.get(id(target))
        if size is None:
            raise yaml.composer.ComposerError(
                None, None, f"the alias *{event.anchor[:40]} refers to the collection it is in (a recursive "
                            "structure, which no config key takes)", event.start_mark)
        self._alias_values += size
        if self._alias_values > MAX_ALIAS_VALUES:
            raise yaml.composer.ComposerError(
                None, None, f"the alias *{event.anchor[:40]} ({size} values) takes the values the aliases of "
                            f"this document add past {MAX_ALIAS_VALUES} (anchors and aliases may repeat small "
                            "pieces only; write the values out)", event.start_mark)

    def construct_yaml_int(self, node):
        if len(node.value) > MAX_INT_CHARS:
            digits = sum(c.isalnum() for c in node.value)
            raise yaml.constructor.ConstructorError(
                None, None, f"an integer of {digits} digits; a config's integers have at most {MAX_INT_CHARS} "
                            "characters", node.start_mark)
        return super().construct_yaml_int(node)

    def construct_mapping(self, node, deep=False):
        seen: dict = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            try:
                first = seen.get(key)
            except TypeError:             # an unhashable key: the base class reports it
                break
            if first is not None:
                raise yaml.constructor.ConstructorError(
                    None, None, f"key {str(key)[:60]!r} appears twice, at line {first + 1} and line "
                                f"{key_node.start_mark.line + 1}; keep one", key_node.start_mark)
            seen[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep=deep)


# YAML 1.1 (PyYAML) reads 1e-8 or 1.0e6 as strings: its floats need a dot and a signed exponent.
# Configs are read with YAML 1.2's float syntax instead, so they mean what they look like.
_UniqueKeyLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?(?:[eE][-+]?[0-9]+)?
                 |[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                 |[-+]?\.(?:inf|Inf|INF)
                 |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))


_UniqueKeyLoader.add_constructor("tag:yaml.org,2002:int", _UniqueKeyLoader.construct_yaml_int)


def _children(node) -> list:
    """The nodes directly inside a composed YAML node (keys and values of a mapping)."""
    if isinstance(node, yaml.MappingNode):
        return [part for pair in node.value for part in pair]
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    return []


def yaml_problem(exc: yaml.YAMLError) -> str:
    """What a YAML error says, with its line and column, without the source excerpt PyYAML adds
    (which can hold a long run of the bad text)."""
    mark = getattr(exc, "problem_mark", None)
    where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
    problem = getattr(exc, "problem", None) or " ".join(str(exc).split())
    return where + (problem if len(problem) <= 300 else problem[:297] + "...")


def safe_load_unique(text: str):
    """``yaml.safe_load`` of ``text``, refusing repeated keys (``yaml.YAMLError`` naming both lines)."""
    return yaml.load(text, Loader=_UniqueKeyLoader)  # a SafeLoader: no tags beyond plain data


#: the largest config, include or baselines file read (configs are a few kB; a huge or endless
#: file is a mistake, e.g. /dev/zero)
MAX_CONFIG_BYTES = 1 << 20


def read_text_file(path: Path, what: str) -> str:
    """The text of a regular file of at most :data:`MAX_CONFIG_BYTES` (ConfigError otherwise).

    Files of the kernel's pseudo-file systems (/proc, /sys, ...) are refused; the file is opened
    without blocking and read only up to the limit, so no input can make the read wait or run on."""
    try:
        info = path.stat()
    except FileNotFoundError:
        raise ConfigError(f"{what}: file {path} does not exist.") from None
    except OSError as exc:
        raise ConfigError(f"{what}: cannot read {path}: {exc}.") from None
    import stat as _stat

    from .io.kernelfs import kernel_filesystem

    if not _stat.S_ISREG(info.st_mode):
        raise ConfigError(f"{what}: {path} is not a regular file (a directory, device or pipe); expected a YAML file.")
    fstype = kernel_filesystem(info)
    if fstype is not None:
        raise ConfigError(f"{what}: {path} is a file of the kernel's {fstype} file system (an interface to the "
                          "kernel, whose read can block or never end, not stored data); expected a YAML file.")
    if info.st_size > MAX_CONFIG_BYTES:
        raise ConfigError(f"{what}: {path} has {info.st_size} bytes; a config is read only up to "
                          f"{MAX_CONFIG_BYTES} bytes.")
    try:
        data = _read_at_most(path, MAX_CONFIG_BYTES + 1)
    except BlockingIOError:
        raise ConfigError(f"{what}: {path} has no data to read yet (a read would wait); expected a YAML file.") from None
    except OSError as exc:
        raise ConfigError(f"{what}: cannot read {path}: {exc}.") from None
    if len(data) > MAX_CONFIG_BYTES:
        raise ConfigError(f"{what}: {path} has more than {MAX_CONFIG_BYTES} bytes; a config is read only up to "
                          f"{MAX_CONFIG_BYTES} bytes.")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{what}: cannot read {path}: {exc}.") from None


def _read_at_most(path: Path, limit: int) -> bytes:
    """Up to ``limit`` bytes of the file at ``path``, opened non-blocking (BlockingIOError when
    a read would wait)."""
    import os

    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    try:
        chunks, size = [], 0
        while size < limit:
            chunk = os.read(fd, min(limit - size, 1 << 16))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
        return b"".join(chunks)
    finally:
        os.close(fd)


def _read_yaml(path: Path, what: str) -> Any:
    try:
        text = read_text_file(path, what)
    except FileNotFoundError:
        raise ConfigError(f"{what}: file {path} does not exist.") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{what}: cannot read {path}: {exc}.") from None
    try:
        return safe_load_unique(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise ConfigError(f"{path}: malformed YAML{where}: {problem}. Expected a YAML mapping.") from None


def _read_mapping(path: Path, what: str) -> dict:
    data = _read_yaml(path, what)
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a YAML mapping of keys to values at the top level, "
                          f"got {type(data).__name__}.")
    return data


def _read_include(file: Path, path: tuple, what: str) -> dict:
    """The mapping of the file included at key ``path``; a ConfigError naming only the file when
    it has none of the keys that file kind needs (a file included by mistake, whose contents,
    keys included, are never shown)."""
    data = _read_mapping(file, what)
    kind, needed = _INCLUDE_KINDS[path]
    if not any(isinstance(k, str) and k in needed for k in data):
        model = {"plant": PlantConfig, "gains": LinearConfig, "barrier": BarrierConfig}[kind]
        others = [k for k in model.model_fields if k not in needed]
        raise ConfigError(f"{what}: {file} is not a {kind} file (expected a mapping with the key "
                          f"{' or '.join(needed)}, and keys among {', '.join(others)}); its contents are not shown.")
    return data


def _get(tree: dict, path: tuple):
    node = tree
    for key in path:
        if not isinstance(node, dict) or key not in node:
            return None
        node = node[key]
    return node


def _set(tree: dict, path: tuple, value) -> None:
    node = tree
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value


def _include_path(folder: Path, name: str, where: str) -> Path:
    """The absolute path of the file ``name`` (relative to ``folder``), or a ConfigError for a
    name no file can have (a NUL character, more than 4096 characters)."""
    if "\x00" in name or len(name) > 4096:
        raise ConfigError(f"{where}: expected the path of a file, got {excerpt(name, 60)} (no file name holds a NUL "
                          "character or more than 4096 characters).")
    return (folder / name).resolve()


def _inline_includes(tree: dict, base_dir: Path, origin: str, sources: _Sources) -> None:
    """Replace string values at includable keys by the mapping in the file they name."""
    for path in _INCLUDABLE:
        value = _get(tree, path)
        key = ".".join(path)
        if isinstance(value, str) and path == ("plant",) and is_registered(value):
            _set(tree, path, {"model": value})
            continue
        if isinstance(value, str):
            file = _include_path(base_dir, value, f"{origin}: key {key}")
            _set(tree, path, _read_include(file, path, f"{origin}: key {key}"))
            sources.add(path, str(file))
        if path == ("plant",):
            plant = _get(tree, path)
            model = plant.get("model") if isinstance(plant, dict) else None
            if isinstance(model, str) and not is_registered(model) and model.endswith((".yaml", ".yml")):
                file = _include_path(base_dir, model, f"{origin}: key plant.model")
                included = _read_include(file, ("plant",), f"{origin}: key plant.model")
                _set(tree, path, _merge_plant_params(included, plant, str(file), origin, sources))
            plant = _get(tree, path)
            if isinstance(plant, dict):
                if isinstance(value, str) and plant.get("model") == EQUATIONS and "name" not in plant:
                    plant["name"] = plant_name_from_file(value)
                elif (isinstance(model, str) and model.endswith((".yaml", ".yml")) and "name" not in plant
                      and plant.get("model") == EQUATIONS):
                    plant["name"] = plant_name_from_file(model)
                if isinstance(plant.get("python"), str):
                    where = Path(sources.origin(("plant", "python")))
                    folder = where.parent if where.is_file() else base_dir
                    plant["python"] = str(_include_path(folder, plant["python"], f"{origin}: key plant.python"))


def _merge_plant_params(included: dict, plant: dict, file: str, origin: str, sources: _Sources) -> dict:
    """The plant file's mapping with the ``params`` of the ``plant`` mapping that named it (in
    ``origin``) laid over the file's own; each key is blamed on where it is written."""
    sources.add(("plant",), file)
    merged = dict(included)
    own, given = included.get("params"), plant.get("params")
    if given is None:
        return merged
    if isinstance(own, dict) and isinstance(given, dict):
        merged["params"] = {**own, **given}
        for name in given:
            sources.add(("plant", "params", name), origin)
    else:                       # one is not a mapping: the one given beside the file is validated
        merged["params"] = given
        sources.add(("plant", "params"), origin)
    return merged


def plant_name_from_file(path: str) -> str:
    """The name of an equation plant read from the file ``path`` without a ``name``: the file's
    stem with every run of characters a name cannot hold (spaces, ...) replaced by ``_``."""
    return re.sub(r"[^A-Za-z0-9_.\-]+", "_", Path(path).stem) or "_"


def excerpt(value: Any, limit: int = 80) -> str:
    """``repr(value)`` in at most ``limit`` characters (one line: control characters escaped).

    The work is bounded by ``limit``, not by the size of ``value``: the repr is written piece by
    piece and stops once ``limit`` characters are out, so a huge, deeply shared or recursive
    structure costs no more than a short one; an integer too long to write shows its digit count."""
    out = _BoundedRepr(limit + 1)
    out.write(value)
    shown = "".join(out.pieces)
    return shown if len(shown) <= limit else shown[: limit - 3] + "..."


def _dotted(path: Sequence, limit: int = 120) -> str:
    """The dotted key ``path`` in at most ``limit`` characters."""
    text = ".".join(str(p) for p in path)
    return text if len(text) <= limit and text.isprintable() else excerpt(text, limit)


class _BoundedRepr:
    """Writes the repr of lists, tuples, sets, dicts, strings and numbers into ``pieces`` until
    ``budget`` characters are written."""

    def __init__(self, budget: int):
        self.budget = budget
        self.pieces: list[str] = []

    def emit(self, text: str) -> None:
        self.pieces.append(text[: max(self.budget, 0)])
        self.budget -= len(text)

    def write(self, value: Any) -> None:
        if self.budget <= 0:
            return
        if isinstance(value, (str, bytes)):
            self.emit(repr(value[: self.budget]) if len(value) > self.budget else repr(value))
        elif isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 4 * self.budget:
            self.emit(f"<an integer of about {int(value.bit_length() * math.log10(2)) + 1} digits>")
        elif isinstance(value, dict):
            self.write_items("{", "}", value.items(), pairs=True)
        elif isinstance(value, list):
            self.write_items("[", "]", value)
        elif isinstance(value, tuple):
            self.write_items("(", ",)" if len(value) == 1 else ")", value)
        elif isinstance(value, (set, frozenset)) and value:
            self.write_items(f"{type(value).__name__}({{" if isinstance(value, frozenset) else "{",
                             "})" if isinstance(value, frozenset) else "}", value)
        else:
            self.emit(repr(value))

    def write_items(self, opening: str, closing: str, items, pairs: bool = False) -> None:
        self.emit(opening)
        for i, item in enumerate(items):
            if self.budget <= 0:
                return
            if i:
                self.emit(", ")
            if pairs:
                self.write(item[0])
                self.emit(": ")
                self.write(item[1])
            else:
                self.write(item)
        self.emit(closing)


def parse_override(text: str) -> tuple[tuple[str, ...], Any]:
    """``'grid.axes.q1.n=41'`` -> (('grid', 'axes', 'q1', 'n'), 41); the value is parsed as YAML."""
    key, sep, raw = text.partition("=")
    if not sep or not re.fullmatch(r"[A-Za-z0-9_\-]+(\.[A-Za-z0-9_\-]+)*", key.strip()):
        raise ConfigError(f"--set {excerpt(text)}: expected KEY=VALUE with KEY a dotted path such as "
                          "grid.axes.q1.n=41.")
    try:
        value = safe_load_unique(raw)
    except yaml.YAMLError as exc:
        raise ConfigError(f"--set {key.strip()}: the value is not valid YAML: {yaml_problem(exc)}.") from None
    return tuple(key.strip().split(".")), value


def apply_overrides(tree: dict, overrides: Sequence[str], sources: _Sources | None = None) -> dict:
    """A copy of ``tree`` with each ``KEY=VALUE`` applied by dotted path (dicts made as needed)."""
    tree = copy.deepcopy(tree)
    for text in overrides:
        path, value = parse_override(text)
        node = tree
        created = None                # the shortest new key path: an error about it is the flag's
        for i, key in enumerate(path[:-1]):
            nxt = node.get(key)
            if nxt is None:
                created = created or path[: i + 1]
                nxt = node[key] = {}
            if not isinstance(nxt, dict):
                raise ConfigError(f"--set {excerpt(text)}: key {_dotted(path[: i + 1])} holds "
                                  f"{type(nxt).__name__}, not a mapping, so it has no key {excerpt(path[i + 1], 40)}.")
            node = nxt
        if path[-1] not in node:
            created = created or path
        node[path[-1]] = value
        if sources is not None:
            sources.add(path, f"--set {_dotted(path)}")
            if created is not None and created != path:
                sources.add(created, f"--set {_dotted(path)}")
    return tree


def _format_validation(err: ValidationError, sources: _Sources,
                       first: Sequence[tuple[str, str]] = ()) -> str:
    """The errors of ``err`` as one paragraph; ``first``: (key, message) pairs said before them,
    whose keys' own schema errors (e.g. the missing min of an axis that is no coordinate) are left out."""
    lines = [f"{sources.origin(tuple(k.split('.')))}: key {k}: {m}." for k, m in first]
    covered = [tuple(k.split(".")) for k, _ in first]
    for e in err.errors():
        loc = [p for p in e["loc"] if not (isinstance(p, str) and p.startswith(("function-", "list[", "dict[")))]
        if any(tuple(map(str, loc[:len(c)])) == c for c in covered):
            continue
        origin = sources.origin(loc)
        # an included file's values are never echoed (a file included by mistake may hold secrets)
        included = origin != sources.main and not origin.startswith("--set")
        key = _shown_key(loc, included)
        msg = e["msg"].removeprefix("Value error, ")
        if e["type"] == "extra_forbidden":
            msg = "unknown key (not part of the config schema; check its spelling and nesting)"
        elif e["type"] == "missing":
            msg = "required key is missing"
        elif included and isinstance((e.get("ctx") or {}).get("error"), _ValueProblem):
            msg = e["ctx"]["error"].problem
        got = e.get("input")
        quiet = e["type"] == "missing" or isinstance(got, dict) or "got " in msg or included
        got_text = "" if quiet else f" (got {excerpt(got)})"
        lines.append(f"{origin}: key {key}: {msg}{got_text}.")
    uniq = list(dict.fromkeys(lines))
    return " ".join(uniq[:6]) + (f" ... and {len(uniq) - 6} more." if len(uniq) > 6 else "")


#: a key an error message names as written: a name, not arbitrary text
_KEY_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_\-]{0,63}")


def _shown_key(loc: Sequence, included: bool) -> str:
    """The dotted key of ``loc`` as an error names it, in one short line; in an included file,
    a key that is not a name (e.g. a line of a file included by mistake) is shown as ``<key>``."""
    parts = [str(p) if not included or isinstance(p, int) or _KEY_NAME.fullmatch(str(p)) else "<key>"
             for p in loc]
    return _dotted(parts) if parts else "(top level)"


def _check_against_plant(exp: Experiment) -> list[tuple[str, str]]:
    """Cross-field checks that need the plant: (key path, message) pairs."""
    plant = exp.plant_model
    names = plant.state_names
    known = ", ".join(names)
    errors: list[tuple[str, str]] = []
    ctrl = exp.controller
    if not plant.control_names and (ctrl.linear is not None or ctrl.barriers is not None):
        key = "controller.linear" if ctrl.linear is not None else "controller.barriers"
        errors.append((key, f"plant {plant.name} has no control input, so it takes no controller; remove "
                            "controller.linear and controller.barriers (an uncontrolled survey classifies the "
                            "flow's own basins)"))
    errors += _param_problems(exp, plant)
    if not errors:
        merged = {**plant.default_params, **exp.plant.params}
        errors += [("plant.params", m) for m in plant.check_params(merged)]
    if exp.target is not None and len(exp.target) != plant.n_states:
        errors.append(("target", f"expected {plant.n_states} values ({known}), got {len(exp.target)}"))
    errors += unknown_coordinates(exp.model_dump(), plant)
    if exp.grid is not None:
        for axis, spec in exp.grid.axes.items():
            problem = _axis_name_problem(axis)
            if problem is not None:
                errors.append(problem)
                continue
            if spec.along is not None:
                if axis in names:
                    errors.append((f"grid.axes.{axis}", "an axis with along: needs a name that is not a state coordinate"))
                for k in spec.along:
                    if k in names and k in exp.grid.axes and exp.grid.axes[k].along is None:
                        errors.append((f"grid.axes.{axis}.along.{k}", "is also a swept coordinate axis"))
                if not any(v != 0 for v in spec.along.values()):
                    errors.append((f"grid.axes.{axis}.along", "expected a nonzero direction"))
        for k in exp.grid.fixed:
            if k in names and k in exp.grid.axes:
                errors.append((f"grid.fixed.{k}", "is also a swept axis; a coordinate is either swept or fixed"))
        errors += _check_refine(exp)
    if exp.sample is not None:
        for k in exp.sample.fixed:
            if k in names and k in exp.sample.region:
                errors.append((f"sample.fixed.{k}", "is also sampled (in sample.region); a coordinate is either "
                                                    "sampled or fixed"))
    for k, (lo, hi) in exp.classify.bounds.items():
        if k in names and not hi > lo:
            errors.append((f"classify.bounds.{k}", f"expected [low, high] with high > low, got [{lo}, {hi}]"))
    if exp.noise.active and exp.classify.hold_time is None and exp.controller.linear is not None:
        errors.append(("classify.hold_time", "with noise, exact capture cannot happen: set hold_time, the time a "
                                             "trajectory must stay in the linear patch to count as captured"))
    lin, bar = exp.controller.linear, exp.controller.barriers
    if lin is not None and lin.gains is not None and len(lin.gains) != plant.n_states:
        errors.append(("controller.linear.gains", f"expected {plant.n_states} gains ({known}), got {len(lin.gains)}"))
    if lin is not None and lin.poles is not None and len(lin.poles) != plant.n_states:
        errors.append(("controller.linear.poles", f"expected {plant.n_states} poles, got {len(lin.poles)}"))
    if bar is not None and bar.normal != "auto" and len(bar.normal) != plant.n_states:
        errors.append(("controller.barriers.normal", f"expected {plant.n_states} components ({known}) or auto, "
                                                     f"got {len(bar.normal)}"))
    for name, values in exp.classify.targets.items():
        if len(values) != plant.n_states:
            errors.append((f"classify.targets.{name}", f"expected {plant.n_states} values ({known}), "
                                                        f"got {len(values)}"))
    return errors


def unknown_coordinates(tree: Mapping, plant: Plant) -> list[tuple[str, str]]:
    """(key path, message) for each name in ``tree`` (the config's keys, validated or not) that must
    be a state coordinate of ``plant`` and is not: the axes of ``grid.axes`` (but those with an
    ``along:`` direction, and dataset names, which have their own message), their ``along`` keys,
    ``grid.fixed``, ``sample.region``, ``sample.fixed``, ``classify.bounds`` and ``noise.sigma``."""
    from .io.netcdf import reserved_variable_names
    from .names import unknown_name_hint

    names = plant.state_names

    def section(*path: str) -> Mapping:
        node = _get(tree, path) if isinstance(tree, dict) else None
        return node if isinstance(node, dict) else {}

    checked: list[tuple[str, Any, str]] = []          # (key, name, what else the name could be)
    for axis, spec in section("grid", "axes").items():
        along = spec.get("along") if isinstance(spec, dict) else None
        if along is None and axis not in reserved_variable_names() and _axis_name_problem(str(axis)) is None:
            checked.append((f"grid.axes.{axis}", axis, "; an axis named otherwise needs a direction (along: {...})"))
        elif isinstance(along, dict):
            checked += [(f"grid.axes.{axis}.along.{k}", k, "") for k in along]
    for path in (("grid", "fixed"), ("sample", "region"), ("sample", "fixed"), ("classify", "bounds"),
                 ("noise", "sigma")):
        checked += [(".".join((*path, str(k))), k, "") for k in section(*path)]
    return [(key, f"{excerpt(name, 60)} is not a state coordinate of {plant.name} "
                  f"({unknown_name_hint(str(name), names)}){alternative}")
            for key, name, alternative in checked if name not in names]


def _huge_integer_keys(tree: Any) -> list[tuple[tuple, int]]:
    """(key path, bit length) of every integer in ``tree`` beyond the range of doubles: no config
    value can be one, and text conversions of a 5000-digit integer fail (Python limits them)."""
    found = []
    stack: list[tuple[tuple, Any]] = [((), tree)]
    while stack:
        path, node = stack.pop()
        if isinstance(node, dict):
            stack.extend(((*path, k), v) for k, v in node.items())
        elif isinstance(node, (list, tuple)):
            stack.extend(((*path, i), v) for i, v in enumerate(node))
        elif isinstance(node, int) and not isinstance(node, bool) and node.bit_length() > 1024:
            found.append((path, node.bit_length()))
    return sorted(found, key=lambda item: tuple(map(str, item[0])))


def _unknown_coordinates_of_tree(tree: dict) -> list[tuple[str, str]]:
    """:func:`unknown_coordinates` of a tree that failed validation, when its plant can be built
    (else none: the plant's own errors come first)."""
    try:
        plant = resolve_plant(PlantConfig.model_validate(tree.get("plant")))
    except (ValidationError, ValueError):
        return []
    return unknown_coordinates(tree, plant)


def _param_problems(exp: Experiment, plant: Plant) -> list[tuple[str, str]]:
    """Parameters set in ``plant.params`` that the plant has not (a built-in plant), or that nothing
    uses (an equation plant: its ``params`` declare and set them at once, so a misspelt name would
    declare a new parameter that no equation reads), with a did-you-mean."""
    from .names import unknown_name_hint

    known = plant.param_names
    what = "unknown parameter of {plant}"
    if exp.plant.model == EQUATIONS:
        from .plants.equations.plant import PlantSpecError, used_params

        try:
            known = sorted(used_params(equation_spec(exp.plant)) | _target_params(exp))
        except PlantSpecError:
            return []                 # the plant's own error is reported when it is built
        what = "no equation, equilibrium or classify.targets value of the plant uses a parameter {name!r}"
    return [(f"plant.params.{k}", f"{what.format(plant=plant.name, name=k)} ({unknown_name_hint(k, known)})")
            for k in exp.plant.params if k not in known]


def _target_params(exp: Experiment) -> set[str]:
    """The parameters the expressions of ``classify.targets`` use (refused ones are skipped here:
    :func:`target_table` reports them)."""
    from .plants.equations.expressions import ExpressionError, parse_expression

    used: set[str] = set()
    for values in exp.classify.targets.values():
        for v in values:
            try:
                used |= parse_expression(v, list(exp.plant.params)).names
            except ExpressionError:
                continue                      # target_table reports the expression
    return used


def _axis_name_problem(axis: str) -> tuple[str, str] | None:
    """(key path, message) when ``axis`` cannot name a swept axis, else None: the name becomes a
    variable of the result file's ``/basin`` and ``/axes``, so it must be a :data:`SAFE_NAME` and
    not one of the writer's own variables."""
    from .io.netcdf import reserved_variable_names

    what = "the axis becomes a variable of the result file (/basin/NAME), so its name must be " + SAFE_NAME_RULE
    if not axis:
        return "grid.axes", f"an axis has an empty name; {what}, e.g. across"
    if not SAFE_NAME.fullmatch(axis):
        return "grid.axes", f"axis name {excerpt(axis, 40)} is not allowed: {what}"
    if axis in reserved_variable_names():
        return (f"grid.axes.{axis}", f"{axis!r} names a dataset of the result file (/basin/{axis}); an axis needs "
                                     "another name (rename the state or the line axis)")
    return None


def _check_refine(exp: Experiment) -> list[tuple[str, str]]:
    """``grid.refine`` against the rest: 1- to 3-D grids, final n - 1 divisible by 2^levels, no noise."""
    grid = exp.grid
    if grid.refine is None:
        return []
    k = grid.refine.levels
    step = 2 ** k
    if len(grid.axes) not in REFINE_DIMS:
        return [("grid.refine", f"refinement works on 1-, 2- and 3-D grids, this one has {len(grid.axes)} axes "
                                "(a 4-D region is better sampled: use sample:)")]
    errors = []
    for axis, spec in grid.axes.items():
        if (spec.n - 1) % step:
            lo = max(step + 1, (spec.n - 1) // step * step + 1)
            hi = ((spec.n - 1) // step + 1) * step + 1
            near = f"{lo} or {hi}" if lo != hi and lo < spec.n else f"{hi}"
            errors.append((f"grid.axes.{axis}.n", f"with grid.refine.levels = {k}, n is the final resolution and "
                                                  f"n - 1 must be divisible by 2^{k} = {step} (the coarse lattice "
                                                  f"takes every {step}th point), got n = {spec.n}; e.g. n = {near}"))
    if exp.noise.active:
        errors.append(("grid.refine", "refinement cannot be combined with noise: under noise a point's outcome is "
                                      "random (its stream is chosen by its flat index, for contiguous tiles), so "
                                      "agreeing corners say nothing about the points between them; remove "
                                      "grid.refine or set noise.sigma to 0"))
    return errors


def canonical_yaml(exp: Experiment) -> str:
    """The resolved experiment as YAML text (keys in schema order), the basis of its hash."""
    return yaml.safe_dump(exp.model_dump(mode="json"), sort_keys=False, default_flow_style=None)


def validate_tree(tree: Any, sources: _Sources) -> Experiment:
    if not isinstance(tree, dict):
        raise ConfigError(f"{sources.main}: expected a YAML mapping at the top level, got {type(tree).__name__}.")
    huge = _huge_integer_keys(tree)
    if huge:
        raise ConfigError(" ".join(f"{sources.origin(path)}: key {'.'.join(map(str, path))}: number is too large "
                                   f"(an integer of {bits} bits, beyond double precision: at most 1.8e308)."
                                   for path, bits in huge[:3]))
    try:
        exp = Experiment.model_validate(tree)
    except ValidationError as err:
        raise ConfigError(_format_validation(err, sources, _unknown_coordinates_of_tree(tree))) from None
    from .plants.equations.plant import PlantSpecError

    try:
        exp.plant_model
    except PlantSpecError as exc:
        raise ConfigError(exc.describe(sources.origin(("plant", *exc.key.split("."))))) from None
    except PlantLoadError as exc:
        key = "plant.python" if exp.plant.python is not None else "plant.model"
        raise ConfigError(f"{sources.origin(tuple(key.split('.')))}: key {key}: {exc}.") from None
    problems = _check_against_plant(exp)
    if problems:
        raise ConfigError(" ".join(f"{sources.origin(tuple(k.split('.')))}: key {k}: {m}."
                                   for k, m in problems))
    try:
        table = target_table(exp)
    except TargetError as exc:
        raise ConfigError(f"{sources.origin(tuple(exc.key.split('.')))}: {exc.text}") from None
    from .equilibria import TargetWarning, target_problems

    problems = [(f"{sources.origin(tuple(k.split('.')))}: key {k}: {m}.", refused)
                for k, m, refused in target_problems(exp, table)]
    if any(refused for _, refused in problems):
        raise ConfigError(" ".join(text for text, refused in problems if refused))
    for text, _ in problems:
        warnings.warn(text, TargetWarning, stacklevel=2)
    return exp


def load_experiment(path: str | Path, overrides: Sequence[str] = ()) -> LoadedConfig:
    """Read, inline includes, apply ``overrides`` and validate the experiment at ``path``."""
    path = Path(path)
    sources = _Sources(str(path))
    tree = _read_mapping(path, "config")
    _inline_includes(tree, path.parent, str(path), sources)
    tree = apply_overrides(tree, overrides, sources)
    execution = _pop_execution(tree, sources)
    exp = validate_tree(tree, sources)
    text = canonical_yaml(exp)
    return LoadedConfig(exp, path, text, hashlib.sha256(text.encode()).hexdigest(), execution)


def experiment_from_mapping(tree: Mapping, *, base_dir: str | Path = ".", overrides: Sequence[str] = (),
                            origin: str = "<config dict>") -> LoadedConfig:
    """Like :func:`load_experiment` for a config given as a mapping (the YAML's structure):
    relative include paths are taken from ``base_dir``; the same validation and messages, with
    ``origin`` in place of the file name."""
    if not isinstance(tree, Mapping):
        raise ConfigError(f"{origin}: expected a mapping (the config's keys), got {type(tree).__name__}.")
    sources = _Sources(origin)
    tree = copy.deepcopy(dict(tree))
    _inline_includes(tree, Path(base_dir), origin, sources)
    tree = apply_overrides(tree, overrides, sources)
    execution = _pop_execution(tree, sources)
    exp = validate_tree(tree, sources)
    text = canonical_yaml(exp)
    return LoadedConfig(exp, Path(origin), text, hashlib.sha256(text.encode()).hexdigest(), execution)


def experiment_from_yaml_text(text: str, origin: str = "<stored config>") -> Experiment:
    """Validate a resolved config stored as YAML text (e.g. the ``config`` attribute of a result)."""
    try:
        tree = safe_load_unique(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{origin}: malformed YAML: {yaml_problem(exc)}.") from None
    return validate_tree(tree, _Sources(origin))


def state_defaults(exp: Experiment) -> Mapping[str, float]:
    """Target value of every state coordinate (the plant's equilibrium, e.g. the pendulum's upright
    state, unless ``target`` is set)."""
    plant = exp.plant_model
    target = exp.target if exp.target is not None else list(plant.upright(plant.param_array(exp.plant.params)))
    return dict(zip(plant.state_names, map(float, target)))


class TargetError(ValueError):
    """A target that cannot be evaluated: ``key`` the dotted config key, ``text`` the message."""

    def __init__(self, key: str, text: str):
        super().__init__(text)
        self.key, self.text = key, text


@dataclass(frozen=True)
class TargetTable:
    """The states a trajectory can be captured by: row 0 the controller's target, then
    ``classify.targets`` (one listed equal to row 0 lends it its name and is not repeated)."""

    names: tuple[str, ...]
    states: np.ndarray           # (m, n_states)

    @property
    def extra(self) -> np.ndarray:
        """Rows after the controller's target, as the kernel takes them."""
        return np.ascontiguousarray(self.states[1:], dtype=np.float64)


def target_table(exp: Experiment) -> TargetTable:
    """Evaluate the targets of ``exp`` (TargetError naming the key when one fails)."""
    from .plants.equations.expressions import ExpressionError, evaluate, parse_expression
    from .plants.equations.plant import PlantSpecError

    plant = exp.plant_model
    key = "target" if exp.target is not None else "plant.equilibrium"
    try:
        main = np.array(list(state_defaults(exp).values()), dtype=float)
    except PlantSpecError as exc:
        raise TargetError(f"plant.{exc.key}", exc.describe("", "plant").lstrip(": ")) from None
    if not np.all(np.isfinite(main)):
        raise TargetError(key, f"key {key}: the target must be finite, got {main.tolist()}.")
    params = dict(zip(plant.param_names, map(float, plant.param_array(exp.plant.params))))
    names, rows = ["target"], [main]
    for name, values in exp.classify.targets.items():
        row = []
        for j, v in enumerate(values):
            k = f"classify.targets.{name}.{j}"
            try:
                row.append(float(evaluate(parse_expression(v, list(params)), params)))
            except ExpressionError as exc:
                raise TargetError(k, exc.describe("", k).lstrip(": ")) from None
            if not math.isfinite(row[-1]):
                raise TargetError(k, f"key {k}: expected a finite value, got {row[-1]}.")
        row = np.array(row)
        if np.array_equal(row, main) and names[0] == "target":
            names[0] = name
            continue
        names.append(name)
        rows.append(row)
    if len(set(names)) != len(names):
        raise TargetError("classify.targets", "key classify.targets: the controller's target is called 'target'; "
                                              "give the listed targets other names.")
    return TargetTable(tuple(names), np.array(rows, dtype=float).reshape(len(rows), plant.n_states))
