# The paper's linear controller (§IV): poles {-0.4, -0.5, -0.6, -0.7} give
# gamma = (-3.395, 2.416, -1.1, 1.2595) acting on (-sin q1, -sin q2, p1, p2).
# Switch to it when |x - upright|^2 < 0.002, away from it when > 0.005 (used only with barriers).
poles: [-0.4, -0.5, -0.6, -0.7]
features: sine
enter_radius2: 0.002
exit_radius2: 0.005
