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
  config_sha256: 96bf1993ac151b6608456bb27e7f23eb7d0646c001d7accc678f83184d689e8e
  hybridstab_version: 0.4.1
- config: ../configs/paper/double_pendulum_literal.yaml
  resolution: 21
  set: {}
  n_points: 441
  counts: {captured: 1, bounded: 0, escaped: 440, diverged: 0}
  config_sha256: 59a88e4144fe3d7216fe4687b6e8ecacc9cf597dc0f22376259592e0762ff6b5
  hybridstab_version: 0.4.1
- config: ../configs/paper/normal_form.yaml
  resolution: 21
  set: {}
  n_points: 441
  counts: {captured: 0, bounded: 57, escaped: 384, diverged: 0}
  config_sha256: 327156dcbded6b69b9cca3a25a9823911c56949997918d33fd0a507e8d00b8ec
  hybridstab_version: 0.4.1
- config: ../configs/paper/double_pendulum_hybrid.yaml
  resolution: 21
  set: {}
  n_points: 441
  counts: {captured: 441, bounded: 0, escaped: 0, diverged: 0}
  config_sha256: 32dbb23b8b7e1a5036bf044500925663bbbc9baaa235c7546657feab7f4e0a34
  hybridstab_version: 0.4.1
- config: ../configs/examples/unit_disk_sample.yaml
  resolution: 4096
  set: {sample.method: sobol}
  n_points: 4096
  counts: {captured: 2058, bounded: 0, escaped: 2038, diverged: 0}
  config_sha256: 2065e32e151a8b2af29f324b355bfb79e36880a7d9250a69424e4aae097b3c8e
  hybridstab_version: 0.4.1
- config: ../configs/examples/double_pendulum_hybrid_4d_sample.yaml
  resolution: 1024
  set: {sample.precision: null, sample.n_max: null}
  n_points: 1024
  counts: {captured: 1004, bounded: 0, escaped: 20, diverged: 0}
  config_sha256: c062dfbf7a23560cab3629ab8715deebb498031e5b0f9514f1061b38d7480e9e
  hybridstab_version: 0.4.1
- config: ../configs/examples/double_pendulum_synthesized_u5.yaml
  resolution: 256
  set: {}
  n_points: 256
  counts: {captured: 246, bounded: 0, escaped: 10, diverged: 0}
  config_sha256: d8b61c3cc9b1edcef1fdc52cc2611ef1623dc452a1ed2df97531df3f91b5418c
  hybridstab_version: 0.4.1
- config: ../configs/examples/cart_pole_synthesized_f12.yaml
  resolution: 256
  set: {}
  n_points: 256
  counts: {captured: 255, bounded: 1, escaped: 0, diverged: 0}
  config_sha256: 1711b3b8e3e266d2284bcef10c3db10c6fa89372b82ff0cd7c54c25de76768dc
  hybridstab_version: 0.4.1
