name: lorenz84_attractors_jl
description: >
  Attractors.jl's test "Lorenz-84 system: interlaced close-by" (test/mapping/attractor_mapping.jl):
  x' = -y^2 - z^2 - a x + a F, y' = x y - y - b x z + G, z' = b x y + x z - z with F = 6.886,
  G = 1.347, a = 0.255, b = 4, initial conditions in [-3, 3]^3. Published fractions (1000 points,
  seed 1234): a fixed point 0.645, a periodic orbit 0.175, a chaotic attractor 0.18.
plant:
  model: equations
  name: lorenz84
  states: [x, y, z]
  params: {F: 6.886, G: 1.347, a: 0.255, b: 4.0}
  equations:
    x: -y**2 - z**2 - a*x + a*F
    y: x*y - y - b*x*z + G
    z: b*x*y + x*z - z
  equilibrium: {solve: [2, 1, 0]}
integrator: {dt: 0.005, t_max: 1000.0}
sample:
  n: 1000
  seed: 1
  region:
    x: {min: -3.0, max: 3.0}
    y: {min: -3.0, max: 3.0}
    z: {min: -3.0, max: 3.0}
classify:
  escape_radius: .inf
  attractors:
    transient: 200.0               # 50 decay times 1/a, the slowest rate
