# Robustness study: experiments/quadruped_trot.yaml with the inter-leg couplings switched
# off (both betas 0; intra-leg alpha kept): do the legs still step, and does the body
# alone lock them into a trot?
name: quadruped_no_interleg
description: Robustness study - the quadruped trot experiment without inter-leg couplings (beta = 0).
model: ../models/quadruped.xml
duration_s: 30.0
timestep_s: 0.002
control_period_s: 0.01      # neuron update period [s]: a 100 Hz controller, 5 physics steps
seed: 0
neuron:
  tau_x_s: 0.05            # tau_x [s]
  tau_b_s: 0.85            # tau_b [s]
  a: 10.0                  # a
  w_s: 0.71                # w_s (sensory weight)
  w_y: 0.03                # w_y (Hopf line 4/a + tau_x/tau_b = 0.459: attractoring)
  y_b: 0.5                 # y_b
muscle:
  K_s_N: 140.0             # K_s [N]
  gamma_N_s_per_m: critical  # gamma = 2 sqrt(m_eff K_s / (s_max - s_min)), the paper's choice
  F_max_N: 50.0
coupling:
  alpha: 0.2               # alpha: intra-leg circular coupling
  legs: [LF, RF, LH, RH]
  leg_circle: [up, back, down, fwd]   # foot goes up, forward, down, back: walks forward
  groups:
    - name: ipsilateral      # fore and hind leg of one side, through the swing muscles
      beta: 0.0              # beta (quadruped_trot.yaml: 0.33)
      target: fwd
      source: back
      pairs: [[LF, LH], [RF, RH]]
    - name: contralateral    # left-right pairs, through the lift muscles
      beta: 0.0              # beta (quadruped_trot.yaml: 0.25)
      target: up
      source: down
      pairs: [[LF, RF], [LH, RH]]
initial_state:
  x: [0.0, 1.0]
  b: [0.0, 1.0]
log:
  rate_hz: 100.0
