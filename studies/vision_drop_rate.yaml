# The camera study of docs/vision.md (formerly hoop-vision-sweep): the paper's start
# (SPEC §4) on the camera estimator; drop_rate drawn per trial, uniform over a range around its limit,
# the other camera settings at their defaults (0.5 px, 10 ms, no drops); each trial has
# its own camera seed (noise and drops). Judged by the hoop objectives of SPEC §7.5
# (criteria vision): the report's rate per bin of the level is the fraction of seeds meeting
# them, i.e. the distribution of the failure level over the seeds.
name: vision-drop_rate
plant: ideal
physics: model
estimator: camera
duration: 30.0
trials: 100
seed: 1
vary:
  drop_rate: {uniform: [0.3, 0.95]}
criteria: vision
