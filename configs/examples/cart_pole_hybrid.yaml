name: cart_pole_hybrid
description: >
  Purpose: a hybrid controller for the cart-pole designed with the tool, compared with the linear
  controller alone (cart_pole_free_cart_linear.yaml) on the same region of initial pole angles and
  angular velocities, the cart at rest. `hybridstab design` on this config: one unstable mode
  (lambda1 = 4.64), so the normal form is X' = lambda1 (X - u) and a symmetric barrier pair
  h = +-e with forces -+c traps the strip |X| <= e exactly when c/e > 1; normal: auto is h = -X
  (k = 1). Here e = 0.05 and c = 40 N (c/e = 800): every state with |X| < 40 is driven into the
  strip, where the force chatters between +-40 N and the state slides to the target, and the
  linear law takes over inside |x - target|^2 < 0.01. Outside the linear patch |u| <= 40 N.
  At that limit the linear law merely saturated at 40 N, with no barriers, already captures 99.8%
  of the region (1024 Sobol points, seed 11, on an AMD EPYC (Zen 5); this design 84.6%), so 40 N
  shows no need for barriers. Under |F| <= 12 N the saturated linear law alone captures 85.0%
  ([83.2%, 86.7%]) and this design's 40 N pair does not fit; cart_pole_synthesized_f12.yaml is the
  design `hybridstab synthesize` finds there (99.6%, [98.9%, 100%]; docs/synthesis.md).
plant: ../plants/cart_pole_free_cart.yaml
controller:
  linear:
    poles: [-2.0, -2.5, -3.0]
    enter_radius2: 0.01
    exit_radius2: 0.02
  barriers:
    normal: auto
    levels: [-0.05, 0.05]
    controls: [40.0, -40.0]
  wrap_angles: true
integrator: {dt: 0.005, t_max: 150.0}
grid:
  axes:
    theta: {min: -1.5, max: 1.5, n: 61}
    omega: {min: -4.0, max: 4.0, n: 61}
  fixed: {v: 0.0}
classify: {capture_radius2: 1.0e-8, escape_radius: 50.0}
