name: magnetic_pendulum_attractors_jl
description: >
  Attractors.jl's test "Magnetic pendulum: projected system" (test/mapping/attractor_mapping.jl):
  a damped pendulum bob over three magnets, x'' = -w^2 x - alpha x' - sum_i gamma (x - m_i) / D_i^3,
  D_i = sqrt(|x - m_i|^2 + d^2), magnets m_i = (cos(2 pi i / 3), sin(2 pi i / 3)), gamma = 1,
  d = 0.2, alpha = 0.2, w = 0.8; initial conditions (x, y) in [-2, 2]^2 at rest. Published
  fractions (1000 points of the 201 x 201 grid, seed 1234): 0.377 (magnet 1, at (-0.5, 0.866)),
  0.314 (magnet 2, at (-0.5, -0.866)), 0.309 (magnet 3, at (1, 0)): about a third each.
plant:
  model: equations
  name: magnetic_pendulum
  states: [x, y, vx, vy]
  params: {gamma: 1.0, d: 0.2, alpha: 0.2, w: 0.8}
  equations:
    x: vx
    y: vy
    vx: >-
      -w**2*x - alpha*vx
      - gamma*(x - cos(2*pi/3))/sqrt((x - cos(2*pi/3))**2 + (y - sin(2*pi/3))**2 + d**2)**3
      - gamma*(x - cos(4*pi/3))/sqrt((x - cos(4*pi/3))**2 + (y - sin(4*pi/3))**2 + d**2)**3
      - gamma*(x - 1)/sqrt((x - 1)**2 + y**2 + d**2)**3
    vy: >-
      -w**2*y - alpha*vy
      - gamma*(y - sin(2*pi/3))/sqrt((x - cos(2*pi/3))**2 + (y - sin(2*pi/3))**2 + d**2)**3
      - gamma*(y - sin(4*pi/3))/sqrt((x - cos(4*pi/3))**2 + (y - sin(4*pi/3))**2 + d**2)**3
      - gamma*y/sqrt((x - 1)**2 + y**2 + d**2)**3
  equilibrium: {solve: [0, 0, 0, 0]}   # the unstable centre; the attractors are found, not named
integrator: {dt: 0.005, t_max: 500.0}
sample:
  n: 2000
  seed: 1
  region:
    x: {min: -2.0, max: 2.0}
    y: {min: -2.0, max: 2.0}
  fixed: {vx: 0.0, vy: 0.0}
classify:
  escape_radius: .inf
  attractors:
    transient: 50.0                # 10 decay times 2/alpha
