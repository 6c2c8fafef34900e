name: damped_pendulum_basins
description: >
  Purpose: the basin of the damped, torque-driven pendulum's fixed point theta = asin(T/K) (no
  controller: the classical basin of an attractor). Points that do not settle there run over the
  top forever (the running orbit) and leave the angle bounds: escaped.
plant: ../plants/damped_pendulum.yaml
controller: {wrap_angles: true}     # capture at theta* + 2 pi k counts: the pendulum may turn first
integrator: {dt: 0.01, t_max: 300.0}
grid:
  axes:
    theta: {min: -3.141592653589793, max: 3.141592653589793, n: 101}
    omega: {min: -3.0, max: 3.0, n: 101}
classify:
  capture_radius2: 1.0e-6
  escape_radius: 1.0e6
  bounds: {theta: [-40.0, 40.0]}
