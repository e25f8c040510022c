# Robustness ladder (payload) of the tripod of hexapod_tripod.yaml (every controller and
# coupling value as there; logs at 50 Hz). Payload: extra mass fixed at the torso's centre (the robot weighs 1.0 kg).
# 20 seeds per level; 'make robustness' runs every ladder and writes the README's
# robustness table and figures (studies/robustness.py).
name: study_robustness_payload
description: Robustness ladder (payload) of the self-organized tripod, 20 seeds per level.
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
  rate_hz: 50.0            # enough for the gait metrics (R_tri within 0.002 of 100 Hz)
environment:
  payload_kg: 0.0
sweep:
  grid:
    environment.payload_kg: [0.0, 0.25, 0.5, 0.75, 1.0]
  seeds: 20
