name: unit_disk_sample
description: >
  A flow whose basin is known exactly, for checking the sampled estimates: x' = -x (1 - x^2 - y^2),
  y' = -y (1 - x^2 - y^2) sends every state inside the unit circle to the origin and every state
  outside it to infinity, and the circle itself is a circle of equilibria that fixed-step RK4 keeps
  exactly (the field vanishes on it and every ray is invariant). The captured fraction of the
  square [-1.25, 1.25]^2 is therefore pi / 6.25 = 0.50265... (tests/test_sampling.py and
  benchmarks/basin_stability.py compare with it).
plant:
  model: equations
  name: radial
  states: [x, y]
  equations:
    x: -x*(1 - x**2 - y**2)
    y: -y*(1 - x**2 - y**2)
  equilibrium: [0, 0]
integrator: {dt: 0.05, t_max: 40.0}
classify: {capture_radius2: 1.0e-6, escape_radius: 5.0}
sample:
  n: 1024
  seed: 1
  method: uniform
  region: {x: {min: -1.25, max: 1.25}, y: {min: -1.25, max: 1.25}}
