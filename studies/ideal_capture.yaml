# SPEC §8's launch set on the ideal pole (the paper's scenario, SPEC §4): the pole at
# rest in its nominal pose, gamma = 0, the hoop's other coordinates uniform.
# gamma_dot_d = 4 pi r_p / l_h = 1.0472 rad/s: gamma_dot in [0.8, 1.2] gamma_dot_d.
name: ideal-capture
plant: ideal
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
