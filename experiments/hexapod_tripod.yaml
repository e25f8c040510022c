# The paper's headline experiment: a hexapod driven by 24 pull-only muscles, one neuron
# each, no neuron-to-neuron coupling. Every isolated neuron is below the Hopf line
# (attractoring); the rhythm exists only through the body, and force-mediated couplings
# (mixing of activities into muscle targets) lock the legs into a tripod gait.
# The parameters come from a random search of about 2,400 runs. What they give on seeds
# 0-9, and with each of alpha, the betas, K_s, w_s and tau_b at +-10%, is measured by
# 'make results' and tabled in the README (tests/test_readme_claims.py keeps it true).
name: hexapod_tripod
description: Emergent tripod gait from force-mediated coupling (paper Fig. 2).
model: ../models/hexapod.xml
duration_s: 30.0
timestep_s: 0.002
control_period_s: 0.01      # neuron update period [s]: a 100 Hz controller, 5 physics steps
seed: 0
neuron:
  tau_x_s: 0.05            # tau_x [s]
  tau_b_s: 0.85            # tau_b [s]
  a: 10.0                  # a
  w_s: 0.71                # w_s (sensory weight; see the README's +-10% table)
  w_y: 0.03                # w_y (Hopf line 4/a + tau_x/tau_b = 0.459: attractoring)
  y_b: 0.5                 # y_b
muscle:
  K_s_N: 140.0             # K_s [N]
  gamma_N_s_per_m: critical  # gamma = 2 sqrt(m_eff K_s / (s_max - s_min)), the paper's choice
  F_max_N: 50.0
coupling:
  alpha: 0.2               # alpha: intra-leg circular coupling
  legs: [L1, L2, L3, R1, R2, R3]
  leg_circle: [up, back, down, fwd]   # foot goes up, forward, down, back: walks forward
  groups:
    - name: ipsilateral      # neighbours on one side, through the swing muscles
      beta: 0.33             # beta (middle-leg fwd muscle: alpha + 2 beta = 0.86 <= 1)
      target: fwd
      source: back
      pairs: [[L1, L2], [L2, L3], [R1, R2], [R2, R3]]
    - name: contralateral    # left-right pairs, through the lift muscles
      beta: 0.25             # beta
      target: up
      source: down
      pairs: [[L1, R1], [L2, R2], [L3, R3]]
initial_state:
  x: [0.0, 1.0]
  b: [0.0, 1.0]
log:
  rate_hz: 100.0
