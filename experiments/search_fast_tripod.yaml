# A search for the fastest tripod: CMA-ES varies the couplings, the sensory weight, the
# threshold time constant and the muscle stiffness from the tripod experiment's values,
# maximizing the forward speed (body lengths/s, mean over three seeds) while R_tri >= 0.95
# holds on every seed. Every isolated neuron stays attractoring (a candidate above the Hopf
# line fails). What it finds, against hexapod_tripod.yaml's 0.46 body lengths/s, is
# measured by 'make searches' and written to the README ('Searching for parameters').
name: search_fast_tripod
description: CMA-ES for the fastest tripod (R_tri >= 0.95 on every seed).
model: ../models/hexapod.xml
duration_s: 30.0
timestep_s: 0.002
control_period_s: 0.01
seed: 0
neuron:
  tau_x_s: 0.05
  tau_b_s: 0.85
  a: 10.0
  w_s: 0.71
  w_y: 0.03                # below the Hopf line 0.459: every neuron attractoring
  y_b: 0.5
muscle:
  K_s_N: 140.0
  gamma_N_s_per_m: critical
  F_max_N: 50.0
coupling:
  alpha: 0.2
  legs: [L1, L2, L3, R1, R2, R3]
  leg_circle: [up, back, down, fwd]
  groups:
    - name: ipsilateral      # the start: hexapod_tripod.yaml's values
      beta: 0.33
      target: fwd
      source: back
      pairs: [[L1, L2], [L2, L3], [R1, R2], [R2, R3]]
    - name: contralateral
      beta: 0.25
      target: up
      source: down
      pairs: [[L1, R1], [L2, R2], [L3, R3]]
initial_state:
  x: [0.0, 1.0]
  b: [0.0, 1.0]
log:
  rate_hz: 50.0            # enough for the gait metrics; smaller logs per evaluation
optimize:
  parameters:
    coupling.alpha: [0.0, 0.4]
    coupling.groups.ipsilateral.beta: [0.0, 0.45]   # alpha + 2 beta > 1 is not convex: fails
    coupling.groups.contralateral.beta: [0.0, 0.45]
    neuron.w_s: [0.4, 1.2]
    neuron.tau_b_s: [0.4, 1.5]
    muscle.K_s_N: [80.0, 250.0]
  objective:
    maximize: forward_speed_body_lengths_per_s
    constraints: {r_tri: ">= 0.95"}
    over_seeds: mean
  seeds: [0, 1, 2]
  duration_s: 20.0
  method: {name: cmaes, population: 12, sigma0: 0.2, seed: 0}
  budget: {evaluations: 540}  # 15 generations x 12 candidates x 3 seeds
