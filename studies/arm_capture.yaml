# SPEC §8's launch set on TALOS's arm (scenario spin1.5_lh045: l_h 0.45 m, gamma_dot_d
# = 1.5 * 4 pi r_p / l_h = 1.0472 rad/s, z_od 0.3 m; near-top grasp, 0.5 kg pole): the
# arm at its nominal posture, joints at rest (the pole at q_p = 0), gamma = 0.
name: arm-capture
plant: talos_arm
physics: model
estimator: truth_samples
duration: 30.0
trials: 500
seed: 1
fixed: {gamma: 0.0}
vary:
  z_o: {uniform: [0.22, 0.33]}
  psi: {uniform: [-0.04, 0.04]}
  phi: {uniform: [-0.04, 0.04]}
  theta: {uniform: [0.0, 6.283185307179586]}
  gamma_dot: {uniform: [0.837758, 1.256637]}
  psi_dot: {uniform: [-0.5, 0.5]}
criteria: capture
basin: [z_o, gamma_dot]
