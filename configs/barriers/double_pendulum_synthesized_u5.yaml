# Barriers found by `hybridstab synthesize configs/paper/double_pendulum_hybrid.yaml --u-max 5
# --pairs 4 --budget 1500 --points 256 --search-linear` (docs/synthesis.md): four pairs on
# normal: auto (h = X2 - X1 in normal-form units), |alpha| = 0.512, 1.171, 1.032, 4.965 from the
# inside out, every pair's c/e = |control| / |level| (153, 114, 58, 136) far above the Table I
# bound 5.83, and no control beyond the actuator limit |alpha| <= 5.
normal: auto
levels: [-0.03642596698324311, -0.017847760424263587, -0.010231961106186818, -0.003348038510240914,
  0.003348038510240914, 0.010231961106186818, 0.017847760424263587, 0.03642596698324311]
controls: [4.9645458300584036, 1.0324390566857613, 1.1714422352506908, 0.5122566498191214,
  -0.5122566498191214, -1.1714422352506908, -1.0324390566857613, -4.9645458300584036]
initial_patch: nearest
