# The cart-pole of cart_pole.yaml with the cart's position left out of the state: x appears nowhere
# in the equations, so (theta, v, omega) is a closed system. Without x the upright equilibrium is
# hyperbolic (one unstable mode, the pole falling; two stable ones: the pole's other mode and the
# cart's friction), and a constant force u has an equilibrium (the pole upright, the cart rolling at
# v = u / b), which the paper's design from the linearization needs. A controller of this plant
# brings the pole upright and the cart to rest, wherever on the track that happens.
model: equations
states: [theta, v, omega]
angles: [theta]
control: u
params: {M: 1.0, m: 0.1, l: 0.5, g: 9.81, b: 0.1}
units: {theta: rad, v: m/s, omega: rad/s}
equations:
  theta: omega
  v: (u - b*v + m*sin(theta)*(l*omega**2 - g*cos(theta))) / (M + m*sin(theta)**2)
  omega: (g*sin(theta) - cos(theta)*(u - b*v + m*sin(theta)*(l*omega**2 - g*cos(theta))) / (M + m*sin(theta)**2)) / l
equilibrium: [0, 0, 0]
