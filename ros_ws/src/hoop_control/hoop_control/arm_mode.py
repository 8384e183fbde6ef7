"""hoop_control's arm mode (plant talos_arm), ROS-free: the arm's inputs by control tick
around `hoop_core.arm.arm_mode.ArmModeController`.

Per tick k the node hands over the measured joints of /pole/joint_states (`joints`: the
pole state for the hoop controller comes back, by forward kinematics) and the wrist F/T
reading of /pole/wrist_wrench (`wrench`); once the hoop controller has its u, `torques`
gives the joint torques for /arm/effort_cmd (the inertia shaping with that tick's
joints and wrench). Lockstep waits for both inputs of a tick (`ready`); realtime uses the
latest wrench stamped at or before the tick (an older one is counted: `stale_wrenches`).
"""

from __future__ import annotations

import numpy as np

from hoop_core.arm.arm_mode import ArmModeController
from hoop_core.arm.inertia_shaping import ShapingOutput


class ArmInputs:
    """The arm mode's per-tick inputs and torques (module docstring)."""

    def __init__(self, controller: ArmModeController) -> None:
        self.controller = controller
        self.joint_names = controller.arm.joint_names
        self._joints: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._wrenches: dict[int, np.ndarray] = {}
        self.stale_wrenches = 0

    def joints(self, k: int, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Keep tick k's joints (q [rad], v [rad/s]); returns the pole's (q_p, qp_dot) on
        the xy_rxry coordinates (`ArmModeController.pole_state`)."""
        pole = self.controller.pole_state(q, v)
        self._joints[k] = (q, v)
        return pole.q_p, pole.qp_dot

    def wrench(self, k: int, wrench: np.ndarray) -> None:
        """Keep tick k's F/T reading [N, N m] (about the pole's centre of mass, world axes)."""
        self._wrenches[k] = wrench

    def ready(self, k: int) -> bool:
        """Tick k's F/T reading is in (lockstep)."""
        return k in self._wrenches

    def torques(self, k: int, u: np.ndarray) -> ShapingOutput:
        """The shaping torques of tick k for the hoop controller's u (4); forgets the
        inputs up to k. KeyError without tick k's joints or any reading up to k;
        LinAlgError at a singular task Jacobian."""
        q, v = self._joints.pop(k)
        if k in self._wrenches:
            wrench = self._wrenches[k]
        else:
            wrench = self._wrenches[max(j for j in self._wrenches if j < k)]
            self.stale_wrenches += 1
        self._joints = {j: x for j, x in self._joints.items() if j > k}
        self._wrenches = {j: w for j, w in self._wrenches.items() if j >= k}
        return self.controller.torques(q, v, u, wrench)

    def has_reading(self, k: int) -> bool:
        """A reading stamped at or before tick k is in (realtime)."""
        return any(j <= k for j in self._wrenches)
