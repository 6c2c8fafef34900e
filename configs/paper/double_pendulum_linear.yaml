name: double_pendulum_linear
description: >
  The paper's linear controller alone (§IV, poles -0.4 ... -0.7, sine features) on the square
  [2.5, 3.7]^2 of the plane p1 = p2 = 0. The paper reports its basin there as a thin band along
  the diagonal q1 = q2, about 0.5 long and 0.07 wide.
plant: ../plants/double_pendulum_paper.yaml
controller:
  linear: ../gains/paper_poles.yaml
integrator: {dt: 0.01, t_max: 200.0}
grid:
  axes:
    q1: {min: 2.5, max: 3.7, n: 41}
    q2: {min: 2.5, max: 3.7, n: 41}
  fixed: {p1: 0.0, p2: 0.0}
classify: {capture_radius2: 1.0e-8, escape_radius: 10.0}
