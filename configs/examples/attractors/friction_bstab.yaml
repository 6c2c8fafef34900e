name: friction_bstab
description: >
  bSTAB's case_friction (Stender and Hoffmann, Nonlinear Dyn. 2022; the MATLAB ode_friction.m
  reproduced by pyBasin, case_studies/friction): a mass on a spring on a belt moving at v_d, with
  a Stribeck friction law and stick (vel = v_d) and slip phases; v_d = 1.5, xi = 0.05,
  mu_s/mu_d = 2, mu_d = 0.5, mu_v = 0, v0 = 0.5, the sign of the friction smoothed by
  tanh(50 .), stick when |vel - v_d| <= 1e-4 and the spring and damper force stays below the
  static friction. Initial conditions uniform on disp in [-2, 2], vel in [0, 2]. Published basin
  stability (N = 5000, t in [0, 500]): fixed point FP 0.304, stick-slip limit cycle LC 0.696.
plant:
  model: equations
  name: friction_oscillator
  states: [disp, vel]
  params: {v_d: 1.5, xi: 0.05, musd: 2.0, mud: 0.5, muv: 0.0, v0: 0.5}
  equations:
    disp: where(abs(vel - v_d) > 1e-4 or abs(disp + 2*xi*vel) > mud*musd, vel, v_d)
    vel: >-
      where(abs(vel - v_d) > 1e-4,
            -disp - 2*xi*vel - tanh(50*(vel - v_d))*(mud + mud*(musd - 1)*exp(-abs(vel - v_d)/v0)
                                                    + muv*abs(vel - v_d)/v0),
            where(abs(disp + 2*xi*vel) > mud*musd,
                  -disp - 2*xi*vel + mud*musd*tanh(50*(mud + mud*(musd - 1)*exp(-abs(vel - v_d)/v0)
                                                      + muv*abs(vel - v_d)/v0)),
                  -(vel - v_d)))
  equilibrium: [0.5248935341839319, 0]    # mud (1 + (musd - 1) exp(-v_d / v0)): the mass at rest, slipping
integrator: {dt: 0.005, t_max: 500.0}
sample:
  n: 2000
  seed: 1
  region:
    disp: {min: -2.0, max: 2.0}
    vel: {min: 0.0, max: 2.0}
classify:
  escape_radius: .inf
  attractors:
    transient: 100.0               # 10 decay times 1/xi of the spring and damper
