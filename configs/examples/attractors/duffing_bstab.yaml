name: duffing_bstab
description: >
  bSTAB's case_duffing (Stender and Hoffmann, Nonlinear Dyn. 2022; after Thompson and Stewart,
  Nonlinear Dynamics and Chaos, fig. 1.9; the MATLAB case reproduced by pyBasin,
  case_studies/duffing_oscillator): the forced hardening Duffing oscillator
  x'' + delta x' + k3 x^3 = A cos t, delta = 0.08, k3 = 1, A = 0.2, initial conditions uniform on
  x in [-1, 1], x' in [-0.5, 1]. Published basin stability (N = 10000, t in [0, 1000], features
  from t in [900, 1000]): five periodic attractors y1 .. y5 with 0.2027, 0.495, 0.0288, 0.0257,
  0.2478. Attractors are detected on the stroboscopic section t = 2 pi k.
plant:
  model: equations
  name: forced_hardening_duffing
  states: [x, v]
  params: {delta: 0.08, k3: 1.0, A: 0.2}
  equations:
    x: v
    v: -delta*v - k3*x**3 + A*cos(t)
integrator: {dt: 0.02, t_max: 1000.0}
sample:
  n: 2000
  seed: 1
  region:
    x: {min: -1.0, max: 1.0}
    v: {min: -0.5, max: 1.0}
classify:
  period: 2*pi
  attractors:
    transient: 250.0               # 10 decay times 2/delta
    max_period: 62.83185307179586  # subharmonics up to period 10 T
