# The unforced double-well Duffing oscillator  x'' = -delta x' + x - x^3: stable spirals at
# x = +1 and x = -1, a saddle at the origin; with light damping their basins interleave as spirals.
model: equations
states: [x, v]
params: {delta: 0.15}
equations:
  x: v
  v: -delta*v + x - x**3
equilibrium: [1, 0]
