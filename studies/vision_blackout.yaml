# Issue #18: the camera loop through one 1 s blackout starting at a time drawn uniformly
# in [1, 28] s (the spin-up, the steady state or the objectives' last 10 s). The paper's
# start (SPEC §4) on the camera estimator with the degraded reaction, the other camera
# settings at their defaults (0.5 px, 10 ms); each trial its own camera seed. Judged by
# the hoop objectives of SPEC §7.5 (criteria vision); target: at least 90 % of the seeds
# (docs/vision.md: what a blackout in the last 10 s costs the objectives).
name: vision-blackout
plant: ideal
physics: model
estimator: camera
duration: 30.0
trials: 100
seed: 18
fixed:
  blackout_duration: 1.0
vary:
  blackout_start: {uniform: [1.0, 28.0]}
criteria: vision
