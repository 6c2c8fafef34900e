name: double_pendulum_barriers_only_attractors
description: >
  The paper's claim C8 (configs/paper/double_pendulum_barriers_only.yaml) with the attractors
  looked for: the designed barriers without the linear controller. The paper: "If the linear
  controller is not used, then the asymptotic state is the limit cycle described in the first
  section" - expected: one periodic orbit, reached by 100% of the points. The initial conditions
  are drawn from the square of that grid, q1, q2 in [2.5, 3.7] at rest.
plant: ../../plants/double_pendulum_paper.yaml
controller:
  barriers: ../../barriers/designed.yaml
integrator: {dt: 0.01, t_max: 300.0}
sample:
  n: 1000
  seed: 1
  region:
    q1: {min: 2.5, max: 3.7}
    q2: {min: 2.5, max: 3.7}
  fixed: {p1: 0.0, p2: 0.0}
classify:
  capture_radius2: 1.0e-8
  escape_radius: 10.0
  # the tolerance of configs/paper/double_pendulum_barriers_only.yaml (see there): the hybrid cycle
  # repeats only up to the automaton's switching delay, about 1e-3 in the state
  attractors: {tolerance: 0.003}
