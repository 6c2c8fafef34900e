name: bistable_continuation
description: >
  Purpose: a family whose attractors are known in closed form, for `hybridstab continue`:
  x' = x - x^3 + c, y' = -y has fixed points at the roots of x^3 - x - c, two stable ones (the
  outer roots) for |c| < 2 / (3 sqrt 3) = 0.3849 and one beyond, where the left one meets the
  middle root in a saddle-node and vanishes. The basin of the left one is x < the middle root.
  Continue it with --vary plant.params.c=0:0.6:13.
plant:
  model: equations
  name: bistable
  states: [x, y]
  params: {c: 0.0}
  equations:
    x: x - x**3 + c
    y: -y
  equilibrium: {solve: [1, 0]}
integrator: {dt: 0.05, t_max: 40.0}
grid:
  axes:
    x: {min: -2.0, max: 2.0, n: 40}
    y: {min: -1.0, max: 1.0, n: 5}
classify:
  escape_radius: 100.0
  capture_radius2: 1.0e-16
  attractors: auto
