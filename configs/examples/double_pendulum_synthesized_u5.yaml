name: double_pendulum_synthesized_u5
description: >
  The paper's square [2.5, 3.7]^2 at p1 = p2 = 0 under the paper's actuator limit |alpha| <= 5
  (the paper's largest control): the linear law, the barriers and the hand-over radii
  `hybridstab synthesize --search-linear` found (configs/barriers/double_pendulum_synthesized_u5.yaml;
  docs/synthesis.md). The linear law is LQR with Q = diag(1.19, 5.89, 27.6, 0.321), R = 1, on
  the paper's sine features, saturated at 5 (it saturates beyond |x - target| = 0.136, inside the
  patch); the patch is entered below |x - target|^2 = 0.277 and left above 0.617. Measured on an
  AMD EPYC (Zen 5), this sample (4096 Sobol points, seed 7, fresh to the search) is 97.61%
  captured (95% interval [97.46%, 97.75%]; verify at dt/2 changed 8 of 1000, and 24 of all 4096),
  the 2.39% missed escaping from within 0.32 (in each angle) of the corners (2.5, 3.7) and
  (3.7, 2.5). On the same points the paper's printed design captures 0.049% and the hand-tuned
  configs/paper/double_pendulum_hybrid.yaml 100%, with |alpha| up to 11.24.
plant: ../plants/double_pendulum_paper.yaml
controller:
  linear:
    lqr:
      Q: [1.191912725009279, 5.8884363558226545, 27.56519004707363, 0.32058261478451394]
      R: 1.0
    features: sine
    enter_radius2: 0.27718502579331844
    exit_radius2: 0.6172405859169384
  barriers: ../barriers/double_pendulum_synthesized_u5.yaml
  u_max: 5.0
integrator: {dt: 0.01, t_max: 300.0}
classify: {capture_radius2: 1.0e-8, escape_radius: 10.0}
sample:
  n: 4096
  seed: 7
  method: sobol
  region:
    q1: {min: 2.5, max: 3.7}
    q2: {min: 2.5, max: 3.7}
  fixed: {p1: 0.0, p2: 0.0}
