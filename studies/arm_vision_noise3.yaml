# Issue #18 on TALOS's arm (scenario spin1.5_lh045, near-top grasp, 0.5 kg pole): 3 px pixel noise,
# the other camera settings at their defaults (0.5 px, 10 ms); each trial its own camera
# seed. The start: a launch at the centre of SPEC §8's launch set's height and spin (the
# arm at its nominal posture, joints at rest, z_o 0.3 m, psi = phi = 0, theta 0,
# gamma_dot = gamma_dot_d, psi_dot 0), the camera estimator handed that state
# (run_arm_closed_loop's hand-over: the hoop launched and watched before t = 0). Judged
# by SPEC §8's captured criteria; target: 95 % (noise, drops) / 90 % (bursts, blackout).
name: arm-vision-noise3
plant: talos_arm
physics: model
estimator: camera
duration: 30.0
trials: 100
seed: 18
fixed:
  gamma: 0.0
  z_o: 0.3
  psi: 0.0
  phi: 0.0
  theta: 0.0
  gamma_dot: 1.047198
  psi_dot: 0.0
  pixel_noise: 3.0

criteria: capture
