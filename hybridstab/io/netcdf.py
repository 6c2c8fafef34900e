"""What makes an HDF5 file netCDF-4 (and CF) readable: coordinate variables in the group of the
variables that use them, flag attributes for codes, UDUNITS units."""

from __future__ import annotations

import numpy as np

#: CF conventions the files follow (root attribute ``Conventions``)
CONVENTIONS = "CF-1.8"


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
