# Parameters of the hoop_sim node (its graph-wide ones are in hoop_control's graph.yaml).
# The block is /** (not hoop_sim:) so that a command-line -p overrides it: rcl lets a
# node-named block of a params file win over -p, which applies to /**. Only the hoop_sim
# node loads this file.
/**:
  ros__parameters:
    plant: ideal                # ideal | talos_arm (later issue)
    physics: model              # model (rolling model, RK4) | mujoco (contact world)
    plant_dt: 0.001             # s, RK4 step (at most control_period)
    duration: 30.0              # s of sim time; 0 = until stopped
    command_timeout: 10.0       # s (wall), lockstep: wait for the command of a tick
    initial_state: ""           # NAME=VALUE overrides of the paper's initial state (SPEC section 4)
    marker_period: 0.02         # s (sim) between /hoop/markers
    # Start-up handshake, before the first tick: the states reach hoop_control (which
    # subscribes only once its own outputs are matched) and the recorder, the pose
    # hoop_vision_emu and the recorder; /clock: hoop_sim, hoop_control, hoop_vision_emu
    # (their sim-time clocks) and the recorder.
    wait_for_subscribers: "/pole/joint_states:2 /hoop/contact_state_truth:2 /hoop/pose_truth:2 /hoop/markers:1 /clock:4"
