name: hybrid_band_width
description: >
  Claim C7 (width): the working hybrid controller (configs/paper/double_pendulum_hybrid.yaml: the
  paper's linear controller and 0.002 / 0.005 hand-over, the designed barriers of
  configs/barriers/designed.yaml) along the line through upright perpendicular to the diagonal
  q1 = q2 in the plane p = 0, as configs/paper/linear_band_width.yaml does for the linear
  controller alone. The axis `across` is the signed Euclidean distance from upright in (q1, q2);
  the captured interval around 0 is the hybrid basin's width across the diagonal, to compare with
  the linear band's (the paper: "an order of magnitude larger"). The square [2.5, 3.7]^2 reaches
  +-0.6 sqrt(2) = +-0.85 across the diagonal; the line runs to +-1.2.
plant: ../plants/double_pendulum_paper.yaml
controller:
  linear: ../gains/paper_poles.yaml
  barriers: ../barriers/designed.yaml
integrator: {dt: 0.01, t_max: 300.0}
grid:
  axes:
    across: {min: -1.2, max: 1.2, n: 1201, along: {q1: 1.0, q2: -1.0}}
  fixed: {p1: 0.0, p2: 0.0}
classify: {capture_radius2: 1.0e-8, escape_radius: 10.0}
