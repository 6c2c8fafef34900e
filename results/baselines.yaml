# Basin-size baselines for `hybridstab check`, the CI regression of basin sizes
# (tests/test_check.py runs `hybridstab check` on this file).
#
# Each entry: `config` (path relative to this file), `resolution` (every grid axis of the config
# gets n = resolution points, so a check takes seconds), `set` (further --set overrides, e.g. a
# shorter integrator.t_max), `n_points`, and `counts`, the expected number of grid points with
# each outcome. `config_sha256` and `hybridstab_version` record what produced the counts.
#
# Tolerance (`tolerance`, an entry may carry its own): a recomputed count c of an outcome with
# expected count e on N points passes when
#     |c - e| <= max(floor, sigmas * sqrt(N * p * (1 - p))),   p = e / N
# (binomial-style: `sigmas` standard deviations of a count of N Bernoulli(p) points, never
# tighter than `floor` points). `{kind: absolute, count: K}` allows |c - e| <= K instead.
#
# Written by `hybridstab check --update`. Never edit the counts by hand: when a change of the
# basin sizes is intended, rerun that command deliberately and review the diff.
format: hybridstab-baselines/1
tolerance: {kind: binomial, sigmas: 3.0, floor: 2}
baselines:
- config: ../configs/paper/double_pendulum_linear.yaml
  resolution: 21
  set: {}
  n_points: 441
  counts: {captured: 16, bounded: 0, escaped: 425, diverged: 0}
  config_sha256: f964d40177bf836b5e3a2211ef393448b7612f7d9e2600d6e46eb5137407544d
  hybridstab_version: 0.1.0
- config: ../configs/paper/double_pendulum_literal.yaml
  resolution: 21
  set: {}
  n_points: 441
  counts: {captured: 1, bounded: 0, escaped: 440, diverged: 0}
  config_sha256: cfd49e63f6bdf05dd82fef7a3fdc829e056a31d8211cc373310bdf3051c731c3
  hybridstab_version: 0.1.0
- config: ../configs/paper/normal_form.yaml
  resolution: 21
  set: {}
  n_points: 441
  counts: {captured: 0, bounded: 57, escaped: 384, diverged: 0}
  config_sha256: 1053ca6dec92028ea611d4d20f4e6ab57338caccc14cf464f2fd8c339cbaf255
  hybridstab_version: 0.1.0
- config: ../configs/paper/double_pendulum_hybrid.yaml
  resolution: 21
  set: {}
  n_points: 441
  counts: {captured: 441, bounded: 0, escaped: 0, diverged: 0}
  config_sha256: 369fa2dac85d1f9ea5be3a8ae888d93d3b839552eeb0fa27c434f7c4521d5a5f
  hybridstab_version: 0.1.0
