name: normal_form
description: >
  The planar normal form of §II, x_i' = lambda_i (x_i - c), lambda1 = 2, lambda2 = 1, with one
  barrier pair h = x2 - x1 = -+e, e = 1, and c = +-7 (above the Table I bound 5.828 for
  lambda = 2). Without a linear patch every trajectory in the trapping region tends to the
  barriers' limit cycle (Theorem 2.2), so the expected outcome is "bounded", and "escaped" outside.
plant:
  model: normal_form
  params: {lambda1: 2.0, lambda2: 1.0}
controller:
  barriers:
    normal: [-1.0, 1.0]
    levels: [-1.0, 1.0]
    controls: [7.0, -7.0]
integrator: {dt: 0.005, t_max: 40.0}
grid:
  axes:
    x1: {min: -9.0, max: 9.0, n: 81}
    x2: {min: -9.0, max: 9.0, n: 81}
classify: {escape_radius: 50.0}
