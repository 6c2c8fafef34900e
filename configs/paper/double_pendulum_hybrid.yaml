name: double_pendulum_hybrid
description: >
  A hybrid controller designed by the paper's method that captures the square [2.5, 3.7]^2 of the
  plane p1 = p2 = 0: the paper's linear controller and 0.002 / 0.005 hand-over, and four barrier
  pairs on the switching normal computed from the linearization (configs/barriers/designed.yaml).
plant: ../plants/double_pendulum_paper.yaml
controller:
  linear: ../gains/paper_poles.yaml
  barriers: ../barriers/designed.yaml
integrator: {dt: 0.01, t_max: 300.0}
grid:
  axes:
    q1: {min: 2.5, max: 3.7, n: 41}
    q2: {min: 2.5, max: 3.7, n: 41}
  fixed: {p1: 0.0, p2: 0.0}
classify: {capture_radius2: 1.0e-8, escape_radius: 10.0}
