"""Short, bounded views of any value for error messages: whatever the input, a message quotes at
most a few dozen characters of it."""

from __future__ import annotations

import math
from typing import Any

__all__ = ["excerpt"]


def excerpt(value: Any, limit: int = 80) -> str:
    """``repr(value)`` in at most ``limit`` characters (one line: control characters escaped).

    The work is bounded by ``limit``, not by the size of ``value``: the repr is written piece by
    piece and stops once ``limit`` characters are out, so a huge, deeply shared or recursive
    structure costs no more than a short one; an integer too long to write shows its digit count."""
    out = _BoundedRepr(limit + 1)
    out.write(value)
    shown = "".join(out.pieces)
    return shown if len(shown) <= limit else shown[: limit - 3] + "..."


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


