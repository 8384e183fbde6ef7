# The camera study of docs/vision.md (formerly hoop-vision-sweep): the paper's start
# (SPEC §4) on the camera estimator; pixel_noise drawn per trial, uniform over a range around its limit,
# the other camera settings at their defaults (0.5 px, 10 ms, no drops); each trial has
# its own camera seed (noise and drops). Judged by the hoop objectives of SPEC §7.5
# (criteria vision): the report's rate per bin of the level is the fraction of seeds meeting
# them, i.e. the distribution of the failure level over the seeds.
name: vision-pixel_noise
plant: ideal
physics: model
estimator: camera
duration: 30.0
trials: 100
seed: 1
vary:
  pixel_noise: {uniform: [1.0, 9.0]}
criteria: vision
