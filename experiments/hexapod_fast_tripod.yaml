# The fastest tripod 'make searches' found (studies/searches.py writes this file
# from out/searches/search_fast_tripod/best.yaml; see the README).
# Found by 'musclerun optimize search_fast_tripod.yaml' (CMA-ES, pycma 4.6.0):
# generation 11, candidate 6: the best of 540 evaluations (12 candidates x 3 seeds per
#   generation, 20 s each).
# Objective: maximize forward_speed_body_lengths_per_s (mean over seeds [0, 1, 2]) =
#   0.865256827267; constraints r_tri >= 0.95: every constraint met on every seed.
# seed 0: forward_speed_body_lengths_per_s = 0.862974569, r_tri = 0.9980172144
# seed 1: forward_speed_body_lengths_per_s = 0.8649765158, r_tri = 0.9981746445
# seed 2: forward_speed_body_lengths_per_s = 0.867819397, r_tri = 0.9977896807
# coupling.alpha = 0.399094972695 (bounds [0, 0.4])
# coupling.groups.ipsilateral.beta = 0.250190625579 (bounds [0, 0.45])
# coupling.groups.contralateral.beta = 0.395320403877 (bounds [0, 0.45])
# neuron.w_s = 1.10444191468 (bounds [0.4, 1.2])
# neuron.tau_b_s = 0.426788632293 (bounds [0.4, 1.5])
# muscle.K_s_N = 247.747369862 (bounds [80, 250])
name: hexapod_fast_tripod
description: CMA-ES for the fastest tripod (R_tri >= 0.95 on every seed).
model: ../models/hexapod.xml
duration_s: 30.0
timestep_s: 0.002
control_period_s: 0.01
seed: 0
body:
  torso: null
  muscles: null
  legs: null
  body_length_m: null
neuron:
  tau_x_s: 0.05
  tau_b_s: 0.426788632293
  a: 10.0
  w_s: 1.10444191468
  w_y: 0.03
  y_b: 0.5
  overrides: {}
muscle:
  K_s_N: 247.747369862
  gamma_N_s_per_m: critical
  F_max_N: 50.0
  overrides: {}
coupling:
  alpha: 0.399094972695
  circles: []
  legs:
  - L1
  - L2
  - L3
  - R1
  - R2
  - R3
  leg_circle:
  - up
  - back
  - down
  - fwd
  groups:
  - name: ipsilateral
    beta: 0.250190625579
    target: fwd
    source: back
    pairs:
    - - L1
      - L2
    - - L2
      - L3
    - - R1
      - R2
    - - R2
      - R3
    both_ways: true
  - name: contralateral
    beta: 0.395320403877
    target: up
    source: down
    pairs:
    - - L1
      - R1
    - - L2
      - R2
    - - L3
      - R3
    both_ways: true
  extra: []
initial_state:
  x:
  - 0.0
  - 1.0
  b:
  - 0.0
  - 1.0
log:
  enabled: true
  path: null
  rate_hz: 50.0
  flush_interval_s: 1.0
  scene_rate_hz: 50.0
environment:
  terrain:
    kind: flat
    amplitude_m: 0.005
    wavelength_m: 0.05
    slope_deg: 10.0
    step_height_m: 0.02
    step_length_m: 0.06
    pattern: checkerboard
    seed: null
  friction: null
  payload_kg: 0.0
  payload_offset_m:
  - 0.0
  - 0.0
  - 0.0
  pushes: []
  damage: []
  obstacles: []
