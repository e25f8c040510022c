# Regime map of the single joint (musclerun sweep): oscillation amplitude of the hinge over
# the sensory weight w_s and the self-coupling w_y, 11 x 11 = 121 runs of 8 s each.
# The isolated neuron's Hopf line is w_y = 4/a + tau_x/tau_b = 0.4 + 0.1 = 0.5: with
# w_s = 0 (no feedback from the body) the joint should start to oscillate only above it;
# with w_s > 0 the embodied oscillation appears below it (attractoring neurons + body).
#   musclerun sweep experiments/study_single_joint_regime.yaml -o out/study_single_joint_regime
#   musclerun plot-sweep out/study_single_joint_regime --x neuron.w_s --y neuron.w_y \
#       --metric joint_amplitude_deg.hinge
name: study_single_joint_regime
description: Single joint, (w_s, w_y) regime map of the oscillation amplitude vs the Hopf line.
model: ../models/single_joint.xml
duration_s: 8.0            # per run [s]; the analysis uses the last two thirds
timestep_s: 0.002          # physics step [s]
control_period_s: 0.002    # neuron update period [s]
seed: 0
neuron:
  tau_x_s: 0.05            # tau_x [s]
  tau_b_s: 0.5             # tau_b [s]
  a: 10.0                  # a, sigmoid gain
  w_s: 1.0                 # w_s, sensory weight (swept)
  w_y: 0.05                # w_y, self-coupling (swept; Hopf line at 0.5)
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
sweep:
  grid:
    neuron.w_s: {start: 0.0, stop: 1.0, num: 11}   # w_s = 0, 0.1, ..., 1
    neuron.w_y: {start: 0.0, stop: 1.0, num: 11}   # w_y = 0, 0.1, ..., 1
