# One hinge, two antagonistic pull-only muscles, one neuron each, no coupling between them.
# Every isolated neuron is below the Hopf line w_y = 4/a + tau_x/tau_b = 0.5 (attractoring):
# the oscillation exists only through the body (sensory feedback w_s).
name: single_joint
description: Antagonistic pair on one hinge; anti-phase emerges without cross-control.
model: ../models/single_joint.xml
duration_s: 20.0
timestep_s: 0.002          # physics step [s]
control_period_s: 0.002    # neuron update period [s]
seed: 0
neuron:
  tau_x_s: 0.05            # tau_x [s]
  tau_b_s: 0.5             # tau_b [s]
  a: 10.0                  # a, sigmoid gain
  w_s: 1.0                 # w_s, sensory weight
  w_y: 0.05                # w_y, self-coupling (Hopf line at 0.5)
  y_b: 0.5                 # y_b
muscle:
  K_s_N: 100.0             # K_s [N]
  gamma_N_s_per_m: critical  # gamma: critical damping, computed from the model
  F_max_N: 50.0
coupling:
  alpha: 0.0               # no cross-control
initial_state:
  x: [0.0, 1.0]            # uniform from the seed
  b: [0.0, 1.0]
log:
  rate_hz: 100.0
