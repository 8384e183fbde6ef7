# Issue #18: the camera loop under 3 px of pixel noise. The paper's start (SPEC §4) on the
# camera estimator with the degraded reaction, the other camera settings at their
# defaults (10 ms, no drops); each trial its own camera seed. Judged by the hoop
# objectives of SPEC §7.5 (criteria vision); target: at least 95 % of the seeds.
name: vision-noise3
plant: ideal
physics: model
estimator: camera
duration: 30.0
trials: 100
seed: 18
fixed:
  pixel_noise: 3.0
criteria: vision
