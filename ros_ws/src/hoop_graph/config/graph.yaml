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
    vision_latency: 0.01        # s, exposure -> /hoop/pose_estimate (the camera estimator waits for it)
    real_time_factor: 1.0       # realtime mode: sim time per wall time
    diagnostics_period: 1.0     # s (wall) between /diagnostics messages
    startup_timeout: 60.0       # s (wall) to wait for the expected subscribers
    executor: events            # rclpy executor: events (EventsExecutor) | single
    idle_gc: false              # true: garbage collection between callbacks only (hoop_graph.idle_gc); halves the lockstep rate
    allowed_publishers: ""      # node names allowed to publish our inputs from outside the graph
    # The plant (SPEC sections 5-6); its arm parameters apply with plant: talos_arm, whose
    # scenario also fixes control_period (hoop-launch --plant talos_arm sets it).
    plant: ideal                # ideal | talos_arm
    arm_scenario: spin1.5_lh045 # hoop_core.arm.feasibility.ARM_SCENARIOS (docs/arm.md)
    grasp: near_top             # lower_end | com | near_top
    pole_mass: 0.5              # kg, the real pole (Table I's 10 kg is the apparent one)
    arm_wait_for_subscribers: "" # per node (its default.yaml): handshake entries in arm mode
