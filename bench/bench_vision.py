"""Benchmarks of the vision emulation and the hoop state filter (issue #6): PnP time per
frame (warm-started from the previous frame's pose, from the pose the last two frames
predict as the sensor does, `sensor.predicted_pose`, and cold from the homography), q_c
measurement (inverse kinematics with its analytic Jacobian) and filter step times, and
the estimation errors against the truth over the default closed-loop run (camera 50 Hz,
pixel noise, latency), at every 200 Hz control tick.

Run: .venv/bin/python bench/bench_vision.py [--duration 10] [--noise 0.5] [--latency 0.01]
"""

from __future__ import annotations

import argparse
import functools
import time

import bench_core  # bench/ is on sys.path when this script runs
import numpy as np

from hoop_core import HoopPoleModel, Params
from hoop_core.closed_loop import run_closed_loop
from hoop_core.control.controller import ControllerConfig, HoopController, paper_gamma_dot_d
from hoop_core.estimation.camera_replay import contact_error, replay_camera
from hoop_core.estimation.hoop_filter import HoopFilter
from hoop_core.estimation.inverse_kinematics import contact_measurement
from hoop_core.scenario import initial_state
from hoop_core.vision.camera import FiducialLayout, HoopCameraEmulator, PinholeCamera
from hoop_core.vision.pnp import solve_pnp
from hoop_core.vision.sensor import predicted_pose

# Frames are slow: fewer calls per batch than the core benchmarks.
median_us = functools.partial(bench_core.median_us, repeat=5, number=200)

