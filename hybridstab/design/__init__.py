"""Controller design from the linearization (paper §II and §IV): a pure library.

Plain numpy arrays, floats and plant objects in; arrays, floats and frozen dataclasses out.

- ``linearize`` / ``control_curve_tangent``: ``A = dF/dx``, ``B = dF/du``; ``-A^{-1} v``.
- ``place_poles_paper`` (§IV formula), ``lqr_gains`` / ``solve_lqr``; closed loop ``A + v gamma^T``.
- ``switching_normal``: covector annihilating E_s and the control-curve tangent (§II remark 2).
- ``normal_form`` / ``barrier_pair_normal_form``: coordinates of eq. (1) and a barrier pair's c/e.
- ``table1_bound``: Table I (Theorem 2.1); ``cycle_threshold`` / ``barrier_cycle``: the actual
  threshold of a symmetric barrier pair and its cycle (beyond the paper).
- ``design_report``: all of it as a JSON-serializable dict.
- ``phase_portrait``: one barrier pair of the normal form in config units, its trapping region
  (Corollary 2.1) and the records of the §II portrait.
"""

from .barrier_cycle import (BarrierCycle, CycleThreshold, barrier_cycle, cycle_threshold, half_map,
                            origin_first_switch, saddle_node_threshold)
from .gains import (LQRSolution, closed_loop_matrix, controllability_rank, lqr_gains, place_poles_paper,
                    solve_lqr)
from .linearize import control_curve_tangent, fd_jacobian, linearize
from .normal_form import BarrierPairNF, NormalForm, barrier_pair_normal_form, normal_form
from .report import design_report, eigenvalue_pairs, feature_scale
from .spectrum import UnstablePair, sorted_eigenvalues, unstable_pair
from .switching import CovectorMatch, SwitchingNormal, match_covector, switching_normal
from .table1 import table1_bound, table1_residual

__all__ = [
    "BarrierCycle", "BarrierPairNF", "CovectorMatch", "CycleThreshold", "LQRSolution", "NormalForm",
    "SwitchingNormal", "UnstablePair", "barrier_cycle", "barrier_pair_normal_form", "closed_loop_matrix",
    "control_curve_tangent", "controllability_rank", "cycle_threshold", "design_report", "eigenvalue_pairs",
    "fd_jacobian", "feature_scale", "half_map", "linearize", "lqr_gains", "match_covector", "normal_form",
    "origin_first_switch", "place_poles_paper", "saddle_node_threshold", "solve_lqr", "sorted_eigenvalues",
    "switching_normal", "table1_bound", "table1_residual", "unstable_pair",
]
