# Parameters of the whole hoop graph (SPEC section 6), for every node: each node loads this
# file first, then its package's config/default.yaml, then its command line
# (--params-file / -p). hoop-launch merges the same files with --config and its options.
# Defaults: the paper's scenario (SPEC section 4).
/**:
  ros__parameters:
    use_sim_time: true          # SPEC section 6: every node runs on sim time (/clock)
    mode: lockstep              # lockstep | realtime
    pole_dofs: xy_rxry          # SPEC section 1 (paper ii)
    control_period: 0.005       # s, T: 200 Hz
    vision_period: 0.02         # s, T_v: 50 Hz (a whole number of control periods)
    real_time_factor: 1.0       # realtime mode: sim time per wall time
    diagnostics_period: 1.0     # s (wall) between /diagnostics messages
    startup_timeout: 60.0       # s (wall) to wait for the expected subscribers
    executor: events            # rclpy executor: events (EventsExecutor) | single
