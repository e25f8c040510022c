# Coupling map of the hexapod (musclerun sweep): tripod order R_tri over the ipsilateral
# beta (swing muscles, coupling.groups.ipsilateral.beta) and the contralateral beta (lift
# muscles, coupling.groups.contralateral.beta), 5 x 5 = 25 runs of 15 s each. Groups are
# addressed by name, so reordering them cannot change what is swept. The coupling structure
# and every other value are those of hexapod_tripod.yaml (as tuned by its random search);
# the grid contains its point (0.33, 0.25). The middle legs' fwd muscles mix two ipsilateral
# neighbours, so their self weight is 1 - alpha - 2 beta_ipsi: beta_ipsi <= 0.4 keeps
# every row convex.
#   musclerun sweep experiments/study_hexapod_coupling.yaml -o out/study_hexapod_coupling
#   musclerun plot-sweep out/study_hexapod_coupling --x coupling.groups.ipsilateral.beta \
#       --y coupling.groups.contralateral.beta --metric r_tri
name: study_hexapod_coupling
description: Hexapod, R_tri over the ipsilateral and contralateral coupling weights beta.
model: ../models/hexapod.xml
duration_s: 15.0
timestep_s: 0.002
control_period_s: 0.01 
seed: 0
neuron:
  tau_x_s: 0.05            # tau_x [s]
  tau_b_s: 0.85            # tau_b [s]
  a: 10.0                  # a
  w_s: 0.71                # w_s
  w_y: 0.03                # w_y (Hopf line 4/a + tau_x/tau_b = 0.459: attractoring)
  y_b: 0.5                 # y_b
muscle:
  K_s_N: 140.0             # K_s [N]
  gamma_N_s_per_m: critical  # gamma = 2 sqrt(m_eff K_s / (s_max - s_min))
  F_max_N: 50.0
coupling:
  alpha: 0.2               # alpha: intra-leg circular coupling
  legs: [L1, L2, L3, R1, R2, R3]
  leg_circle: [up, back, down, fwd]   # foot goes up, forward, down, back: walks forward
  groups:
    - name: ipsilateral      # neighbours on one side, through the swing muscles
      beta: 0.33             # beta (swept)
      target: fwd
      source: back
      pairs: [[L1, L2], [L2, L3], [R1, R2], [R2, R3]]
    - name: contralateral    # left-right pairs, through the lift muscles
      beta: 0.25             # beta (swept)
      target: up
      source: down
      pairs: [[L1, R1], [L2, R2], [L3, R3]]
initial_state:
  x: [0.0, 1.0]
  b: [0.0, 1.0]
log:
  rate_hz: 100.0
sweep:
  grid:
    coupling.groups.ipsilateral.beta: [0.0, 0.1, 0.2, 0.33, 0.4]    # tuned: 0.33
    coupling.groups.contralateral.beta: [0.0, 0.1, 0.25, 0.3, 0.4]  # tuned: 0.25
