"""Checks of the Python API's arguments (:mod:`hybridstab.api`, :class:`~hybridstab.result.SurveyResult`):
a wrong type or range raises :class:`~hybridstab.config.ConfigError` naming the function and the
argument, in one paragraph, before any work starts."""

from __future__ import annotations

import math
import numbers
import operator
import os
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .config import ConfigError, excerpt


def type_name(value: Any) -> str:
    """The name of ``value``'s type, as messages show it."""
    return type(value).__name__


def path_argument(value: Any, where: str, what: str) -> Path:
    """``value`` as a :class:`Path` when it is a non-empty str or an ``os.PathLike`` of a str;
    else a ConfigError ``"<where>: expected a path to <what> (str or os.PathLike), got <type>."``"""
    if isinstance(value, os.PathLike):
        value = os.fspath(value)
    if not isinstance(value, str):
        raise ConfigError(f"{where}: expected a path to {what} (str or os.PathLike), got {type_name(value)}.")
    if not value:
        raise ConfigError(f"{where}: expected a path to {what} (str or os.PathLike), got an empty string.")
    return Path(value)


def positive_int_argument(value: Any, where: str) -> int | None:
    """``value`` as an int >= 1 (an integral number such as ``4`` or ``numpy.int64(4)``; not a
    bool, a float or a string), or None when it is None; else a ConfigError naming ``where``."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ConfigError(f"{where}: expected a positive integer or None, got {type_name(value)} {excerpt(value)}.")
    count = operator.index(value)
    if count < 1:
        raise ConfigError(f"{where}: expected a positive integer or None, got {count}.")
    return count


def flag_argument(value: Any, where: str) -> bool | None:
    """``value`` when it is True, False or None; else a ConfigError naming ``where``."""
    if value is not None and not isinstance(value, bool):
        raise ConfigError(f"{where}: expected True, False or None, got {type_name(value)} {excerpt(value)}.")
    return value


def real_argument(value: Any, where: str) -> float:
    """``value`` as a finite float (an int or float, numpy's too; not a bool or a string); else
    a ConfigError naming ``where``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigError(f"{where}: expected a finite number, got {type_name(value)} {excerpt(value)}.")
    number = float(value)
    if not math.isfinite(number):
        raise ConfigError(f"{where}: expected a finite number, got {number!r}.")
    return number


def plain_value(value: Any) -> Any:
    """``value`` with numpy scalars and arrays, tuples and mappings turned into the Python
    numbers, lists and dicts YAML writes (a value of another type is returned as it is)."""
    import numpy as np

    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [plain_value(v) for v in value]
    if isinstance(value, Mapping):
        return {k: plain_value(v) for k, v in value.items()}
    return value


SET_EXPECTED = ("expected a mapping of dotted keys to values ({'grid.axes.q1.n': 41}) or a list of "
                "'KEY=VALUE' strings")


def override_strings(overrides: Any) -> list[str]:
    """``--set`` strings from the API's ``set``: a mapping of dotted keys (str) to values (numbers,
    strings, booleans, None, and lists and dicts of them; numpy values too), or a list or tuple of
    'KEY=VALUE' strings; anything else is a ConfigError naming ``set``."""
    if overrides is None:
        return []
    if isinstance(overrides, Mapping):
        return [_override_text(key, value) for key, value in overrides.items()]
    if not isinstance(overrides, (list, tuple)):
        raise ConfigError(f"set: {SET_EXPECTED}, got {type_name(overrides)}.")
    for item in overrides:
        if not isinstance(item, str):
            raise ConfigError(f"set: {SET_EXPECTED}; an item of the list is {type_name(item)} {excerpt(item)}.")
    return list(overrides)


def override_text(key: str, value: Any) -> str:
    """A ``--set`` string that parses back to exactly ``value``."""
    import yaml

    text = yaml.safe_dump(value, default_flow_style=True, width=math.inf)
    text = text.removesuffix("\n").removesuffix("\n...")        # a scalar's document end marker
    return f"{key}={text}"


def _override_text(key: Any, value: Any) -> str:
    """The ``--set`` string of one ``set`` entry (a ConfigError for a key that is not a dotted key
    string or a value YAML cannot write)."""
    import yaml

    if not isinstance(key, str) or "=" in key:
        raise ConfigError(f"set: {SET_EXPECTED}; the key {excerpt(key)} is not a dotted key string.")
    try:
        return override_text(key, plain_value(value))
    except yaml.representer.RepresenterError:
        raise ConfigError(f"set: key {excerpt(key)}: expected a number, string, boolean, None, or a list or dict of "
                          f"those (what a config holds), got {type_name(value)} {excerpt(value)}.") from None


def figure_path_argument(value: Any, where: str) -> Path:
    """:func:`path_argument` of a figure: its suffix must name a format of
    :data:`hybridstab.plots.output.FORMATS` (.png, .svg, .pdf), else a ConfigError naming ``where``."""
    from .plots.output import FORMATS

    path = path_argument(value, where, "a figure file")
    if path.suffix.lstrip(".").lower() not in FORMATS:
        raise ConfigError(f"{where}: {excerpt(str(path))}: cannot tell the figure format from the suffix "
                          f"{path.suffix!r}; expected one of {', '.join('.' + f for f in FORMATS)}.")
    return path


def parse_x0(text: str, state_names) -> np.ndarray:
    """``"2.5,3.6,0,0"`` -> array; a ConfigError naming --x0 and the state names otherwise."""
    names = tuple(state_names)
    expect = f"expected {len(names)} comma-separated numbers, one per state coordinate ({', '.join(names)})"
    parts = [p.strip() for p in str(text).split(",")]
    if len(parts) != len(names) or any(p == "" for p in parts):
        raise ConfigError(f"--x0 {excerpt(text)}: {expect}, got {len([p for p in parts if p])} value(s).")
    try:
        values = np.array([float(p) for p in parts])
    except ValueError:
        raise ConfigError(f"--x0 {excerpt(text)}: {expect}; not all of them are numbers.") from None
    if not np.isfinite(values).all():
        raise ConfigError(f"--x0 {excerpt(text)}: {expect}, all finite.")
    return values
