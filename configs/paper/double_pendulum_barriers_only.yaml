name: double_pendulum_barriers_only
description: >
  Claim C8: the designed barriers (configs/barriers/designed.yaml) without the linear controller.
  The paper: "If the linear controller is not used, then the asymptotic state is the limit cycle
  described in the first section" - expected outcome: bounded everywhere, never captured.
plant: ../plants/double_pendulum_paper.yaml
controller:
  barriers: ../barriers/designed.yaml
integrator: {dt: 0.01, t_max: 300.0}
grid:
  axes:
    q1: {min: 2.5, max: 3.7, n: 41}
    q2: {min: 2.5, max: 3.7, n: 41}
  fixed: {p1: 0.0, p2: 0.0}
classify:
  capture_radius2: 1.0e-8
  escape_radius: 10.0
  # Find the attractors with no point given: the limit cycle is expected to be the only one. The
  # hybrid cycle repeats only up to the automaton's switching delay (a switch happens at the first
  # RK4 step past a level, an O(dt) jitter of about 1e-3 in the state here), and a return is looked
  # for only after the trajectory went 10 tolerances away, below the cycle's size (its p1 spans
  # about 0.17): a tolerance of 0.003 lies between the two.
  attractors: {tolerance: 0.003}