NAMES = ("gamma", "psi", "z_o", "theta", "phi", "gamma_dot", "psi_dot")
UNITS = ("rad", "rad", "m", "rad", "rad", "rad/s", "rad/s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=10.0, help="closed-loop run [s]")
    parser.add_argument("--noise", type=float, default=0.5, help="pixel noise std [px]")
    parser.add_argument("--latency", type=float, default=0.01, help="frame latency [s]")
    parser.add_argument("--drop", type=float, default=0.0, help="frame drop probability")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--skip", type=float, default=0.5,
                        help="initial transient left out of the statistics [s]")
    args = parser.parse_args()
    params = Params.paper()
    model = HoopPoleModel(params, "xy_rxry")
    camera, layout = PinholeCamera.default(), FiducialLayout.ring(params.l_h)
    emulator = HoopCameraEmulator(camera, layout, params, pixel_noise=args.noise,
                                  drop_probability=args.drop, latency=args.latency)
    rng = np.random.default_rng(args.seed)
    config = ControllerConfig.preset("default", paper_gamma_dot_d(params.r_p, params.l_h))
    q0, nu0 = initial_state(model)
    start = time.perf_counter()
    run = run_closed_loop(model, HoopController(model, config), q0, nu0, args.duration,
                          record_contact=False)
    print(f"== closed loop (default controller, xy_rxry): {run.t[-1]:.1f} s simulated in "
          f"{time.perf_counter() - start:.1f} s, {run.stop_reason}")

    # ---- timings on one representative frame ---------------------------------------
    q = run.q[len(run.t) // 2]
    R_wh, o_h = model.hoop_pose_world(q)
    R_wp, o_p = model.pole_pose_world(q)
    frame = emulator.observe(R_wh, o_h, R_wp, o_p, np.random.default_rng(1))
    mid = len(run.t) // 2
    previous = model.hoop_pose_world(run.q[mid - 4])  # the pose a frame earlier
    predicted = predicted_pose([(run.t[k], *model.hoop_pose_world(run.q[k]))
                                for k in (mid - 8, mid - 4)], run.t[mid])
    pose = solve_pnp(frame.pixels, frame.ids, camera, layout, predicted, args.noise)
    iterations = solve_pnp(frame.pixels, frame.ids, camera, layout, previous,
                           args.noise).iterations
    meas = contact_measurement(pose.R_wh, pose.o_h, pose.covariance, R_wp, o_p, params)
    print(f"== timings ({len(frame.ids)} fiducials visible)")
    print(f"observe (projection, occlusion, noise): "
          f"{median_us(lambda: emulator.observe(R_wh, o_h, R_wp, o_p, rng)):8.1f} us")
    warm = median_us(lambda: solve_pnp(frame.pixels, frame.ids, camera, layout, previous,
                                       args.noise))
    print(f"PnP warm-started from the previous frame: {warm:8.1f} us "
          f"({iterations} iterations)")
    ahead = median_us(lambda: solve_pnp(frame.pixels, frame.ids, camera, layout, predicted,
                                        args.noise))
    print(f"PnP warm-started from the predicted pose (the sensor's): {ahead:8.1f} us "
          f"({pose.iterations} iterations)")
    cold = median_us(lambda: solve_pnp(frame.pixels, frame.ids, camera, layout))
    print(f"PnP from the homography (no warm start):  {cold:8.1f} us")
    ik = median_us(lambda: contact_measurement(pose.R_wh, pose.o_h, pose.covariance, R_wp,
                                               o_p, params))
    print(f"q_c measurement (inverse kinematics + covariance): {ik:8.1f} us")
    bench_filter = HoopFilter(params)
    bench_filter.update(0.0, meas.q_c, meas.covariance)
    clock = [0.0]

    def tick() -> None:  # the prediction is computed when read, as every tick reads it
        bench_filter.predict(clock[0], 0.005, np.zeros(2))
        clock[0] += 0.005
        _ = bench_filter.state

    predict = median_us(tick, number=2000)
    print(f"filter predict (one 5 ms tick): {predict:8.1f} us")

    def late_update() -> None:  # one frame: 4 ticks, then the frame exposed `latency` ago
        for _ in range(4):
            tick()
        bench_filter.update(clock[0] - args.latency, meas.q_c, meas.covariance)
        _ = bench_filter.state

    late = median_us(late_update, number=200) - 4.0 * predict
    print(f"filter update {args.latency * 1e3:.0f} ms late (fuse + re-propagate): "
          f"{late:8.1f} us")

    # ---- estimation along the closed loop ------------------------------------------
    replay = replay_camera(model, run, emulator, rng)
    f = replay.filter
    after = run.t >= args.skip
    truth = np.column_stack([run.q[:, :5], run.nu[:, :2]])
    errors = np.array([contact_error(x, y) for x, y in zip(replay.state[after], truth[after],
                                                            strict=True)])
    nees = [e @ np.linalg.solve(P, e) for e, P in zip(errors, replay.covariance[after],
                                                     strict=True)]
    raw = replay.frame_errors[replay.frame_times >= args.skip]
    visible, dropped, failures = replay.visible, replay.dropped, replay.pnp_failures
    print(f"== estimation over {args.skip:.1f}..{run.t[-1]:.1f} s: noise {args.noise} px, "
          f"latency {args.latency * 1e3:.0f} ms, drop {args.drop:.0%}, seed {args.seed}")
    print(f"fiducials visible per frame: min {min(visible)}, mean {np.mean(visible):.1f}; "
          f"frames dropped {dropped}, PnP failures {failures}; filter: rejected "
          f"{f.rejected_count}, gated {f.gated_count}, stale at the end {f.stale}")
    print(f"{'':10s} {'per-frame measurement':>22s} {'filter, every tick':>20s} "
          f"{'filter max':>12s}")
    for i, (name, unit) in enumerate(zip(NAMES, UNITS, strict=True)):
        frame_rms = f"{np.sqrt(np.mean(raw[:, i] ** 2)):.2e}" if i < 5 else "-"
        print(f"{name:10s} {frame_rms:>22s} {np.sqrt(np.mean(errors[:, i] ** 2)):>20.2e} "
              f"{np.abs(errors[:, i]).max():>12.2e}  RMS [{unit}]")
    print(f"filter NEES mean {np.mean(nees):.2f} (7 for a consistent filter; below: "
          f"conservative)")


if __name__ == "__main__":
    main()
