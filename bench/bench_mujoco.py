"""Benchmark of the MuJoCo contact world (hoop_core.contact_world, issue #9).

Prints
  * MuJoCo steps/s of the default scene (locked pole, hoop rolling from the paper's
    initial state), bulk stepping and with a kinematically driven pole (one Python call
    per step);
  * the agreement with the rolling model on the locked pole at 0.5 s (hoop centre error,
    angle between the hoop axes, tilt error, energy drift, contact coordinates through
    the inverse kinematics), for the default settings and a few variations, condim 3 and 6
    among them (the negative controls);
  * the agreement on a pole driven along the default closed loop, 0.3 s windows, with the
    model's smallest normal force in each (negative: the model's contact would pull, the
    real one separates).

Run: .venv/bin/python bench/bench_mujoco.py [--quick]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from hoop_core import HoopPoleModel, Params
from hoop_core.closed_loop import run_closed_loop
from hoop_core.contact_world.crosscheck import (
    CrossCheck,
    compare_with_reference,
    replay_inputs,
    simulate_locked_pole,
)
from hoop_core.contact_world.scene import ContactWorld, ContactWorldConfig
from hoop_core.contact_world.state import model_body_states
from hoop_core.control.controller import ControllerConfig, HoopController, paper_gamma_dot_d
from hoop_core.integrate import Trajectory
from hoop_core.scenario import initial_state


def steps_per_second(world: ContactWorld, model: HoopPoleModel, steps: int,
                     drive: Trajectory | None = None) -> float:
    """Best of 5 MuJoCo step rates [1/s] from the model's initial state; with `drive`, the
    pole follows that reference (one drive_pole + step call per step)."""
    rates = []
    q0, nu0 = (drive.q[0], drive.nu[0]) if drive is not None else initial_state(model)
    hoop, _ = model_body_states(model, q0, nu0)
    for _ in range(5):
        world.reset(hoop, q0[5:], nu0[2:])
        start = time.perf_counter()
        if drive is None:
            world.step(steps)
        else:
            qp_dd = drive.extra["nu_dot"][:, 2:]
            for k in range(steps):
                world.drive_pole(drive.q[k, 5:], drive.nu[k, 2:], qp_dd[k])
                world.step()
        rates.append(steps / (time.perf_counter() - start))
    return max(rates)


def row(label: str, check: CrossCheck) -> str:
    """One table row of the agreement figures at the end of the comparison."""
    return (f"{label:34s} {check.centre_error[-1] * 1e3:8.3f} {check.centre_error.max() * 1e3:8.3f}"
            f" {math.degrees(check.axis_error[-1]):9.4f} {math.degrees(check.tilt_error[-1]):9.4f}"
            f" {check.energy_drift * 100:+9.4f} {check.energy_mismatch * 100:8.4f}"
            f" {np.median(check.slip) * 1e3:7.3f} {check.spin.max():7.3f}")


HEADER = (f"{'':34s} {'centre':>8s} {'c. max':>8s} {'axis':>9s} {'tilt':>9s} {'dE/E':>9s}"
          f" {'|E-Em|':>8s} {'slip':>7s} {'spin':>7s}\n"
          f"{'':34s} {'mm':>8s} {'mm':>8s} {'deg':>9s} {'deg':>9s} {'%':>9s} {'%':>8s}"
          f" {'mm/s':>7s} {'rad/s':>7s}\n"
          f"{'':34s} {'(end)':>8s} {'':>8s} {'(end)':>9s} {'(end)':>9s} {'':>9s} {'(max)':>8s}"
          f" {'median':>7s} {'max':>7s}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="fewer variations and windows")
    args = parser.parse_args()
    params = Params.paper()
    config = ContactWorldConfig()
    print(f"== default scene: {config}")

    locked = HoopPoleModel(params, "rxry")
    q0, nu0 = initial_state(locked)
    started = time.perf_counter()
    reference = simulate_locked_pole(locked, q0, nu0, duration=0.5, dt=config.timestep)
    print(f"locked-pole reference (RK4 at {config.timestep} s): "
          f"{time.perf_counter() - started:.2f} s wall, {reference.stop_reason}")
    rate = steps_per_second(ContactWorld(params, config), locked, 2000)
    print(f"MuJoCo, locked pole:  {rate:9.0f} steps/s  ({rate * config.timestep:.1f} x real time)")

    print("\n== locked pole, paper's initial hoop state, at 0.5 s")
    print(HEADER)
    variations: list[tuple[str, dict[str, object]]] = [
        ("default", {}), ("condim 3 (no torsional friction)", {"condim": 3}),
        ("condim 6, rolling friction 0.01 m", {"condim": 6, "rolling_friction": 0.01}),
    ]
    if not args.quick:
        variations += [
            ("friction 1.5", {"friction": 1.5}), ("impratio 3", {"impratio": 3.0}),
            ("n_segments 256", {"n_segments": 256}), ("timestep 1.25e-4", {"timestep": 1.25e-4}),
            ("solref 2.5e-4, timestep 1.25e-4", {"solref": (2.5e-4, 1.0), "timestep": 1.25e-4}),
            ("torsional friction 0.02 m", {"torsional_friction": 0.02}),
            ("integrator Euler", {"integrator": "Euler"}),
        ]
    for label, changes in variations:
        world = ContactWorld(params, ContactWorldConfig(**changes))
        check = compare_with_reference(world, locked, reference, every=4)
        print(row(label, check))
        if label == "default":
            q, nu = world.model_state(locked, reference=reference.q[-1, :5])
            dq, dnu = q - reference.q[-1], nu - reference.nu[-1]
            print(f"{'':34s} contact coordinates (MuJoCo - model): gamma {dq[0]:+.1e}, "
                  f"psi {dq[1]:+.1e}, theta {dq[3]:+.1e}, phi {dq[4]:+.1e} rad, z_o "
                  f"{dq[2] * 1e3:+.3f} mm; gamma_dot {dnu[0]:+.1e}, psi_dot {dnu[1]:+.1e} rad/s")

    print("\n== pole driven along the default closed loop (xy_rxry), 0.3 s windows")
    moving = HoopPoleModel(params, "xy_rxry")
    controller = HoopController(moving, ControllerConfig.preset(
        "default", paper_gamma_dot_d(params.r_p, params.l_h)))
    starts = [0.0, 1.0] if args.quick else [0.0, 0.3, 0.5, 0.6, 0.8, 1.0, 1.2]
    run = run_closed_loop(moving, controller, *initial_state(moving), max(starts) + 0.3)
    normal = run.extra["contact_normal"]
    print(HEADER.replace(" " * 34, f"{'window  (model F_n min [N])':34s}", 1))
    for t0 in starts:
        drive = replay_inputs(moving, run, t0, 0.3, config.timestep)
        window = (run.t >= t0) & (run.t <= t0 + 0.3)
        check = compare_with_reference(ContactWorld(params, config, "xy_rxry"), moving, drive,
                                       every=40)
        print(row(f"{t0:.1f}-{t0 + 0.3:.1f} s  ({normal[window].min():+.2f})", check)
              + f"   MuJoCo F_n min {check.normal_force[1:].min():.2f} N")
        if t0 == 1.0:
            spinning = ContactWorld(params, ContactWorldConfig(condim=3), "xy_rxry")
            print(row("  same, condim 3", compare_with_reference(spinning, moving, drive,
                                                                 every=40)))
            rate = steps_per_second(ContactWorld(params, config, "xy_rxry"), moving, 1200,
                                    drive)
            print(f"  MuJoCo, driven pole: {rate:9.0f} steps/s "
                  f"({rate * config.timestep:.1f} x real time)")


if __name__ == "__main__":
    main()
