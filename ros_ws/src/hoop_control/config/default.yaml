# Parameters of the hoop_control node (its graph-wide ones are in graph.yaml).
# The block is /** (not hoop_control:) so that a command-line -p overrides it: rcl lets a
# node-named block of a params file win over -p, which applies to /**. Only the hoop_control
# node loads this file.
/**:
  ros__parameters:
    estimator: camera           # camera (/hoop/pose_estimate + filter) | truth_samples (the true hoop state at the vision instants)
    controller: default         # default (working law, SPEC section 7) | paper (as printed)
    nullspace: true             # false: plain NPFL (u_q = 0)
    gamma_dot_d: 0.0            # rad/s; 0 = the paper's 4 pi r_p / l_h
    z_od: 0.3                   # m
    input_timeout: 10.0         # s (wall), lockstep: wait for a missing input of a tick
    capture: false              # true: the capture strategy (governor and contact guard, docs/capture.md)
    cold_start: false           # true: no hand-over to the camera estimator; the pole held until the estimate is good (hoop-launch sets it for a launch state on the arm)
    warmup_ticks: 40            # dry ticks on a spare copy of the tick before the first real one, discarded (hoop_control.warmup); 0: none
    hold_after: 0.2             # s: safe hold (pole still, hoop released) once, realtime, the pole state or the truth samples' estimate is stale this long (camera: the degraded reaction, 3 s)
    # Start-up handshake: subscribe to the states only once the commands reach hoop_sim
    # and the recorder, and the estimate the recorder.
    wait_for_subscribers: "/pole/effort_cmd:2 /hoop/contact_state:1"
    # plant: talos_arm: hoop_sim applies /arm/effort_cmd; /pole/effort_cmd is the record of u.
    arm_wait_for_subscribers: "/pole/effort_cmd:1 /arm/effort_cmd:2"
