# The paper's double pendulum on a zero-mass cart (§IV) written as equations: the same field as the
# built-in plant double_pendulum_cart (q = angles from the downward vertical, p = angular
# velocities, control alpha = the fulcrum's horizontal acceleration, g = 1), with
# mu = 1 + m1/m2 and D = mu - cos(q1 - q2)^2 written out.
model: equations
states: [q1, q2, p1, p2]
angles: [q1, q2]
control: alpha
params: {l1: 0.5, l2: 0.75, m1: 2.0, m2: 1.0}
units: {q1: rad, q2: rad, p1: rad/s, p2: rad/s}
equations:
  q1: p1
  q2: p2
  p1: (sin(q2)*cos(q1 - q2) - (1 + m1/m2)*sin(q1) - (l2*p2**2 + l1*p1**2*cos(q1 - q2))*sin(q1 - q2) + alpha*(cos(q2)*cos(q1 - q2) - (1 + m1/m2)*cos(q1))) / (l1*((1 + m1/m2) - cos(q1 - q2)**2))
  p2: ((1 + m1/m2)*(sin(q1)*cos(q1 - q2) - sin(q2)) + ((1 + m1/m2)*l1*p1**2 + l2*p2**2*cos(q1 - q2))*sin(q1 - q2) + alpha*(1 + m1/m2)*(cos(q1)*cos(q1 - q2) - cos(q2))) / (l2*((1 + m1/m2) - cos(q1 - q2)**2))
equilibrium: [pi, pi, 0, 0]
