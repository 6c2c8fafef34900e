name: double_pendulum_literal
description: >
  The paper's hybrid controller with its literal barrier numbers (§IV): six levels of h at
  -0.5 ... 0.5, alpha = 5, 3, 1, -1, -3, -5, hand-over to the linear controller at
  |x - upright|^2 = 0.002 (on) / 0.005 (off). The paper claims the whole square is captured.
plant: ../plants/double_pendulum_paper.yaml
controller:
  linear: ../gains/paper_poles.yaml
  barriers: ../barriers/paper_literal.yaml
integrator: {dt: 0.01, t_max: 300.0}
grid:
  axes:
    q1: {min: 2.5, max: 3.7, n: 41}
    q2: {min: 2.5, max: 3.7, n: 41}
  fixed: {p1: 0.0, p2: 0.0}
classify: {capture_radius2: 1.0e-8, escape_radius: 10.0}
