# A damped pendulum driven by a constant torque:  theta'' = -alpha theta' + T - K sin(theta) + u.
# For T < K it has the fixed point theta = asin(T/K); for small damping (alpha < ~pi T / 4) it also
# has a running orbit (the pendulum keeps turning), so the two compete for initial conditions.
model: equations
states: [theta, omega]
angles: [theta]
control: u
params: {alpha: 0.1, T: 0.5, K: 1.0}
units: {theta: rad, omega: rad/s}
equations:
  theta: omega
  omega: -alpha*omega + T - K*sin(theta) + u
equilibrium: [asin(T/K), 0]
