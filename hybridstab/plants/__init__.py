"""Registry of plants by the name configs use (``plant.model``)."""

from .base import RHS_SIGNATURE, RHS_TYPE, Plant
from .double_pendulum import DOUBLE_PENDULUM
from .linear import LINEAR_2D
from .normal_form import NORMAL_FORM

PLANTS: dict[str, Plant] = {p.name: p for p in (DOUBLE_PENDULUM, NORMAL_FORM, LINEAR_2D)}


def get_plant(name: str) -> Plant:
    """The registered plant called ``name`` (KeyError lists the known names)."""
    try:
        return PLANTS[name]
    except KeyError:
        raise KeyError(f"unknown plant {name!r}; known plants: {', '.join(sorted(PLANTS))}") from None


__all__ = ["PLANTS", "Plant", "RHS_SIGNATURE", "RHS_TYPE", "get_plant"]
