# Issue #18 on TALOS's arm (scenario spin1.5_lh045, near-top grasp, 0.5 kg pole): 40 % of the frames lost independently,
# the other camera settings at their defaults (0.5 px, 10 ms); each trial its own camera
# seed. The start: one launch of SPEC §8's launch set (the arm at its nominal posture,
# joints at rest), the one the capture study (bench/results/arm_capture_v2, truth
# samples) captured in 1.6 s, near the set's centre; the camera estimator handed that
# state (run_arm_closed_loop's hand-over: the hoop launched and watched before t = 0).
# (The set's centre itself, z_o 0.3, theta 0, psi = phi = psi_dot = 0, gamma_dot_d, is
# not captured on the truth samples: 25 mm and 0.08 rad off over the last 5 s.) Judged
# by SPEC §8's captured criteria; target: 95 % (noise, drops) / 90 % (bursts, blackout).
name: arm-vision-drop40
plant: talos_arm
physics: model
estimator: camera
duration: 30.0
trials: 100
seed: 18
fixed:
  gamma: 0.0
  z_o: 0.30329
  psi: -0.00954
  phi: -0.02384
  theta: 5.17266
  gamma_dot: 1.0856
  psi_dot: -0.10582
  drop_rate: 0.4

criteria: capture
