"""hoop_control's warm-up (issue #16), ROS-free: dry ticks on a spare copy of the tick before
the first real one, discarded.

The controller's first ticks are its slowest: every code path's first run (the first QP
solves of the law and of the arm's shaping, the first Pinocchio calls, the camera
filter's first update and re-propagation, lazy imports, numpy's and scipy's first
allocations and caches). Measured ROS-free on the arm (`bench/warmup_ticks.py`): ticks
0-1 took 10-19 and 2-8 ms against about 1 ms from tick 2 on; a real-time arm run of the
graph once held 12 of its first 14 ticks and stopped within 0.8 s. hoop_sim starts its
wall clock with the controller's first command, so whatever is done before that command
is off the clock: the node runs `warm_up` on a spare `TickParts` (built as the real ones, from the
same settings and prior, with a model of its own) with the first tick's measured pole
(or arm joints) held, and synthetic hoop inputs consistent with its own estimate (the
camera's frames of the estimated hoop, through the vision emulator's sensor model; the
truth samples of it), then drops it. The real tick, its estimator, controller, arm and
model, is untouched: its commands are bit for bit those without the warm-up (the graph's
lockstep run equals the offline loop, `tests/ros`). What is module-level (imports,
caches, compiled code) is shared and warm afterwards: in the measurement above the real
first tick then took 0.6-4.8 ms.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np
from hoop_graph.msg_conv import joint_state

from hoop_control.arm_mode import ArmInputs
from hoop_core.control.tick import ControlTick
from hoop_core.estimation.estimators import CameraEstimator, TruthSamples
from hoop_core.model import HoopPoleModel
from hoop_core.vision.sensor import CameraConfig

WARMUP_TICKS = 40  # dry ticks: ten camera frames, each filter path run several times


@dataclass
class TickParts:
    """What one control tick of the node uses: the estimator, the tick (controller and
    model inside), the arm's inputs and shaping (plant talos_arm; None on the ideal pole)."""

    estimator: TruthSamples | CameraEstimator
    tick: ControlTick
    arm: ArmInputs | None


def warm_up(spare: TickParts, hoop: tuple[np.ndarray, np.ndarray], q: np.ndarray,
            v: np.ndarray, ticks_per_frame: int, ticks: int = WARMUP_TICKS) -> float:
    """Run `ticks` dry ticks on `spare` (the parts of a tick not used for the run) with the
    measured joints held at (q, v) (the pole coordinates, or the arm's joints with
    `spare.arm`) and a hoop input at every vision instant (every `ticks_per_frame` ticks)
    made from the spare's own estimate: the camera's frame of the estimated pose at the
    exposure (through the vision emulator's sensor), or the truth sample of it; before
    its first estimate from hoop = (q_c, nu_h), a nominal hoop state. Returns the wall
    time taken [s]. The spare's logs are silenced (its first-tick warnings are not the
    run's); a tick it cannot compute (a law out of its domain) ends the warm-up."""
    if ticks < 0:
        raise ValueError(f"warm-up ticks must be >= 0, got {ticks}")
    started = time.perf_counter()
    tick, estimator, arm = spare.tick, spare.estimator, spare.arm
    model: HoopPoleModel = tick.model
    T = tick.control_period
    sensor = (CameraConfig().sensor(model.params, 0)
              if isinstance(estimator, CameraEstimator) else None)
    scratch = None  # the command message, built as the node's (its type's first use)
    previous = logging.root.manager.disable
    logging.disable(logging.WARNING)
    try:
        for k in range(ticks):
            if arm is not None:
                arm.wrench(k, np.zeros(6))
                q_p, qp_dot = arm.joints(k, q, v)
            else:
                q_p, qp_dot = q, v
            estimator.pole(k, q_p)
            if sensor is None and k % ticks_per_frame == 0:  # the sample of tick k
                estimator.sample(k, *(hoop if estimator.estimate is None else
                                      (estimator.estimate.q_c, estimator.estimate.nu_h)))
            result = tick.step(k, q_p, qp_dot)
            if result.out is None:
                break
            if sensor is not None and k % ticks_per_frame == 0:  # exposed at k, due later
                q_c = hoop[0] if result.estimate is None else result.estimate.q_c
                frame = sensor.frame(*model.hoop_pose_world(np.concatenate([q_c, q_p])),
                                     *model.pole_pose_world(np.concatenate([q_c, q_p])),
                                     k * T)
                estimator.frame(k, (frame.R_wh, frame.o_h, frame.covariance) if frame.ok
                                else None)
            effort, names = result.out.u, model.pole_names
            if arm is not None:
                shaped = arm.torques(k, effort)
                tick.applied(shaped.u_applied)
                effort, names = shaped.tau, arm.joint_names
            scratch = joint_state(k * round(T * 1e9), names, effort=effort, out=scratch)
            if result.estimate is not None:
                model.qdot(result.q_est, result.nu_est)  # the published estimate's rates
    finally:
        logging.disable(previous)
    return time.perf_counter() - started

