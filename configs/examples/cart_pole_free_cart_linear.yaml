name: cart_pole_free_cart_linear
description: >
  Purpose: the linear controller of cart_pole_hybrid.yaml alone (poles -2, -2.5, -3 placed from the
  analytic linearization, acting everywhere, force unbounded) on the same region, for comparison.
plant: ../plants/cart_pole_free_cart.yaml
controller:
  linear:
    poles: [-2.0, -2.5, -3.0]
  wrap_angles: true
integrator: {dt: 0.005, t_max: 150.0}
grid:
  axes:
    theta: {min: -1.5, max: 1.5, n: 61}
    omega: {min: -4.0, max: 4.0, n: 61}
  fixed: {v: 0.0}
classify: {capture_radius2: 1.0e-8, escape_radius: 50.0}
