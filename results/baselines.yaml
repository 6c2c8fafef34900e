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
  config_sha256: 147f1ff05a5af494e9a4da2dee01d47465334b23b43397e68ec9cca099246f91
  hybridstab_version: 0.1.0
- config: ../configs/paper/double_pendulum_literal.yaml
  resolution: 21
  set: {}
  n_points: 441
  counts: {captured: 1, bounded: 0, escaped: 440, diverged: 0}
  config_sha256: 301568b37681870556f43f4f5ca0456179deac08022f048f4136815ae31bd09f
  hybridstab_version: 0.1.0
- config: ../configs/paper/normal_form.yaml
  resolution: 21
  set: {}
  n_points: 441
  counts: {captured: 0, bounded: 57, escaped: 384, diverged: 0}
  config_sha256: bea64677e70eb2cad307c5e209ea6ab949a53f0ad0631bdc243c8d859ccc47b2
  hybridstab_version: 0.1.0
- config: ../configs/paper/double_pendulum_hybrid.yaml
  resolution: 21
  set: {}
  n_points: 441
  counts: {captured: 441, bounded: 0, escaped: 0, diverged: 0}
  config_sha256: 369fa2dac85d1f9ea5be3a8ae888d93d3b839552eeb0fa27c434f7c4521d5a5f
  hybridstab_version: 0.1.0
