name: double_pendulum_hybrid_noise
description: >
  Claim C10: the designed hybrid controller under additive noise on the angular accelerations
  (white noise of intensity sigma on p1 and p2, Euler-Maruyama). Exact capture is impossible under
  noise, so a trajectory counts as captured once it has stayed inside the linear patch (no exit
  through |x - upright|^2 = 0.005) for hold_time = 30 time units (about 12 time constants of the
  slowest closed-loop pole, -0.4); "fell" trajectories escape.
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
classify: {capture_radius2: 1.0e-8, escape_radius: 10.0, hold_time: 30.0}
noise: {sigma: {p1: 0.003, p2: 0.003}, seed: 1995}
