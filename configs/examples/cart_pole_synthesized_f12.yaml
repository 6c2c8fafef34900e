name: cart_pole_synthesized_f12
description: >
  The region of cart_pole_hybrid.yaml (theta in [-1.5, 1.5] rad, omega in [-4, 4] rad/s, the cart
  at rest) under the force limit |F| <= 12 N: the example's linear law (poles -2, -2.5, -3,
  saturated at 12 N) with the hand-over radii and barriers `hybridstab synthesize` found
  (configs/barriers/cart_pole_synthesized_f12.yaml; docs/synthesis.md). The linear patch is
  entered below |x - target|^2 = 15.2 and left above 54.7, so the saturated linear law acts on
  most of the region and the barriers (|F| <= 2.73 N) only on the states beyond. Measured on an
  AMD EPYC (Zen 5), this sample (1024 Sobol points, seed 11, fresh to the search) is 99.6%
  captured (95% interval [98.9%, 100%]; verify at dt/2 changed 4 of 1000). On the same points
  the linear law saturated at 12 N alone captures 85.0% ([83.2%, 86.7%]; its verify at dt/2
  changed 43 of 1000) and unbounded 74.4% ([73.6%, 75.3%]); the hand design of
  cart_pole_hybrid.yaml needs 40 N (84.6% there) and does not fit this limit.
plant: ../plants/cart_pole_free_cart.yaml
controller:
  linear:
    poles: [-2.0, -2.5, -3.0]
    enter_radius2: 15.196490468936442
    exit_radius2: 54.673621667437125
  barriers: ../barriers/cart_pole_synthesized_f12.yaml
  wrap_angles: true
  u_max: 12.0
integrator: {dt: 0.005, t_max: 150.0}
classify: {capture_radius2: 1.0e-8, escape_radius: 50.0}
sample:
  n: 1024
  seed: 11
  method: sobol
  region:
    theta: {min: -1.5, max: 1.5}
    omega: {min: -4.0, max: 4.0}
  fixed: {v: 0.0}
