"""The paper's own stated values (Guckenheimer 1995), kept as labelled reference constants.

These are the only numbers of the reproduction that are not computed: what the paper prints, so
that the report can set each measured number beside the paper's. Everything measured comes from
the library (see :mod:`hybridstab.workflows.reproduce.claims`).
"""

from __future__ import annotations

#: Table I (§II): the paper's printed least c/e for each eigenvalue ratio lambda = lambda1/lambda2.
PAPER_TABLE1: tuple[tuple[float, float], ...] = (
    (1.5, 9.444), (2.0, 5.828), (2.5, 4.614), (3.0, 4.0), (3.5, 3.629), (5.0, 3.063), (10.0, 2.518),
    (100.0, 2.065),
)
#: Table I is printed "to three-digit accuracy" (§II): a computed value reproduces a row when it
#: rounds to the printed one at this many decimals.
PAPER_TABLE1_DECIMALS = 3

#: §IV: poles of the linear controller and the gains the paper says they give "(exactly)".
PAPER_POLES: tuple[float, ...] = (-0.4, -0.5, -0.6, -0.7)
PAPER_GAINS: tuple[float, ...] = (-3.395, 2.416, -1.1, 1.2595)

#: §IV: the switching function h = (q1 - pi)/4 - (q2 - pi)/4 + p1/12 - p2/6 (its normal) and the
#: paper's "control direction (0, 0, 2, 0)".
PAPER_NORMAL: tuple[float, ...] = (1 / 4, -1 / 4, 1 / 12, -1 / 6)
PAPER_CONTROL_DIRECTION: tuple[float, ...] = (0.0, 0.0, 2.0, 0.0)

#: §IV: the linear controller's basin in the plane p1 = p2 = 0, "a small elongated region around
#: the equilibrium diagonal q1 = q2 whose length along the diagonal is approximately 0.5, and whose
#: width is approximately 0.07".
PAPER_LINEAR_WIDTH = 0.07
PAPER_LINEAR_LENGTH = 0.5

#: §IV: the square with vertices (2.5, 2.5) and (3.7, 3.7) of the plane p1 = p2 = 0, claimed to lie
#: in the hybrid controller's domain of attraction.
PAPER_SQUARE: tuple[float, float] = (2.5, 3.7)

#: §IV: "an order of magnitude larger" (hybrid basin width over the linear one).
PAPER_WIDTH_RATIO = 10.0

#: §IV: switch to the linear controller at |x - upright|^2 < 0.002, away from it at > 0.005, and
#: "0.005 ~ (0.07)^2".
PAPER_ENTER_RADIUS2 = 0.002
PAPER_EXIT_RADIUS2 = 0.005

#: §IV: the barrier levels of h and the OCR's alpha list "5, 3, 1, -1, 3, 5" (docs/paper.md, fact 6: almost
#: certainly 5, 3, 1, -1, -3, -5, which configs/barriers/paper_literal.yaml uses).
PAPER_LEVELS: tuple[float, ...] = (-0.5, -0.3, -0.1, 0.1, 0.3, 0.5)
PAPER_ALPHA_OCR: tuple[float, ...] = (5.0, 3.0, 1.0, -1.0, 3.0, 5.0)

#: Fig. 4: "The initial point of the trajectory is (2.5, 3.6)" (in the plane p1 = p2 = 0).
PAPER_X0: tuple[float, ...] = (2.5, 3.6, 0.0, 0.0)

#: The plant of §IV: l1 = 1/2, l2 = 3/4, m1 = 2, m2 = 1.
PAPER_PLANT: dict[str, float] = {"l1": 0.5, "l2": 0.75, "m1": 2.0, "m2": 1.0}
