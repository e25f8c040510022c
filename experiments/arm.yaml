# A body without legs: a planar two-joint arm, four pull-only muscles (two antagonistic
# pairs), one neuron each, every isolated neuron below the Hopf line (attractoring). The
# model file has no actuators: the body section names the muscle tendons. A circular
# coupling alpha (each muscle's target mixes the next neuron of the circle) sets the
# shoulder and the elbow apart in phase: the hand traces a loop.
name: arm
description: Two-joint arm without legs; embodied oscillation, circular coupling alpha.
model: ../models/arm.xml
duration_s: 20.0
timestep_s: 0.002          # physics step [s]
control_period_s: 0.002    # neuron update period [s]
seed: 0
body:
  muscles: [shoulder_flexor, shoulder_extensor, elbow_flexor, elbow_extensor]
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
  alpha: 0.15              # alpha: circular coupling between the two joints' muscles
  circles:
    - [shoulder_flexor, elbow_flexor, shoulder_extensor, elbow_extensor]
initial_state:
  x: [0.0, 1.0]            # uniform from the seed
  b: [0.0, 1.0]
log:
  rate_hz: 100.0
