"""How a trajectory ends: the one enumeration of outcomes.

The kernel writes these codes (as int8), result and partial files store them with their names,
the plots colour them and the API counts them by name. Everything else about an outcome (its
name in files and summaries, its place in a table, its colour in a plot) is derived from
:class:`Outcome`.
"""

from __future__ import annotations

from enum import IntEnum

__all__ = ["OUTCOME_NAMES", "Outcome"]


class Outcome(IntEnum):
    """The outcome of one trajectory; the value is the code the kernel writes and files store.

    CAPTURED: in the linear patch with |x - target|^2 < capture_radius2 (or held there for
    classify.hold_time), or within capture_radius2 of an extra target; BOUNDED: the horizon was
    reached; ESCAPED: beyond escape_radius or outside classify.bounds; DIVERGED: the state
    became NaN or infinite.
    """

    CAPTURED = 0
    BOUNDED = 1
    ESCAPED = 2
    DIVERGED = 3

    @property
    def label(self) -> str:
        """The outcome's name in files, summaries and legends: ``captured``, ``bounded``, ..."""
        return self.name.lower()


#: every outcome's name, in code order (``OUTCOME_NAMES[code]``)
OUTCOME_NAMES: tuple[str, ...] = tuple(outcome.label for outcome in Outcome)
