name: linear_band_length
description: >
  Claim C5 (length): the linear controller alone along the diagonal q1 = q2 through upright in the
  plane p = 0. The axis `along_diagonal` is the signed Euclidean distance from upright in (q1, q2)
  (the paper: the band is about 0.5 long).
plant: ../plants/double_pendulum_paper.yaml
controller:
  linear: ../gains/paper_poles.yaml
integrator: {dt: 0.01, t_max: 200.0}
grid:
  axes:
    along_diagonal: {min: -1.0, max: 1.0, n: 2001, along: {q1: 1.0, q2: 1.0}}
  fixed: {p1: 0.0, p2: 0.0}
classify: {capture_radius2: 1.0e-8, escape_radius: 10.0}
