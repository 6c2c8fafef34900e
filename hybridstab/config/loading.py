"""Loading an experiment: read the YAML, inline the files it includes, apply ``--set`` overrides,
validate and check it, and return it with its canonical text and hash (:class:`LoadedConfig`)."""

from __future__ import annotations

import copy
import hashlib
import re
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import yaml
from pydantic import BaseModel, ConfigDict, ValidationError

from ..errors import ConfigError
from ..plants import WRITTEN_MODELS, PlantLoadError, is_registered
from .checks import TargetError, _check_against_plant, _huge_integer_keys, _unknown_coordinates_of_tree, target_table
from .equilibria import TargetWarning, target_problems
from .execution import ExecutionOptions
from .keypaths import _get, _set, _Sources
from .messages import _dotted, _format_validation
from ..excerpts import excerpt
from .reading import _read_mapping, safe_load_unique, yaml_problem
from .schema import BarrierConfig, Experiment, LinearConfig, PlantConfig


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
        from ..display import config_fields, one_line

        return one_line("LoadedConfig", config_fields(self))

    def _repr_html_(self) -> str:
        """A notebook's table of the fields of :meth:`__repr__`."""
        from ..display import config_fields, html_table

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


def _include_path(folder: Path, name: str, where: str) -> Path:
    """The absolute path of the file ``name`` (relative to ``folder``), or a ConfigError for a
    name no file can have (a NUL character, more than 4096 characters)."""
    if "\x00" in name or len(name) > 4096:
        raise ConfigError(f"{where}: expected the path of a file, got {excerpt(name, 60)} (no file name holds a NUL "
                          "character or more than 4096 characters).")
    return (folder / name).resolve()


def _inline_includes(tree: dict, base_dir: Path, origin: str, sources: _Sources,
                     includable: Sequence[tuple] = _INCLUDABLE) -> None:
    """Replace string values at the ``includable`` keys by the mapping in the file they name."""
    for path in includable:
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
                if isinstance(value, str) and plant.get("model") in WRITTEN_MODELS and "name" not in plant:
                    plant["name"] = plant_name_from_file(value)
                elif (isinstance(model, str) and model.endswith((".yaml", ".yml")) and "name" not in plant
                      and plant.get("model") in WRITTEN_MODELS):
                    plant["name"] = plant_name_from_file(model)
                if isinstance(plant.get("python"), str):
                    where = Path(sources.origin(("plant", "python")))
                    folder = where.parent if where.is_file() else base_dir
                    plant["python"] = str(_include_path(folder, plant["python"], f"{origin}: key plant.python"))


def _sets_include(override: tuple, includable: tuple) -> bool:
    """Whether an override at key path ``override`` may name a file for the ``includable`` key:
    it writes that key or a mapping holding it, or the plant's ``model`` or ``python`` path."""
    return (includable[: len(override)] == override
            or (includable == ("plant",) and override in (("plant", "model"), ("plant", "python"))))


def _inline_override_includes(tree: dict, overrides: Sequence[str], sources: _Sources) -> None:
    """Inline the files that ``--set`` values name at includable keys (``--set plant=x.yaml``,
    ``--set controller.linear=gains.yaml``, ``--set plant.python=p.py``): a relative path given on
    the command line is relative to the working folder, like any path argument."""
    paths = [parse_override(text)[0] for text in overrides]
    for includable in _INCLUDABLE:
        setting = [path for path in paths if _sets_include(path, includable)]
        if setting:
            _inline_includes(tree, Path.cwd(), f"--set {_dotted(setting[-1])}", sources, (includable,))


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


#: keys whose value may be a word standing for a mapping: ``--set`` into a key below one spells
#: the word out first (``attractors: auto`` then ``--set classify.attractors.early_stop=false``)
SHORTHANDS = {("classify", "attractors"): {"auto": {"find": "auto"}}}


def apply_overrides(tree: dict, overrides: Sequence[str], sources: _Sources | None = None) -> dict:
    """A copy of ``tree`` with each ``KEY=VALUE`` applied by dotted path (dicts made as needed,
    a :data:`SHORTHANDS` word spelt out)."""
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
            words = SHORTHANDS.get(tuple(path[: i + 1]), {})
            if isinstance(nxt, str) and nxt in words:
                nxt = node[key] = copy.deepcopy(words[nxt])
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


