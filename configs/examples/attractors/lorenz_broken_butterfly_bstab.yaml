name: lorenz_broken_butterfly_bstab
description: >
  bSTAB's case_lorenz (Stender and Hoffmann, Nonlinear Dyn. 2022; the 'broken butterfly' of Li
  and Sprott, Int. J. Bifurc. Chaos 24, 1450131 (2014); the MATLAB case reproduced by pyBasin,
  case_studies/lorenz): x' = sigma (y - x), y' = r x - x z - y, z' = x y - b z with sigma = 0.12,
  r = 0, b = -0.6, initial conditions uniform on x in [-10, 10], y in [-20, 20], z = 0. A
  trajectory is unbounded when a coordinate leaves [-200, 200] (bSTAB's lorenzStopFcn).
  Published basin stability (N = 20000, t in [0, 1000]): two mirror-image chaotic attractors
  0.0894 and 0.0875, unbounded 0.823.
plant:
  model: equations
  name: lorenz
  states: [x, y, z]
  params: {sigma: 0.12, r: 0.0, b: -0.6}
  equations:
    x: sigma*(y - x)
    y: r*x - x*z - y
    z: x*y - b*z
  equilibrium: [0, 0, 0]
integrator: {dt: 0.01, t_max: 1000.0}
sample:
  n: 1000
  seed: 1
  region:
    x: {min: -10.0, max: 10.0}
    y: {min: -20.0, max: 20.0}
  fixed: {z: 0.0}
classify:
  escape_radius: .inf
  bounds: {x: [-200, 200], y: [-200, 200], z: [-200, 200]}
  attractors:
    transient: 500.0               # 60 times 1/sigma, the slowest rate
