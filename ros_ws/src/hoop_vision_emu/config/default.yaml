# Parameters of the hoop_vision_emu node (its graph-wide ones, vision_period and
# vision_latency, are in hoop_control's graph.yaml).
# The block is /** (not hoop_vision_emu:) so that a command-line -p overrides it: rcl lets a
# node-named block of a params file win over -p, which applies to /**. Only the hoop_vision_emu
# node loads this file.
/**:
  ros__parameters:
    pixel_noise: 0.5            # px, Gaussian, per image axis
    drop_rate: 0.0              # probability that a frame is lost ("no estimate" published)
    burst_mean: 0.25            # s, mean occlusion burst (Gilbert-Elliott), when burst_fraction > 0
    burst_fraction: 0.0         # fraction of the time occluded by bursts (0: none)
    blackout_start: 0.0         # s, a single outage from there ...
    blackout_duration: 0.0      # s, ... this long (0: none)
    seed: 0                     # seed of the pixel noise, the drops and the occlusions
    fiducials: 16               # points on the ring, plus one distinct marker
    marker_offset: -0.03        # m, the marker out of the ring plane (along z_h)
    camera_width: 1280          # px
    camera_height: 960          # px
    camera_hfov: 60.0           # deg, horizontal field of view
    camera_x: 0.0               # m, optical centre in the world: 1.5 m from the pole axis,
    camera_y: 1.5               #    0.35 m above the target hoop height
    camera_z: 0.65
    camera_target_x: 0.0        # m, the point it looks at: the pole axis at z_od
    camera_target_y: 0.0
    camera_target_z: 0.3
    # Start-up handshake: subscribe to the truth only once the recorder and hoop_control
    # get the estimates.
    wait_for_subscribers: "/hoop/pose_estimate:2"