def canonical_yaml(exp: Experiment) -> str:
    """The resolved experiment as YAML text (keys in schema order), the basis of its hash."""
    return yaml.safe_dump(exp.model_dump(mode="json"), sort_keys=False, default_flow_style=None)


def validate_tree(tree: Any, sources: _Sources) -> Experiment:
    if not isinstance(tree, dict):
        raise ConfigError(f"{sources.main}: expected a YAML mapping at the top level, got {type(tree).__name__}.")
    huge = _huge_integer_keys(tree)
    if huge:
        raise ConfigError(" ".join(f"{sources.origin(path)}: key {_dotted(path)}: number is too large "
                                   f"(an integer of {bits} bits, beyond double precision: at most 1.8e308)."
                                   for path, bits in huge[:3]))
    try:
        exp = Experiment.model_validate(tree)
    except ValidationError as err:
        raise ConfigError(_format_validation(err, sources, _unknown_coordinates_of_tree(tree))) from None
    from ..plants.equations.plant import PlantSpecError

    try:
        exp.plant_model
    except PlantSpecError as exc:
        raise ConfigError(exc.describe(sources.origin(("plant", *exc.key.split("."))))) from None
    except PlantLoadError as exc:
        key = "plant.python" if exp.plant.python is not None else "plant.model"
        raise ConfigError(f"{sources.origin(tuple(key.split('.')))}: key {key}: {exc}.") from None
    problems = _check_against_plant(exp)
    if problems:
        raise ConfigError(" ".join(f"{sources.origin(tuple(k.split('.')))}: key {_dotted(k.split('.'))}: {m}."
                                   for k, m in problems))
    try:
        table = target_table(exp)
    except TargetError as exc:
        raise ConfigError(f"{sources.origin(tuple(exc.key.split('.')))}: {exc.text}") from None
    problems = [(f"{sources.origin(tuple(k.split('.')))}: key {_dotted(k.split('.'))}: {m}.", refused)
                for k, m, refused in target_problems(exp, table)]
    if any(refused for _, refused in problems):
        raise ConfigError(" ".join(text for text, refused in problems if refused))
    for text, _ in problems:
        warnings.warn(text, TargetWarning, stacklevel=2)
    return exp


def _validate_with_points(tree: dict, base_dir: Path, sources: _Sources) -> Experiment:
    """:func:`validate_tree`, with a ``sample.points`` path read from ``base_dir`` first and the
    file's points checked against the validated experiment (:mod:`hybridstab.config.points_file`)."""
    from .checks import state_defaults
    from .points_file import check_points_file, resolve_points_file

    resolve_points_file(tree, base_dir, sources.origin(("sample", "points")))
    exp = validate_tree(tree, sources)
    if exp.sample is not None and exp.sample.points is not None:
        base = dict(state_defaults(exp)) | dict(exp.sample.fixed)
        check_points_file(exp.sample.points, exp.plant_model.state_names, exp.sample.fixed, base,
                          sources.origin(("sample", "points")))
    return exp


def load_experiment(path: str | Path, overrides: Sequence[str] = ()) -> LoadedConfig:
    """Read, inline includes, apply ``overrides`` and validate the experiment at ``path``."""
    path = Path(path)
    sources = _Sources(str(path))
    tree = _read_mapping(path, "config")
    _inline_includes(tree, path.parent, str(path), sources)
    tree = apply_overrides(tree, overrides, sources)
    _inline_override_includes(tree, overrides, sources)
    execution = _pop_execution(tree, sources)
    exp = _validate_with_points(tree, path.parent, sources)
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
    _inline_override_includes(tree, overrides, sources)
    execution = _pop_execution(tree, sources)
    exp = _validate_with_points(tree, Path(base_dir), sources)
    text = canonical_yaml(exp)
    return LoadedConfig(exp, Path(origin), text, hashlib.sha256(text.encode()).hexdigest(), execution)


def experiment_from_yaml_text(text: str, origin: str = "<stored config>") -> Experiment:
    """Validate a resolved config stored as YAML text (e.g. the ``config`` attribute of a result)."""
    try:
        tree = safe_load_unique(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{origin}: malformed YAML: {yaml_problem(exc)}.") from None
    return validate_tree(tree, _Sources(origin))
