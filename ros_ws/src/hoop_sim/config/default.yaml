# Parameters of the hoop_sim node (its graph-wide ones are in hoop_control's graph.yaml).
# The block is /** (not hoop_sim:) so that a command-line -p overrides it: rcl lets a
# node-named block of a params file win over -p, which applies to /**. Only the hoop_sim
# node loads this file.
/**:
  ros__parameters:
    physics: model              # model (rolling model) | mujoco (contact world)
    plant_dt: 0.005             # s, integration step (at most; at most control_period): hoop_core.plant.PLANT_DT
    plant_method: dopri5        # dopri5 (Dormand-Prince 5th order) | rk4: hoop_core.plant.PLANT_METHOD
    duration: 30.0              # s of sim time; 0 = until stopped
    command_timeout: 10.0       # s (wall), lockstep: wait for the command of a tick (realtime: the first)
    late_command: extrapolate   # realtime, a tick whose command is late: hold | extrapolate (hoop_core.late_command)
    initial_state: ""           # NAME=VALUE overrides of the paper's initial state (SPEC section 4)
    marker_period: 0.02         # s (sim) between /hoop/markers
    # Contact loss (the model's contact force pulls, or needs more friction than this):
    # record (default: the paper's transient pulls for 45 ms) | stop the run.
    on_contact_loss: record
    friction_coefficient: 1.0
    # Start-up handshake, before the first tick: the states reach hoop_control (which
    # subscribes only once its own outputs are matched) and the recorder, the hoop and
    # pole poses hoop_vision_emu and the recorder; /clock: hoop_sim, hoop_control, hoop_vision_emu
    # (their sim-time clocks) and the recorder.
    wait_for_subscribers: "/pole/joint_states:2 /hoop/contact_state_truth:2 /hoop/pose_truth:2 /pole/pose_truth:2 /hoop/markers:1 /clock:4"
    # plant: talos_arm (graph.yaml: plant, arm_scenario, grasp, pole_mass): the arm's joint
    # friction, the wrist F/T reading's noise; the wrench goes where the joint states go.
    joint_damping: 0.0          # N m s/rad, viscous friction of each arm joint
    joint_coulomb_friction: 0.0 # N m, Coulomb friction of each arm joint (smoothed)
    wrist_wrench_force_noise: 0.0   # N, standard deviation per force component
    wrist_wrench_moment_noise: 0.0  # N m, standard deviation per moment component
    wrist_wrench_seed: 0
    arm_wait_for_subscribers: "/pole/wrist_wrench:2"
