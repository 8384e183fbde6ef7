"""The camera estimation chain replayed along a recorded run: the vision sensor's frames
(emulated camera, PnP) at the vision rate -> the camera estimator (inverse kinematics,
the delayed-measurement filter) at every control tick, as in the closed loop and the ROS
graph (the same `CameraPoseSensor` and `CameraHoopEstimator`), but open loop.

The run is a hoop_core Trajectory with the commanded hoop acceleration `v_p` in its extra
series (as run_closed_loop records it) and its inputs u; frames are exposed at every
`ticks_per_frame`-th tick and fused once exposure + latency is reached.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hoop_core.estimation.camera_estimator import FILTER_CONFIG, CameraHoopEstimator
from hoop_core.estimation.hoop_filter import HoopFilter, HoopFilterConfig
from hoop_core.estimation.inverse_kinematics import ANGLE_INDICES, wrap_angle
from hoop_core.integrate import Trajectory
from hoop_core.model import HoopPoleModel
from hoop_core.vision.camera import HoopCameraEmulator
from hoop_core.vision.sensor import CameraPoseSensor


def contact_error(estimate: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """estimate - truth with the angles of q_c (the first 5 entries) wrapped."""
    d = np.asarray(estimate, dtype=float) - truth
    d[list(ANGLE_INDICES)] = wrap_angle(d[list(ANGLE_INDICES)])
    return d


@dataclass
class CameraReplay:
    """What the chain estimated. Per control tick: `state` (N, 7) [q_c; gamma_dot; psi_dot]
    and `covariance` (N, 7, 7) of the filter (nan before its first measurement), `stale`
    (N,). Per fused frame: `frame_times` [s] (exposure) and `frame_errors` (F, 5), the
    measurement minus the truth. Counts: fiducials `visible` per frame, `dropped`
    frames, `pnp_failures`, `rejected_updates` (measurements not fused: inverse kinematics,
    gate, history)."""

    state: np.ndarray
    covariance: np.ndarray
    stale: np.ndarray
    frame_times: np.ndarray
    frame_errors: np.ndarray
    visible: list[int]
    dropped: int
    pnp_failures: int
    rejected_updates: int
    filter: HoopFilter


def replay_camera(
    model: HoopPoleModel,
    run: Trajectory,
    emulator: HoopCameraEmulator,
    rng: np.random.Generator,
    filter_config: HoopFilterConfig = FILTER_CONFIG,
    ticks_per_frame: int = 4,
) -> CameraReplay:
    """Run the chain along `run` (true states from the model's kinematics; the filter
    predicts with the recorded v_p and u, as the closed loop's does)."""
    n = run.t.size
    T = float(run.t[1] - run.t[0])
    sensor = CameraPoseSensor(emulator, rng)
    est = CameraHoopEstimator(model, T, ticks_per_frame, emulator.latency, filter_config)
    state = np.full((n, 7), np.nan)
    covariance = np.full((n, 7, 7), np.nan)
    stale = np.zeros(n, dtype=bool)
    frame_times, frame_errors, visible = [], [], []
    for k in range(n):
        q, nu = run.q[k], run.nu[k]
        command = None if k == 0 else (run.u[k - 1], q[5:], nu[2:])
        est.advance(k, run.extra["v_p"][k - 1] if k else np.zeros(2), command)
        est.pole(k, q[5:])
        if k % ticks_per_frame == 0:
            frame = sensor.frame(*model.hoop_pose_world(q), *model.pole_pose_world(q),
                                 run.t[k])
            if frame.status != "dropped":
                visible.append(frame.visible)
            est.add_frame(k, (frame.R_wh, frame.o_h, frame.covariance) if frame.ok else None)
        estimate = est.fuse(k)
        for k_e, meas in est.last_fused:
            frame_times.append(run.t[k_e])
            frame_errors.append(contact_error(meas.q_c, run.q[k_e, :5]))
        if estimate is not None:
            state[k] = np.concatenate([estimate.q_c, estimate.nu_h])
            covariance[k], stale[k] = estimate.covariance, estimate.stale
    c = est.counters
    return CameraReplay(
        state=state, covariance=covariance, stale=stale, frame_times=np.array(frame_times),
        frame_errors=np.array(frame_errors).reshape(-1, 5), visible=visible,
        dropped=sensor.dropped, pnp_failures=sensor.pnp_failures,
        rejected_updates=c.ik_rejected + c.gated + c.history_rejected + c.discarded,
        filter=est.filter,
    )
