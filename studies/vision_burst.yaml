# Issue #18: the camera loop through occlusion bursts (Gilbert-Elliott, mean 250 ms,
# 20 % of the time, hoop_core.vision.occlusion). The paper's start (SPEC §4) on the
# camera estimator with the degraded reaction, the other camera settings at their
# defaults (0.5 px, 10 ms); each trial its own camera seed (noise and bursts). Judged by
# the hoop objectives of SPEC §7.5 (criteria vision); target: at least 90 % of the seeds.
name: vision-burst
plant: ideal
physics: model
estimator: camera
duration: 30.0
trials: 100
seed: 18
fixed:
  burst_mean: 0.25
  burst_fraction: 0.2
criteria: vision
