"""The record of one trajectory of an experiment's hybrid closed loop.

:func:`hybridstab.kernel.run_trajectory` integrates one initial state (the same kernel as the
basin survey) and records, besides the states, the time series a reader wants: the switching
function ``h(t) = normal . d(x)`` and the distance ``|d(x)|`` to the target, where
``d(x) = x - target`` with angle coordinates wrapped into [-pi, pi) when ``wrap_angles`` is set
(computed by the kernel's own :func:`~hybridstab.kernel.engine.switching_coordinates`, exactly
what the automaton sees), and the mode sequence as a run-length table (:class:`ModeRuns`).

Modes (as in :mod:`hybridstab.kernel.engine`): ``0 .. K-1`` barrier patches (patch i holds
``controls[i]``), ``K`` the linear patch, ``-1`` open loop (no controller). ``mode[k]`` and
``u[k]`` are the mode and control held over the step from ``t[k]`` to ``t[k+1]``; the last row
holds the final state, the mode the automaton assigned to it and ``u = NaN``.

``switches`` is the kernel's count of mode changes; a jump over several levels in one step counts
once per level crossed, so it can exceed the number of runs minus one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..outcomes import OUTCOME_NAMES

__all__ = ["ModeRuns", "Trajectory", "mode_label", "mode_runs"]


@dataclass(frozen=True, eq=False)
class ModeRuns:
    """Run-length table of a per-row mode array (see the module docstring)."""

    start_index: np.ndarray
    start_time: np.ndarray
    mode: np.ndarray
    duration: np.ndarray

    def __len__(self) -> int:
        return int(self.mode.shape[0])

    def expand(self, n_rows: int) -> np.ndarray:
        """The per-row mode array the table encodes (``n_rows`` rows)."""
        counts = np.diff(np.append(self.start_index, n_rows))
        return np.repeat(self.mode, counts).astype(np.int32)


def mode_runs(t, mode) -> ModeRuns:
    """Run-length encode ``mode`` (one entry per row of ``t``)."""
    t = np.asarray(t, dtype=np.float64)
    mode = np.asarray(mode, dtype=np.int32)
    if t.shape != mode.shape or t.ndim != 1:
        raise ValueError(f"t and mode must be 1-D of equal length, got {t.shape} and {mode.shape}")
    if mode.size == 0:
        empty = np.zeros(0)
        return ModeRuns(np.zeros(0, dtype=np.int64), empty, np.zeros(0, dtype=np.int32), empty)
    start = np.concatenate([[0], np.flatnonzero(np.diff(mode)) + 1]).astype(np.int64)
    ends = np.append(t[start[1:]], t[-1])
    return ModeRuns(start_index=start, start_time=t[start], mode=mode[start], duration=ends - t[start])


def mode_label(mode: int, controls, has_linear: bool, control_name: str = "u") -> str:
    """Human-readable name of a mode: ``patch 2 (alpha = 1)``, ``linear``, ``open loop``."""
    k = len(controls)
    mode = int(mode)
    if mode == -1:
        return "open loop"
    if 0 <= mode < k:
        return f"patch {mode} ({control_name} = {float(controls[mode]):g})"
    if mode == k and has_linear:
        return "linear"
    return f"mode {mode}"


@dataclass(frozen=True, eq=False)
class Trajectory:
    """One recorded trajectory with everything needed to plot and store it (see the module docstring).

    :func:`hybridstab.kernel.run_trajectory` fills every field from the problem it ran; the
    config's ``name``, horizon ``t_max``, text and sha256 are added by
    :func:`hybridstab.trajectory.record_trajectory` (a bare kernel run has ``name`` and the
    config fields empty and ``t_max`` = steps of the horizon x dt).
    """

    x0: np.ndarray
    t: np.ndarray
    x: np.ndarray
    mode: np.ndarray
    u: np.ndarray
    h: np.ndarray                   # NaN without barriers
    distance: np.ndarray
    outcome: int
    t_capture: float
    switches: int
    steps: int
    final_mode: int
    state_names: tuple[str, ...]
    state_units: tuple[str, ...]
    control_name: str
    target: np.ndarray
    normal: np.ndarray | None
    levels: np.ndarray
    controls: np.ndarray
    gains: np.ndarray | None
    enter_radius2: float            # NaN without a linear hand-over (no linear law, or no barriers)
    exit_radius2: float
    wrap_angles: bool
    dt: float
    t_max: float
    runs: ModeRuns
    captured_by: str | None = None  # the capturing target's name (classify.targets), None if not captured
    name: str = ""
    config_yaml: str = ""
    config_sha256: str = ""

    @property
    def outcome_name(self) -> str:
        return OUTCOME_NAMES[self.outcome]

    @property
    def has_linear(self) -> bool:
        return self.gains is not None

    @property
    def n_patches(self) -> int:
        return int(len(self.levels))

    def label(self, mode: int) -> str:
        return mode_label(mode, self.controls, self.has_linear, self.control_name)

    def mode_labels(self) -> dict[int, str]:
        """Every mode of the controller (open loop only when there is no controller at all)."""
        modes = list(range(self.n_patches))
        if self.has_linear:
            modes.append(self.n_patches)
        if not modes:
            modes = [-1]
        return {m: self.label(m) for m in modes}

    @property
    def final_distance(self) -> float:
        return float(self.distance[-1])

    def summary(self, max_runs: int = 20) -> dict:
        """JSON-ready summary (``mode_runs`` lists the first ``max_runs`` runs)."""
        runs = [{"mode": int(m), "label": self.label(m), "start_time": float(s), "duration": float(d)}
                for m, s, d in zip(self.runs.mode[:max_runs], self.runs.start_time[:max_runs],
                                   self.runs.duration[:max_runs])]
        finite = np.isfinite(self.x[-1]).all()
        return {
            "name": self.name,
            "x0": [float(v) for v in self.x0],
            "state_names": list(self.state_names),
            "outcome": self.outcome_name,
            # the name surveys use; t_capture is its alias for one release
            "time_to_capture": None if math.isnan(self.t_capture) else float(self.t_capture),
            "t_capture": None if math.isnan(self.t_capture) else float(self.t_capture),
            "captured_by": self.captured_by,
            "t_end": float(self.t[-1]),
            "steps": int(self.steps),
            "dt": float(self.dt),
            "switches": int(self.switches),
            "n_mode_runs": len(self.runs),
            "mode_runs": runs,
            "final_mode": int(self.final_mode),
            "final_mode_label": self.label(self.final_mode),
            "final_state": [float(v) for v in self.x[-1]] if finite else None,
            "final_distance": float(self.final_distance) if math.isfinite(self.final_distance) else None,
            "min_distance": float(np.nanmin(self.distance)) if np.isfinite(self.distance).any() else None,
            "config_sha256": self.config_sha256,
        }
