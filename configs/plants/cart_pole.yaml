# A single inverted pendulum on a cart (cart-pole), force u on the cart: cart mass M, a point mass m
# on a massless rod of length l, gravity g, viscous friction b on the cart. theta is measured from
# the upright position (theta = 0 up), x is the cart position. From the Lagrangian,
#   x''     = (u - b v + m sin(theta) (l omega^2 - g cos(theta))) / (M + m sin(theta)^2)
#   theta'' = (g sin(theta) - cos(theta) x'') / l
model: equations
states: [x, theta, v, omega]
angles: [theta]
control: u
params: {M: 1.0, m: 0.1, l: 0.5, g: 9.81, b: 0.1}
units: {x: m, theta: rad, v: m/s, omega: rad/s}
equations:
  x: v
  theta: omega
  v: (u - b*v + m*sin(theta)*(l*omega**2 - g*cos(theta))) / (M + m*sin(theta)**2)
  omega: (g*sin(theta) - cos(theta)*(u - b*v + m*sin(theta)*(l*omega**2 - g*cos(theta))) / (M + m*sin(theta)**2)) / l
equilibrium: [0, 0, 0, 0]
