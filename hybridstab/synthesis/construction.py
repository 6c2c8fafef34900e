"""The paper's construction of a safety net: K symmetric barrier pairs h = +-e_i with controls
-+c_i whose c_i / e_i clears the theory's bound (Table I for two real unstable eigenvalues,
Fact 1; 1 for one, where a pair traps its strip exactly when c/e > 1), with |c_i| <= U.

With ``normal: auto`` the switching function is h = X2 - X1 in normal-form units (one unstable
eigenvalue: h = -X), so a level is the normal form's e and |control| / |level| is the c/e of
Table I (``hybridstab.problem.resolve_normal``). A positive level carries a negative control (the
orientation that pushes h back to 0, docs/paper.md E8).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import ConfigError


@dataclass(frozen=True)
class Design:
    """One candidate: pair i has control magnitude ``controls[i]`` and ratio ``ratios[i]`` = c/e
    (so its level is controls[i] / ratios[i]); the linear patch is entered below ``enter_r2`` and
    left above ``exit_r2``; its law is the LQR law with Q = diag(``lqr_q``) and R = 1, or the
    config's law when ``lqr_q`` is None."""

    controls: tuple[float, ...]
    ratios: tuple[float, ...]
    enter_r2: float
    exit_r2: float
    lqr_q: tuple[float, ...] | None = None

    @property
    def half_levels(self) -> np.ndarray:
        return np.asarray(self.controls) / np.asarray(self.ratios)

    def chain(self) -> tuple[list[float], list[float]] | None:
        """(levels, controls) of the barrier chain, pairs ordered by level (inner first), or None
        when two pairs share a level (no strictly increasing chain)."""
        e = self.half_levels
        order = np.argsort(e, kind="stable")
        e, c = e[order], np.asarray(self.controls)[order]
        if np.any(np.diff(e) <= 1e-12 * e[1:]):
            return None
        levels = [float(-x) for x in e[::-1]] + [float(x) for x in e]
        controls = [float(x) for x in c[::-1]] + [float(-x) for x in c]
        return levels, controls


def theory_bound(normal_form) -> float:
    """The least c/e the theory needs for one barrier pair: Table I's bound for the ratio of two
    real unstable eigenvalues, 1 for one unstable eigenvalue."""
    from ..design.table1 import table1_bound

    return 1.0 if normal_form.dim == 1 else float(table1_bound(normal_form.ratio))


def first_design(bound: float, u_max: float, pairs: int, margin: float, enter_r2: float, exit_r2: float,
                 lqr_q: tuple[float, ...] | None = None) -> Design:
    """The construction: pair i (1..K) with control c_i = U i / K and c_i / e_i = margin x bound,
    so the outermost pair uses the whole actuator range and every pair clears the bound; the
    linear law is the config's, or LQR with Q = diag(``lqr_q``), R = 1."""
    if pairs < 1:
        raise ConfigError(f"--pairs: expected at least one barrier pair, got {pairs}.")
    if not margin > 1:
        raise ConfigError(f"margin: expected a factor > 1 over the bound, got {margin!r}.")
    controls = tuple(u_max * i / pairs for i in range(1, pairs + 1))
    return Design(controls=controls, ratios=(margin * bound,) * pairs, enter_r2=enter_r2, exit_r2=exit_r2,
                  lqr_q=lqr_q)
