# Issue #18: the camera loop with 40 % of the frames lost independently. The paper's
# start (SPEC §4) on the camera estimator with the degraded reaction, the other camera
# settings at their defaults (0.5 px, 10 ms); each trial its own camera seed. Judged by
# the hoop objectives of SPEC §7.5 (criteria vision); target: at least 95 % of the seeds.
name: vision-drop40
plant: ideal
physics: model
estimator: camera
duration: 30.0
trials: 100
seed: 18
fixed:
  drop_rate: 0.4
criteria: vision
