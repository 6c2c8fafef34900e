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
classify: {capture_radius2: 1.0e-8, escape_radius: 10.0}
