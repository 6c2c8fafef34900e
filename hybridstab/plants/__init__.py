"""Plants by the name configs use (``plant.model``), from a Python file, or from equations.

Three routes give a :class:`Plant`:

* a registered name: the built-in plants below, and every plant an installed package declares
  in the entry-point group ``hybridstab.plants`` (``name = "package.module:PLANT"``, the object
  a ``Plant`` or a function of no arguments returning one);
* ``plant: {python: path/to/plant.py}``: a Python file defining ``PLANT`` (or exactly one
  ``Plant``) at module level (:func:`load_plant_file`);
* ``plant: {model: equations, ...}``: equations in the config (:mod:`.equations`).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import sys
from pathlib import Path

from .base import RHS_LANES_SIGNATURE, RHS_SIGNATURE, RHS_TYPE, Plant, lazy_njit, plant_problems
from .double_pendulum import DOUBLE_PENDULUM
from .linear import LINEAR_2D
from .normal_form import NORMAL_FORM

#: the plants built into the package
PLANTS: dict[str, Plant] = {p.name: p for p in (DOUBLE_PENDULUM, NORMAL_FORM, LINEAR_2D)}
ENTRY_POINT_GROUP = "hybridstab.plants"
#: ``plant.model`` of a plant written as equations in the config
EQUATIONS = "equations"


class PlantLoadError(ValueError):
    """A plant that cannot be loaded (message for the user, without a traceback)."""


@functools.cache
def _entry_points() -> dict:
    from importlib.metadata import entry_points

    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP) if ep.name not in PLANTS}


def plant_names() -> list[str]:
    """Every registered plant name: built in, then from installed packages."""
    return sorted(PLANTS) + sorted(_entry_points())


def is_registered(name: str) -> bool:
    return name in PLANTS or name in _entry_points()


def _checked(obj, where: str) -> Plant:
    if callable(obj) and not isinstance(obj, Plant):
        obj = obj()
    if not isinstance(obj, Plant):
        raise PlantLoadError(f"{where} is a {type(obj).__name__}, expected a hybridstab.plants.Plant")
    return obj


@functools.cache
def get_plant(name: str) -> Plant:
    """The registered plant called ``name`` (KeyError lists the known names)."""
    if name in PLANTS:
        return PLANTS[name]
    ep = _entry_points().get(name)
    if ep is None:
        raise KeyError(f"unknown plant {name!r}; known plants: {', '.join(plant_names())}")
    try:
        obj = ep.load()
    except Exception as exc:             # a third-party package's import error, reported as data
        raise PlantLoadError(f"plant {name!r} of entry point {ep.value!r} failed to load: "
                             f"{type(exc).__name__}: {exc}") from None
    return _checked(obj, f"entry point {name} = {ep.value}")


@functools.cache
def _load_file(path: str, mtime_ns: int) -> Plant:
    file = Path(path)
    digest = hashlib.sha256(str(file).encode()).hexdigest()[:16]
    module_name = f"hybridstab_user_plants.p{digest}_{mtime_ns}"
    spec = importlib.util.spec_from_file_location(module_name, file)
    if spec is None or spec.loader is None:
        raise PlantLoadError(f"{file}: not a Python file that can be imported")
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module
    try:
        spec.loader.exec_module(module)  # the user's own plant code, asked for by plant.python
    except Exception as exc:
        sys.modules.pop(module_name, None)
        raise PlantLoadError(f"{file}: importing it failed: {type(exc).__name__}: {exc}") from None
    if hasattr(module, "PLANT"):
        return _checked(module.PLANT, f"{file}: PLANT")
    found = [v for v in vars(module).values() if isinstance(v, Plant)]
    if len(found) != 1:
        raise PlantLoadError(f"{file}: expected a module-level PLANT (or exactly one Plant), found "
                             f"{len(found)} Plant objects")
    return found[0]


def load_plant_file(path: str | Path) -> Plant:
    """The plant defined by the Python file ``path`` (``PLANT``, or its one ``Plant``); imported
    once per process and file version."""
    file = Path(path).resolve()
    if not file.is_file():
        raise PlantLoadError(f"{file} does not exist or is not a file")
    from ..io.kernelfs import kernel_filesystem

    fstype = kernel_filesystem(file.stat())
    if fstype is not None:
        raise PlantLoadError(f"{file} is a file of the kernel's {fstype} file system (an interface to the kernel, "
                             "whose read can block or never end), not a Python file")
    try:
        return _load_file(str(file), file.stat().st_mtime_ns)
    except ValueError as exc:            # Plant's own check (__post_init__) of the file's plant
        if isinstance(exc, PlantLoadError):
            raise
        raise PlantLoadError(f"{file}: {exc}") from None


__all__ = ["ENTRY_POINT_GROUP", "EQUATIONS", "PLANTS", "Plant", "PlantLoadError", "RHS_LANES_SIGNATURE",
           "RHS_SIGNATURE", "RHS_TYPE", "get_plant", "is_registered", "lazy_njit", "load_plant_file",
           "plant_names", "plant_problems"]
