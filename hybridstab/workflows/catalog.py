"""What ``hybridstab plants`` lists: every registered plant (built in, or from an installed
package's ``hybridstab.plants`` entry point) and the plant files of a folder (e.g.
``configs/plants``), each with its states and units, control input, parameters and defaults."""

from __future__ import annotations

from pathlib import Path

from pydantic import ValidationError

from ..config import ConfigError, PlantConfig, _read_mapping, resolve_plant
from ..plants import EQUATIONS, Plant, get_plant, plant_names


def plant_entry(plant: Plant, *, source: str, params: dict | None = None) -> dict:
    """One plant as plain data: name, source, description, states (name, unit), angles, control,
    parameters with their values (the defaults, or a plant file's own)."""
    values = {**plant.default_params, **(params or {})}
    return {
        "name": plant.name, "source": source, "description": plant.description,
        "states": [{"name": s, "unit": u} for s, u in zip(plant.state_names, plant.state_units)],
        "angles": [s for s in plant.state_names if s in plant.angles],
        "control": plant.control_names[0] if plant.control_names else None,
        "params": {k: float(values[k]) for k in plant.param_names},
    }


def plant_file_entry(path: Path) -> dict:
    """The entry of a plant YAML file (ConfigError naming the file if it is not one)."""
    tree = _read_mapping(path, "plant file")
    if tree.get("model") == EQUATIONS and "name" not in tree:
        tree["name"] = path.stem
    try:
        cfg = PlantConfig.model_validate(tree)
    except ValidationError as exc:
        raise ConfigError(f"{path}: not a plant file ({exc.errors()[0]['msg']}).") from None
    return plant_entry(resolve_plant(cfg), source=str(path), params=dict(cfg.params))


def plant_catalog(folder: str | Path | None = None) -> list[dict]:
    """Every registered plant, then every ``*.yaml`` plant file of ``folder`` (sorted by name)."""
    entries = [plant_entry(get_plant(name), source="registered") for name in plant_names()]
    if folder is not None:
        entries += [plant_file_entry(p) for p in sorted(Path(folder).glob("*.yaml"))]
    return entries
