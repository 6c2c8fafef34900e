# The forced double-well Duffing oscillator  x'' = -delta x' + x - x^3 + gamma cos(w t)
# (time appears in the equations: the lanes kernel gives every trajectory its own time).
model: equations
states: [x, v]
params: {delta: 0.25, gamma: 0.1, w: 1.0}
equations:
  x: v
  v: -delta*v + x - x**3 + gamma*cos(w*t)
equilibrium: [1, 0]
