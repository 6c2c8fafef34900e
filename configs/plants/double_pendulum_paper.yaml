# The paper's double pendulum on a zero-mass cart (§IV): l1 = 1/2, l2 = 3/4, m1 = 2, m2 = 1 (mu = 3).
model: double_pendulum_cart
params: {l1: 0.5, l2: 0.75, m1: 2.0, m2: 1.0}
