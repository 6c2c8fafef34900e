name: double_pendulum_hybrid_4d_sample
description: >
  Basin stability of the paper's hybrid design (configs/paper/double_pendulum_hybrid.yaml: the
  paper's linear controller, 0.002 / 0.005 hand-over and the designed barriers) in four
  dimensions: both angles over [2.5, 3.7] and both momenta over [-0.5, 0.5], so the initial
  states leave the plane p1 = p2 = 0 of the paper's figures. Scrambled Sobol points in 8
  replicates; rounds double n until every 95% interval is at most 0.001 wide on each side.
plant: ../plants/double_pendulum_paper.yaml
controller:
  linear: ../gains/paper_poles.yaml
  barriers: ../barriers/designed.yaml
integrator: {dt: 0.01, t_max: 300.0}
classify: {capture_radius2: 1.0e-8, escape_radius: 10.0}
sample:
  n: 10000
  seed: 1
  method: sobol
  region:
    q1: {min: 2.5, max: 3.7}
    q2: {min: 2.5, max: 3.7}
    p1: {min: -0.5, max: 0.5}
    p2: {min: -0.5, max: 0.5}
  precision: 0.001
  n_max: 200000
