# SPEC §8's launch set on TALOS's arm on the camera from a cold start (issue #14's camera
# target, >= 90 %; issue #18): the draws of studies/arm_capture.yaml (the same seed and
# distributions, so trial i is the same launch state as there, where the truth samples
# are handed over), the camera at its defaults (0.5 px, 10 ms), its estimator handed
# nothing: the pole held at its start pose until the estimate is good
# (`hoop_core.control.cold_start`), then the law with the arm's capture strategy.
# trials: sized to what one run at --jobs 1 can do (about 15 s of wall time per trial).
name: arm-capture-camera
plant: talos_arm
physics: model
estimator: camera
cold_start: true
duration: 30.0
trials: 100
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
