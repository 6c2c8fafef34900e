# Basin-size baselines for `hybridstab check`, the CI regression of basin sizes
# (tests/test_check.py runs `hybridstab check` on this file).
#
# Each entry: `config` (path relative to this file), `resolution` (every grid axis of the config
# gets n = resolution points, so a check takes seconds), `set` (further --set overrides, e.g. a
# shorter integrator.t_max), `n_points`, and `counts`, the expected number of grid points with
# each outcome. `config_sha256` and `hybridstab_version` record what produced the counts.
#
# Tolerance (`tolerance`, an entry may carry its own). The default is `{kind: exact}`: a grid
# survey is deterministic (fixed-step RK4 without fast-math, every point independent of threads,
# tiles and cluster; noise streams seeded by point index), so on one platform its counts come out
# the same every time, and any change, even one boundary point or a one-point basin vanishing, is
# a change of behaviour that a person should look at (and accept with --update). Opt-ins:
# `{kind: absolute, count: K}` allows |c - e| <= K; `{kind: binomial, sigmas: S, floor: F}`
# allows a count c of an outcome with expected count e on N points
#     |c - e| <= max(floor, sigmas * sqrt(N * p * (1 - p))),   p = e / N
# (S standard deviations of a count of N Bernoulli(p) points, never tighter than F points), for a
# file checked across platforms whose libm or CPU may move a few boundary points. A sampled config
# (sample:) is checked with `n = resolution` points; unless its entry says otherwise, a count
# passes when |c - e| <= N * (the half-width of the recomputed fraction's confidence interval)
# (`{kind: interval}`).
#
# Written by `hybridstab check --update`. Never edit the counts by hand: when a change of the
# basin sizes is intended, rerun that command deliberately and review the diff.
format: hybridstab-baselines/1
tolerance: {kind: exact}
baselines:
- config: ../configs/paper/double_pendulum_linear.yaml
  resolution: 21
  set: {}
  n_points: 441
  counts: {captured: 16, bounded: 0, escaped: 425, diverged: 0}
  config_sha256: 3cb51c83878220c43b812a88d26e68fd020bfbe023a935afcf5556453eacbae4
  hybridstab_version: 0.2.0
- config: ../configs/paper/double_pendulum_literal.yaml
  resolution: 21
  set: {}
  n_points: 441
  counts: {captured: 1, bounded: 0, escaped: 440, diverged: 0}
  config_sha256: 06249ee1fc52e41580173c2eed99079f2edaa37b4ffc553e026db26b4c879d46
  hybridstab_version: 0.2.0
- config: ../configs/paper/normal_form.yaml
  resolution: 21
  set: {}
  n_points: 441
  counts: {captured: 0, bounded: 57, escaped: 384, diverged: 0}
  config_sha256: 1ecf30d425da2d7e287122fbb45b740701f13eb6b8b0c2bbe11804b9c13ee1a7
  hybridstab_version: 0.2.0
- config: ../configs/paper/double_pendulum_hybrid.yaml
  resolution: 21
  set: {}
  n_points: 441
  counts: {captured: 441, bounded: 0, escaped: 0, diverged: 0}
  config_sha256: f50ac3ba83d82bc9a8290f9eca8681b6327825625a67036e05545a3434fdd789
  hybridstab_version: 0.2.0
- config: ../configs/examples/unit_disk_sample.yaml
  resolution: 4096
  set: {sample.method: sobol}
  n_points: 4096
  counts: {captured: 2058, bounded: 0, escaped: 2038, diverged: 0}
  config_sha256: 20fd32433e392913297d56df0cffd1a89ea7b12b194f7bf4aeb78b52df1b3217
  hybridstab_version: 0.2.0
- config: ../configs/examples/double_pendulum_hybrid_4d_sample.yaml
  resolution: 1024
  set: {sample.precision: null, sample.n_max: null}
  n_points: 1024
  counts: {captured: 1004, bounded: 0, escaped: 20, diverged: 0}
  config_sha256: 5b488d0318e6cce276b89d4e04743bf892180e5d207e6667ccaa4373128899a1
  hybridstab_version: 0.2.0
