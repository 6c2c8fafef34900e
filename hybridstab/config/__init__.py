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

The modules: :mod:`.schema` (the models), :mod:`.reading` (files and YAML), :mod:`.keypaths`
(key paths and where each came from), :mod:`.messages` (excerpts and error paragraphs),
:mod:`.checks` (checks against the plant, targets), :mod:`.equilibria` (whether the targets are
equilibria), :mod:`.loading` (the three steps, giving a :class:`LoadedConfig`) and
:mod:`.execution` (the ``execution:`` block, kept out of the hash).
This package re-exports the names the rest of hybridstab uses; its modules import one another,
never this package.
"""

from ..errors import ConfigError
from ..plants import EQUATIONS
from .checks import TargetError, TargetTable, state_defaults, target_table, unknown_coordinates
from .equilibria import TargetWarning
from .execution import ExecutionOptions, execution_for
from .keypaths import _Sources
from .loading import (LoadedConfig, apply_overrides, canonical_yaml, experiment_from_mapping, experiment_from_yaml_text,
                      load_experiment, parse_override, validate_tree)
from ..excerpts import excerpt
from .reading import (MAX_ALIAS_VALUES, MAX_CONFIG_BYTES, MAX_INT_CHARS, _read_mapping, read_text_file,
                      safe_load_unique, yaml_problem)
from .schema import (MAX_SAMPLES, MAX_STEPS, EquilibriumSolve, Experiment, GridConfig, PlantConfig, SampleConfig,
                     equation_spec, resolve_plant)

__all__ = [
    "EQUATIONS", "MAX_ALIAS_VALUES", "MAX_CONFIG_BYTES", "MAX_INT_CHARS", "MAX_SAMPLES", "MAX_STEPS", "ConfigError",
    "EquilibriumSolve", "ExecutionOptions", "Experiment", "GridConfig", "LoadedConfig", "PlantConfig",
    "SampleConfig", "TargetError", "TargetTable", "TargetWarning", "_Sources", "_read_mapping", "apply_overrides",
    "canonical_yaml", "equation_spec", "excerpt", "execution_for", "experiment_from_mapping",
    "experiment_from_yaml_text", "load_experiment", "parse_override", "read_text_file", "resolve_plant",
    "safe_load_unique", "state_defaults", "target_table", "unknown_coordinates", "validate_tree", "yaml_problem",
]
