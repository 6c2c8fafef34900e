name: thomas_attractors_jl
description: >
  Attractors.jl's test "Thomas cyclical: Poincare map" (test/mapping/attractor_mapping.jl):
  Thomas' cyclically symmetric system x' = sin y - b x, y' = sin z - b y, z' = sin x - b z with
  b = 0.1665, initial conditions (x, y) in [-6, 6]^2 on the plane z = 0. Published fractions
  (1000 points, seed 1234): three limit cycles with 0.454, 0.28, 0.266.
plant:
  model: equations
  name: thomas_cyclical
  states: [x, y, z]
  params: {b: 0.1665}
  equations:
    x: sin(y) - b*x
    y: sin(z) - b*y
    z: sin(x) - b*z
  equilibrium: [0, 0, 0]
integrator: {dt: 0.02, t_max: 2000.0}
sample:
  n: 1000
  seed: 1
  region:
    x: {min: -6.0, max: 6.0}
    y: {min: -6.0, max: 6.0}
  fixed: {z: 0.0}
classify:
  escape_radius: .inf
  attractors:
    transient: 500.0               # 80 decay times 1/b
    max_period: 250.0
