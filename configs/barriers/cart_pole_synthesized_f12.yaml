# Barriers found by `hybridstab synthesize configs/examples/cart_pole_hybrid.yaml --u-max 12 --pairs 3
# --budget 150 --points 256` (docs/synthesis.md): three pairs on normal: auto (h = -X, the one
# unstable mode's normal-form coordinate), |u| = 0.976, 1.660, 2.727 N from the inside out with
# c/e = 22.5, 21.6, 14.5 (the bound for one unstable mode is 1), every force within |F| <= 12 N.
normal: auto
levels: [-0.18853662298196663, -0.07672029359750043, -0.043347765782444786, 0.043347765782444786,
  0.07672029359750043, 0.18853662298196663]
controls: [2.7271593426641187, 1.6599388049498705, 0.9763145504026043, -0.9763145504026043,
  -1.6599388049498705, -2.7271593426641187]
initial_patch: nearest
