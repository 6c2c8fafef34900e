"""What makes an HDF5 file netCDF-4 (and CF) readable: coordinate variables in the group of the
variables that use them, flag attributes for codes, UDUNITS units."""

from __future__ import annotations

import numpy as np

#: CF conventions the files follow (root attribute ``Conventions``)
CONVENTIONS = "CF-1.8"

#: the variables :func:`hybridstab.io.results.write_result` creates in ``/basin`` and ``/samples``
#: besides the per-point fields (:data:`hybridstab.points.FIELD_NAMES`) and the swept axes
LAYOUT_VARIABLES = ("state", "target_name", "target_state", "computed",
                    "sample", "x0", "replicate", "category", "fraction", "fraction_low", "fraction_high",
                    "attractor", "orbit_kind", "orbit_period", "orbit_point", "orbit_spread", "orbit_lower",
                    "orbit_upper")
#: the per-point orbit summaries of a survey that looks for attractors: variable -> field of
#: :class:`hybridstab.orbits.OrbitSummary`
ORBIT_VARIABLES = {"orbit_kind": "kind", "orbit_period": "period", "orbit_point": "point",
                   "orbit_spread": "spread", "orbit_lower": "lower", "orbit_upper": "upper"}


def reserved_variable_names() -> frozenset[str]:
    """Every name the result writer gives a variable of ``/basin`` or ``/samples`` itself: a swept
    axis, which becomes a variable of ``/basin`` too, must be called otherwise."""
    from ..points import FIELD_NAMES

    return frozenset(FIELD_NAMES) | frozenset(LAYOUT_VARIABLES)


def udunits(unit: str) -> str:
    """A state unit as CF's ``units`` (UDUNITS): dimensionless quantities are ``1``."""
    return unit if unit else "1"


def flag_attrs(values, meanings, dtype) -> dict:
    """CF flag attributes: ``flag_values`` (the codes, in ``dtype``) and ``flag_meanings`` (one
    word per code)."""
    return {"flag_values": np.asarray(list(values), dtype=dtype),
            "flag_meanings": " ".join(str(m).replace(" ", "_") for m in meanings)}


def flags(ds, values, meanings) -> None:
    """:func:`flag_attrs` on the dataset ``ds`` (in its dtype)."""
    ds.attrs.update(flag_attrs(values, meanings, ds.dtype))


def coordinate(group, name: str, values, **attrs):
    """A coordinate variable (HDF5 dimension scale) ``name`` in ``group``: netCDF-4 sees the
    dimensions of a group's variables only among the scales of that group and its ancestors."""
    ds = group.create_dataset(name, data=values)
    ds.make_scale(name)
    for k, v in attrs.items():
        ds.attrs[k] = v
    return ds


def time_attrs(unit: str) -> dict:
    """``units`` and ``long_name`` of ``time_to_capture``: the plant's time unit when it names one
    (``units: {t: s}``), else ``1``, the plant's own (nondimensional) time unit, as the long name says."""
    if unit:
        return {"units": unit, "long_name": "time to capture; NaN where not captured"}
    return {"units": "1", "long_name": "time to capture, in the plant's time unit (g = 1 for the pendulum); NaN "
                                       "where not captured"}


#: attributes of ``/basin/computed`` (a refined grid's), besides its flags
COMPUTED_ATTRS = {"long_name": "1 where the trajectory was integrated, 0 where the outcome was inferred from the "
                               "corners of a cell of one outcome (grid.refine)"}


def mode_flags(result) -> tuple[list[int], list[str]]:
    """``final_mode``'s flag values and meanings: -1 open loop, the barrier patches, the linear
    patch; and -2, an inferred point, in a refined grid."""
    values, meanings = [-1, *range(len(result.mode_names))], ["open_loop", *result.mode_names]
    if getattr(result, "refine", None) is not None:
        from ..refine import INFERRED_MODE

        values, meanings = [INFERRED_MODE, *values], ["inferred", *meanings]
    return values, meanings
