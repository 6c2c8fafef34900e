name: pendulum_bstab
description: >
  bSTAB's case_pendulum (Stender and Hoffmann, bSTAB: an open-source software for computing the
  basin stability of multi-stable dynamical systems, Nonlinear Dyn. 2022; the MATLAB case
  reproduced by pyBasin, case_studies/pendulum): the damped pendulum driven by a constant torque,
  theta'' = -alpha theta' + T - K sin(theta), alpha = 0.1, T = 0.5, K = 1, initial conditions
  uniform on theta in [-pi + asin(T/K), pi + asin(T/K)], omega in [-10, 10]. Published basin
  stability (N = 10000, t in [0, 1000]): fixed point FP 0.152, running limit cycle LC 0.848.
  The limit cycle turns over the top (theta grows without bound); the attractor finder compares
  angles on the circle, so it is a periodic orbit of the pendulum on the cylinder.
plant: ../../plants/damped_pendulum.yaml
integrator: {dt: 0.01, t_max: 1000.0}
sample:
  n: 2000
  seed: 1
  region:
    theta: {min: -2.6179938779914944, max: 3.665191429188092}   # -pi + pi/6 .. pi + pi/6
    omega: {min: -10.0, max: 10.0}
classify:
  escape_radius: .inf              # the running orbit is bounded on the cylinder, not an escape
  attractors:
    transient: 200.0               # 20 damping times 1/alpha
    max_period: 100.0
