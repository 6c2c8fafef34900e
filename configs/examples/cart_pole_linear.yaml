name: cart_pole_linear
description: >
  Purpose: how far from upright a linear state feedback (poles placed by the tool from the
  equations' analytic linearization) still brings the cart-pole home, over initial pole angle and
  angular velocity with the cart at rest at the origin.
plant: ../plants/cart_pole.yaml
controller:
  linear:
    poles: [-2.0, -2.5, -3.0, -3.5]
  wrap_angles: true
integrator: {dt: 0.005, t_max: 30.0}
grid:
  axes:
    theta: {min: -1.5, max: 1.5, n: 61}
    omega: {min: -4.0, max: 4.0, n: 61}
  fixed: {x: 0.0, v: 0.0}
classify:
  capture_radius2: 1.0e-8
  escape_radius: 50.0
  bounds: {x: [-20.0, 20.0]}
