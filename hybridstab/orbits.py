"""A trajectory's orbit summary: what the observing kernel reports about where a trajectory ends up.

Each trajectory is summarized on its own (a pure function of its initial condition, computed in
the kernel, ``hybridstab.kernel.run_observed_batch``); the summaries are then grouped into
attractors by an order-independent rule. This module is the contract between the two halves: the
:class:`OrbitKind` codes and the :class:`OrbitSummary` record, arrays of length N (``(N, n)`` for
the per-state ones):

* ``kind`` int8, an :class:`OrbitKind`: -1 none (the trajectory ended captured by a named target,
  escaped, diverged, or its observation window had fewer than 2 samples), 0 fixed point,
  1 periodic orbit, 2 set (bounded, neither a fixed point nor a periodic orbit was established by
  the horizon: quasi-periodic or chaotic, or a slow transient).
* ``period`` float64: the period in time units (NaN unless kind 1). With a stroboscopic section of
  period T it is p T for a period-p point of the section.
* ``point`` float64 (N, n): a canonical point of the attractor. Kind 0: the final state (angle
  coordinates wrapped into [-pi, pi)). Kind 1 with a section: the lexicographically smallest of
  the p section points (angle coordinates wrapped into [-pi, pi) first). Kind 1 without a
  section: the mean over the last detected period (the states of the steps after one return up
  to the step of the next). Kind 2: the mean over the observation window (every step from the
  end of the transient; with a section, its section points).
* ``spread`` float64 (N, n): the standard deviation (divided by the number of samples) over the
  same samples as the mean; 0 for a fixed point; kind 1 with a section: over its p section points.
* ``lower``, ``upper`` float64 (N, n): the bounding box over the same samples (the point itself
  for a fixed point).

Angle coordinates (the plant's ``angle_mask``): samples are wrapped into [-pi, pi) before they
enter a box or a comparison; means are circular, atan2(mean sin, mean cos) in [-pi, pi), and
spreads the circular standard deviation sqrt(-2 ln R), R the mean resultant length. Distances
between states always wrap the difference of angle coordinates into [-pi, pi), whether or not the
controller's ``wrap`` is set: a rotating pendulum's angle grows without bound, but its orbit is
periodic on the circle. Where the kind is -1, period and the per-state arrays are NaN.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from enum import IntEnum

import numpy as np

__all__ = ["ORBIT_KIND_NAMES", "OrbitKind", "OrbitSummary"]


class OrbitKind(IntEnum):
    """What a trajectory's steady state was established to be; the value is the code the
    observing kernel writes (int8)."""

    NONE = -1
    FIXED_POINT = 0
    PERIODIC = 1
    SET = 2

    @property
    def label(self) -> str:
        """The kind's name in files and summaries: ``none``, ``fixed_point``, ``periodic``, ``set``."""
        return self.name.lower()


#: every kind's name by code: ``ORBIT_KIND_NAMES[code]``
ORBIT_KIND_NAMES: dict[int, str] = {int(kind): kind.label for kind in OrbitKind}


@dataclass
class OrbitSummary:
    """The orbit summaries of ``N`` trajectories (see the module docstring for the contract)."""

    kind: np.ndarray
    period: np.ndarray
    point: np.ndarray
    spread: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    @classmethod
    def empty(cls, n_points: int, n_states: int) -> "OrbitSummary":
        """Summaries of ``n_points`` trajectories not observed yet: kind -1, NaN elsewhere."""
        per_state = {name: np.full((n_points, n_states), np.nan) for name in ("point", "spread", "lower", "upper")}
        return cls(kind=np.full(n_points, int(OrbitKind.NONE), dtype=np.int8),
                   period=np.full(n_points, np.nan), **per_state)

    def arrays(self) -> tuple[np.ndarray, ...]:
        """The six arrays in field order (kind, period, point, spread, lower, upper)."""
        return tuple(getattr(self, f.name) for f in fields(self))

    def __len__(self) -> int:
        return int(self.kind.shape[0])
