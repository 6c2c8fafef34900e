name: linear_band_width
description: >
  Claim C5 (width): the linear controller alone along the line through upright perpendicular to
  the diagonal q1 = q2 in the plane p = 0. The axis `across` is the signed Euclidean distance from
  upright in (q1, q2), so the captured interval's length is the band's width across the diagonal
  (the paper: about 0.07).
plant: ../plants/double_pendulum_paper.yaml
controller:
  linear: ../gains/paper_poles.yaml
integrator: {dt: 0.01, t_max: 200.0}
grid:
  axes:
    across: {min: -0.1, max: 0.1, n: 2001, along: {q1: 1.0, q2: -1.0}}
  fixed: {p1: 0.0, p2: 0.0}
classify: {capture_radius2: 1.0e-8, escape_radius: 10.0}
