# One hexapod leg on a fixed stand: lift (up/down) and swing (fwd/back) hinges, four
# pull-only muscles with one neuron each. Intra-leg circular coupling alpha mixes each
# muscle's target with the next neuron in the circle, which locks lift and swing about a
# quarter cycle apart: the foot traces a loop. Reversing the circle reverses the loop.
name: single_leg
description: One leg, four muscles, intra-leg circular coupling alpha.
model: ../models/single_leg.xml
duration_s: 20.0
timestep_s: 0.002
control_period_s: 0.002
seed: 0
neuron:
  tau_x_s: 0.05            # tau_x [s]
  tau_b_s: 0.5             # tau_b [s]
  a: 10.0                  # a
  w_s: 1.0                 # w_s
  w_y: 0.05                # w_y (Hopf line 0.5: attractoring)
  y_b: 0.5                 # y_b
muscle:
  K_s_N: 100.0             # K_s [N]
  gamma_N_s_per_m: critical
  F_max_N: 50.0
coupling:
  alpha: 0.15              # alpha: intra-leg weight
  legs: [leg]
  leg_circle: [up, back, down, fwd]   # each muscle mixes the next neuron's activity; this
                                      # order makes the foot go up, forward, down, back
initial_state:
  x: [0.0, 1.0]
  b: [0.0, 1.0]
log:
  rate_hz: 100.0
