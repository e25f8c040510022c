# A quadruped (models/quadruped.xml: the hexapod's leg four times, on fore-aft sole feet)
# driven by 16 pull-only muscles, one neuron each, no neuron-to-neuron coupling. Every
# isolated neuron is below the Hopf line (attractoring); the rhythm exists only through
# the body, and force-mediated couplings lock the legs into a trot: the diagonal pairs
# {LF, RH} and {RF, LH} alternate. The neuron and muscle values and the coupling
# structure are the hexapod's (experiments/hexapod_tripod.yaml) unchanged; only the inter-leg
# pairs are the quadruped's: fore-hind on each side through the swing muscles, left-right
# through the lift muscles, as between the hexapod's neighbours. The body, not the
# parameters, had to be designed (the foot; see the model's header comment).
# Seeds 0-4 (30 s, last 20 s) and the foot's sole length: the README's blocks
# results:quadruped and results:quadruped-sole (make results). Measured while designing,
# not rerun by a make target: in a coupling map (20 s, seeds 0-1) the trot locks (PLV 1.00,
# 0.43-0.45 BL/s) for ipsilateral beta 0.33-0.5 with contralateral beta 0.25-0.5; with
# ipsilateral beta 0-0.2 it is mostly slower (0.2-0.25 BL/s), and without the
# contralateral beta no gait locks. Each of alpha, both betas, K_s, w_s and tau_b at -10%
# and +10% (seeds 0-2) still gives trot x3 (0.36-0.48 BL/s; every PLV >= 0.94 but one
# leg's 0.73 with ipsilateral beta +10%, seed 0).
# Controls: quadruped_no_interleg.yaml (betas 0), quadruped_no_feedback.yaml (w_s = 0).
#   musclerun simulate experiments/quadruped_trot.yaml -o out/quadruped_trot.mcap
#   musclerun analyze out/quadruped_trot.mcap
name: quadruped_trot
description: Emergent trot of a quadruped from force-mediated coupling (16 muscles).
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
      beta: 0.33             # beta (fwd muscles: self weight 1 - alpha - beta = 0.47)
      target: fwd
      source: back
      pairs: [[LF, LH], [RF, RH]]
    - name: contralateral    # left-right pairs, through the lift muscles
      beta: 0.25             # beta
      target: up
      source: down
      pairs: [[LF, RF], [LH, RH]]
initial_state:
  x: [0.0, 1.0]
  b: [0.0, 1.0]
log:
  rate_hz: 100.0
