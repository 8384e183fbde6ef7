"""The camera estimation chain replayed along a recorded run: emulated frames at the vision
rate -> PnP -> contact measurement -> the delayed-measurement filter at every control tick.

The run is a hoop_core Trajectory with the commanded hoop acceleration `v_p` in its extra
series (as run_closed_loop records it); frames are exposed at every `ticks_per_frame`-th
tick and fused once their arrival time (exposure + latency) is reached.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hoop_core.estimation.hoop_filter import HoopFilter
from hoop_core.estimation.inverse_kinematics import (
    ANGLE_INDICES,
    contact_measurement,
    wrap_angle,
)
from hoop_core.integrate import Trajectory
from hoop_core.model import HoopPoleModel
from hoop_core.vision.camera import HoopCameraEmulator
from hoop_core.vision.pnp import solve_pnp


def contact_error(estimate: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """estimate - truth with the angles of q_c (the first 5 entries) wrapped."""
    d = np.asarray(estimate, dtype=float) - truth
    d[list(ANGLE_INDICES)] = wrap_angle(d[list(ANGLE_INDICES)])
    return d


@dataclass
class CameraReplay:
    """What the chain estimated. Per control tick: `state` (N, 7) [q_c; gamma_dot; psi_dot]
    and `covariance` (N, 7, 7) of the filter (nan before its first measurement), `stale`
    (N,). Per fused-or-not frame: `frame_times` [s] (exposure) and `frame_errors` (F, 5),
    the measurement minus the truth. Counts: fiducials `visible` per frame, `dropped`
    frames, `pnp_failures`, `rejected_updates` (the filter refused the measurement)."""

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
    hoop_filter: HoopFilter | None = None,
    ticks_per_frame: int = 4,
) -> CameraReplay:
    """Run the chain along `run` (true states from the model's kinematics)."""
    f = hoop_filter or HoopFilter(model.params)
    n = run.t.size
    state = np.full((n, 7), np.nan)
    covariance = np.full((n, 7, 7), np.nan)
    stale = np.zeros(n, dtype=bool)
    pending: list[tuple[float, float, np.ndarray, np.ndarray]] = []
    frame_times, frame_errors, visible = [], [], []
    previous = None
    dropped = pnp_failures = rejected = 0
    for k, t in enumerate(run.t):
        q = run.q[k]
        if k % ticks_per_frame == 0:
            R_wh, o_h = model.hoop_pose_world(q)
            R_wp, o_p = model.pole_pose_world(q)
            frame = emulator.observe(R_wh, o_h, R_wp, o_p, rng, t_exposure=t)
            if frame is None:
                dropped += 1
            else:
                visible.append(len(frame.ids))
                pose = solve_pnp(frame.pixels, frame.ids, emulator.camera, emulator.layout,
                                 previous, emulator.pixel_noise)
                if pose.success:
                    previous = (pose.R_wh, pose.o_h)
                    meas = contact_measurement(pose.R_wh, pose.o_h, pose.covariance, R_wp,
                                               o_p, model.params)
                    pending.append((frame.t_arrival, t, meas.q_c, meas.covariance))
                    frame_times.append(t)
                    frame_errors.append(contact_error(meas.q_c, q[:5]))
                else:
                    pnp_failures += 1
                    previous = None
        while pending and pending[0][0] <= t + 1e-9:
            _, t_exposure, z, R = pending.pop(0)
            rejected += not f.update(t_exposure, z, R)
        if f.initialized:
            state[k], covariance[k], stale[k] = f.state, f.covariance, f.stale
        if k < n - 1:
            f.predict(t, run.t[k + 1] - t, run.extra["v_p"][k])
    return CameraReplay(
        state=state, covariance=covariance, stale=stale, frame_times=np.array(frame_times),
        frame_errors=np.array(frame_errors).reshape(-1, 5), visible=visible, dropped=dropped,
        pnp_failures=pnp_failures, rejected_updates=rejected, filter=f,
    )
