# A search inside the tool: from no inter-leg coupling (both betas 0, as in
# hexapod_no_interleg.yaml) to a tripod. CMA-ES varies the two inter-leg coupling weights
# and scores every candidate by its tripod coherence R_tri, the worst of two seeds. The
# tripod parameters of hexapod_tripod.yaml came from a random search of about 2,400 runs
# outside the tool; how many evaluations this search needs is measured by
# 'make searches' and written to the README ('Searching for parameters').
name: search_tripod
description: CMA-ES from no inter-leg coupling to a tripod gait (maximize R_tri).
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
    - name: ipsilateral      # the start: no inter-leg coupling
      beta: 0.0
      target: fwd
      source: back
      pairs: [[L1, L2], [L2, L3], [R1, R2], [R2, R3]]
    - name: contralateral
      beta: 0.0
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
    coupling.groups.ipsilateral.beta: [0.0, 0.5]
    coupling.groups.contralateral.beta: [0.0, 0.5]
  objective:
    maximize: r_tri
    over_seeds: min          # robust: the worse of the two seeds
  seeds: [0, 1]
  duration_s: 20.0
  method: {name: cmaes, population: 8, sigma0: 0.25, seed: 0}
  budget: {evaluations: 160}  # 10 generations x 8 candidates x 2 seeds
