# The camera study of docs/vision.md (formerly hoop-vision-sweep): the paper's start
# (SPEC §4) on the camera estimator, pixel_noise drawn per trial from its levels (the others at
# the camera's defaults: 0.5 px, 10 ms, no drops), each trial with its own camera seed;
# judged by the hoop objectives of SPEC §7.5 (criteria vision). The report's rate per
# level is the fraction of seeds meeting the objectives there.
name: vision-pixel_noise
plant: ideal
physics: model
estimator: camera
duration: 30.0
trials: 100
seed: 1
vary:
  pixel_noise: {choice: [0.5, 1.0, 2.0, 4.0, 8.0]}
criteria: vision
