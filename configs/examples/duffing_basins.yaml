name: duffing_basins
description: >
  Purpose: the two-well basin map of the unforced Duffing oscillator x'' = -delta x' + x - x^3,
  two targets (the wells at x = +1 and x = -1), the classic interleaved spiral basins.
plant: ../plants/duffing.yaml
integrator: {dt: 0.01, t_max: 200.0}
grid:
  axes:
    x: {min: -2.0, max: 2.0, n: 129}
    v: {min: -2.0, max: 2.0, n: 129}
classify:
  capture_radius2: 1.0e-4
  escape_radius: 100.0
  targets: {right: [1, 0], left: [-1, 0]}
