# Parameters of the hoop_vision_emu node (its graph-wide ones are in hoop_control's graph.yaml).
# The block is /** (not hoop_vision_emu:) so that a command-line -p overrides it: rcl lets a
# node-named block of a params file win over -p, which applies to /**. Only the hoop_vision_emu
# node loads this file.
/**:
  ros__parameters:
    position_stddev: 0.001      # m, in the covariance (and the noise, if on)
    orientation_stddev: 0.01    # rad
    noise: false                # add Gaussian errors to the truth
    seed: 0                     # seed of the noise
    # Start-up handshake: subscribe to the truth only once the recorder gets the estimates.
    wait_for_subscribers: "/hoop/pose_estimate:1"
