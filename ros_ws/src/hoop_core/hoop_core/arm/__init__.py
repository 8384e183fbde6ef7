"""The humanoid arm that holds the pole (SPEC §5): TALOS's left arm, ROS-free.

- `talos`: the 7-joint arm with the pole rigidly in the gripper (Pinocchio), its limits,
  forward and inverse kinematics to the pole frame, and the map from the arm state to the
  hoop model's pole coordinates.
- `inertia_shaping`: joint torques that make the pole respond to the commanded u and the
  measured hoop wrench as the apparent body of Table I would.
- `qp_shaping`: the same under the joint limits, one small QP per tick (ProxQP): effort,
  velocity over the period, viability of the position limits, both on the acceleration
  the last period's measured error predicts, and a disturbance observer on that error;
  what was applied is reported (u_applied) and every active bound counted.
- `feasibility`: the arm scenarios (their controller: the working law with the arm's
  capture strategy, `ARM_CAPTURE`), inverse kinematics and inverse dynamics of the arm
  along the ideal plant's steady wobble.
- `plant`: the coupled arm + pole + hoop model (`ArmCarrier` for `HoopPoleModel`), the
  torque-driven arm plant (`ArmTorquePlant`, hoop_sim's) and the arm plant of the
  offline loop (`ArmPlant`, the inertia shaping driving an `ArmTorquePlant`).
- `closed_loop`: the paper's controller on the arm plant (`run_arm_closed_loop`).
- `arm_mode`: what the graph's nodes share (`ArmSetup`) and hoop_control's arm part
  (`ArmModeController`: pole state by forward kinematics, shaping torques, events).
- `figures`: the arm's joint figure of a run.
"""
