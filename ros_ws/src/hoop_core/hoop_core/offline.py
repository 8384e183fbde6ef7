"""`hoop-offline`: the paper's §IV simulation without ROS (SPEC §4), figure by figure.

The plant is the ideal pole (`--plant ideal`): the model (`--physics model`,
`--plant-method` at `--plant-dt`) or MuJoCo's contact world (`--physics mujoco`:
`hoop_core.contact_world.plant.MujocoPlant`, default settings); or TALOS's arm holding the
pole (`--plant talos_arm`: `hoop_core.arm.closed_loop.run_arm_closed_loop`, the graph's
code path, on `--arm-scenario`; the rates, hoop and targets are the scenario's). On the arm
the run starts on the scenario's steady orbit, or with `--init` from the scenario's
initial state (the paper's start with the scenario's spin) with the overrides, the pole at
rest in its nominal pose (a launch state, SPEC §8); summary.json then has an `arm` section
(`ArmLoopRun.arm_section`, as hoop-launch's).

Writes into a run folder: timeseries.npz, summary.json, config.json and the PNG figures
matching the paper's Figs. 2-7.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from collections.abc import Callable
from pathlib import Path

from hoop_core.closed_loop import LoopTiming, run_closed_loop
from hoop_core.control.capture import CaptureConfig
from hoop_core.control.cold_start import ColdStartConfig
from hoop_core.control.controller import (
    CONTROLLER_VARIANTS,
    ControllerConfig,
    HoopController,
    paper_gamma_dot_d,
)
from hoop_core.control.degraded import DegradedReaction
from hoop_core.control.pole_lqr import GAIN_SCHEDULES
from hoop_core.control.zero_dynamics import ZERO_DYNAMICS_VARIANTS
from hoop_core.estimation.loop_estimators import (
    ESTIMATORS,
    estimation_summary,
    make_loop_estimator,
)
from hoop_core.integrate import METHODS
from hoop_core.model import HoopPoleModel
from hoop_core.params import POLE_DOFS, Params
from hoop_core.plant import PLANT_DT, PLANT_METHOD, Plant
from hoop_core.report.metrics import jsonable, summarize
from hoop_core.scenario import initial_state, parse_assignments
from hoop_core.timeseries import save_timeseries
from hoop_core.vision.sensor import CameraConfig

PHYSICS = ("model", "mujoco")
PLANTS = ("ideal", "talos_arm")


def _saturation(text: str) -> float | str:
    """A delta [m], or the string "none" for the unsaturated law as printed."""
    return "none" if text.lower() == "none" else float(text)


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface (documented in the README)."""
    parser = argparse.ArgumentParser(
        prog="hoop-offline", description=__doc__,
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument("--duration", type=float, default=30.0, help="simulated time [s]")
    parser.add_argument("--init", nargs="*", default=[], metavar="NAME=VALUE",
                        help="initial values by coordinate name (gamma psi z_o theta phi "
                             "gamma_dot psi_dot x y alpha1 alpha2 and their _dot)")
    parser.add_argument("--controller", choices=CONTROLLER_VARIANTS, default="default",
                        help="paper: the law as printed; default: the working law (SPEC §7)")
    parser.add_argument("--no-nullspace", action="store_true",
                        help="plain NPFL: u_q = 0 (the pole is not stabilized)")
    parser.add_argument("--pole-dofs", choices=sorted(POLE_DOFS), default="xy_rxry")
    parser.add_argument("--gamma-dot-d", type=float, default=None,
                        help="desired hoop rate [rad/s] (default 4 pi r_p / l_h)")
    parser.add_argument("--z-od", type=float, default=0.3, help="desired hoop height [m]")
    parser.add_argument("--k-eta1", type=float, help="gain k_eta1 of (22) [1/s]")
    parser.add_argument("--k-eta2", type=float, help="gain k_eta2 of (22) [1/s]")
    parser.add_argument("--k-xi", type=float, nargs=3, metavar=("K1", "K2", "K3"),
                        help="gains k_xi of (19)")
    parser.add_argument("--xi1-saturation", type=_saturation, metavar="DELTA|none",
                        help="delta [m] of the saturated xi_1 in f_psi, or none (as printed)")
    parser.add_argument("--lqr-model", choices=ZERO_DYNAMICS_VARIANTS,
                        help="zero dynamics the LQR is designed on")
    parser.add_argument("--gamma-scale", type=float, help="factor on Gamma of (44)-(45)")
    parser.add_argument("--schedule", choices=GAIN_SCHEDULES,
                        help="look the LQR gain up by measured theta or by time")
    parser.add_argument("--control-period", type=float, default=0.005, help="T [s]")
    parser.add_argument("--vision-period", type=float, default=0.02, help="T_v [s]")
    parser.add_argument("--plant-dt", type=float, default=PLANT_DT,
                        help="integration step [s] of the model plant (at most; the "
                             "convergence study of docs/reproduction.md chose one "
                             "Dormand-Prince step per period)")
    parser.add_argument("--plant-method", choices=sorted(METHODS), default=PLANT_METHOD.name,
                        help="Runge-Kutta method of the model plant")
    parser.add_argument("--plant", choices=PLANTS, default="ideal",
                        help="ideal: the actuated pole; talos_arm: TALOS's arm holds it "
                             "(docs/arm.md; --physics model only)")
    parser.add_argument("--arm-scenario", default=None,
                        help="talos_arm: the arm scenario (default spin1.5_lh045)")
    parser.add_argument("--grasp", default=None, help="talos_arm: the grasp (near_top)")
    parser.add_argument("--pole-mass", type=float, default=0.5,
                        help="talos_arm: the real pole's mass [kg]")
    parser.add_argument("--capture", choices=("on", "off"), default=None,
                        help="the capture strategy (control.capture, docs/capture.md): "
                             "reference governor and contact guard (default off; on for "
                             "--plant talos_arm's working law, with the arm's softer pole "
                             "LQR until captured)")
    parser.add_argument("--physics", choices=PHYSICS, default="model",
                        help="plant: the rolling model (integrated by --plant-method) or "
                             "MuJoCo's contact world")
    parser.add_argument("--estimator", choices=ESTIMATORS, default="truth_samples",
                        help="hoop estimator: the true state at the vision instants, or the "
                             "emulated camera (PnP, inverse kinematics, delayed-frame filter)")
    parser.add_argument("--pixel-noise", type=float, default=CameraConfig.pixel_noise,
                        help="camera: pixel noise std [px]")
    parser.add_argument("--latency", type=float, default=CameraConfig.latency,
                        help="camera: exposure to estimate [s]")
    parser.add_argument("--drop-rate", type=float, default=CameraConfig.drop_rate,
                        help="camera: probability of losing a frame")
    parser.add_argument("--burst-mean", type=float, default=CameraConfig.burst_mean,
                        help="camera: mean occlusion burst [s] (with --burst-fraction)")
    parser.add_argument("--burst-fraction", type=float, default=CameraConfig.burst_fraction,
                        help="camera: fraction of the time occluded by bursts (0: none)")
    parser.add_argument("--blackout", type=float, nargs=2, default=(0.0, 0.0),
                        metavar=("START", "DURATION"),
                        help="camera: a single outage from START [s] for DURATION [s]")
    parser.add_argument("--no-degraded-reaction", action="store_true",
                        help="camera: the controller ignores the estimate's degraded flag "
                             "(default: softened gains while degraded, "
                             "hoop_core.control.degraded)")
    parser.add_argument("--cold-start", action="store_true",
                        help="hold the pole at its start pose until the hoop estimate is good, "
                             "then the law (hoop_core.control.cold_start; default: u = 0 until "
                             "the first estimate); talos_arm: the camera estimator is then "
                             "handed nothing (default: the start's hoop state)")
    parser.add_argument("--seed", type=int, default=0,
                        help="camera: noise, drop and occlusion seed")
    parser.add_argument("--out", type=Path, default=None,
                        help="run folder (default runs/offline-<date>-<time>)")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    parser.add_argument("--quiet", action="store_true", help="no progress output")
    return parser


def run_folder_and_log(args: argparse.Namespace, prefix: str
                       ) -> tuple[Path, Callable[[str], None]]:
    """The run folder (--out, default runs/<prefix>-<date>-<time>), made; and the log of
    progress lines (stderr, silent with --quiet)."""
    out = args.out or Path("runs") / time.strftime(f"{prefix}-%Y%m%d-%H%M%S")
    out.mkdir(parents=True, exist_ok=True)
    log = (lambda *_: None) if args.quiet else (lambda msg: print(msg, file=sys.stderr))
    return out, log


def camera_from_args(args: argparse.Namespace) -> CameraConfig:
    """The emulated camera of the parsed options (--pixel-noise, --latency, --drop-rate,
    the burst losses and the blackout); raises ValueError on a bad one."""
    return CameraConfig(pixel_noise=args.pixel_noise, latency=args.latency,
                        drop_rate=args.drop_rate, burst_mean=args.burst_mean,
                        burst_fraction=args.burst_fraction, blackout_start=args.blackout[0],
                        blackout_duration=args.blackout[1])


def config_from_args(args: argparse.Namespace, params: Params,
                     gamma_dot_d: float | None = None) -> ControllerConfig:
    """The controller configuration: the preset (targets: --gamma-dot-d, else gamma_dot_d,
    else the paper's; --z-od), then the individual overrides and --capture."""
    gamma_dot_d = (args.gamma_dot_d or gamma_dot_d
                   or paper_gamma_dot_d(params.r_p, params.l_h))
    config = ControllerConfig.preset(args.controller, gamma_dot_d, args.z_od)
    bs = {name: value for name, value in (("k_eta1", args.k_eta1), ("k_eta2", args.k_eta2))
          if value is not None}
    if args.k_xi is not None:
        bs["k_xi"] = tuple(args.k_xi)
    if args.xi1_saturation is not None:
        bs["xi1_saturation"] = None if args.xi1_saturation == "none" else args.xi1_saturation
    lqr = {name: value for name, value in (("zero_dynamics", args.lqr_model),
                                           ("gamma_scale", args.gamma_scale),
                                           ("schedule", args.schedule)) if value is not None}
    config = config.with_backstepping(**bs).with_lqr(**lqr)
    if args.capture is not None:
        config = dataclasses.replace(
            config, capture=CaptureConfig() if args.capture == "on" else None)
    return dataclasses.replace(config, nullspace=not args.no_nullspace)


def build_plant(physics: str, model: HoopPoleModel, timing: LoopTiming) -> tuple[Plant, dict]:
    """The plant named by --physics, and its settings for config.json (the model plant's
    step and method are timing.plant_dt and timing.plant_method)."""
    if physics == "model":
        return timing.model_plant(model), {}
    from hoop_core.contact_world.plant import MujocoPlant

    plant = MujocoPlant(model.params, model.pole_dofs)
    return plant, {"contact_world": dataclasses.asdict(plant.world.config),
                   "loss_time": plant.loss_time, "pose_tolerance": plant.pose_tolerance}


def main(argv: list[str] | None = None) -> int:
    """Run the offline reproduction; returns the process exit code."""
    args = build_parser().parse_args(argv)
    if args.plant == "talos_arm":
        from hoop_core.arm.offline import main_arm

        return main_arm(args)
    try:
        params = Params.paper()
        model = HoopPoleModel(params, args.pole_dofs)
        config = config_from_args(args, params)
        timing = LoopTiming(args.control_period, args.vision_period, args.plant_dt,
                            args.plant_method)
        q0, nu0 = initial_state(model, parse_assignments(args.init))
        camera = camera_from_args(args)
        estimator = make_loop_estimator(args.estimator, model, timing.control_period,
                                        timing.ticks_per_frame, camera, args.seed)
        if not (math.isfinite(args.duration) and args.duration > 0.0):
            raise ValueError(f"--duration must be positive, got {args.duration}")
    except ValueError as error:
        print(f"hoop-offline: error: {error}", file=sys.stderr)
        return 2
    out, log = run_folder_and_log(args, "offline")
    started = time.perf_counter()
    controller = HoopController(model, config)
    plant, plant_settings = build_plant(args.physics, model, timing)
    if controller.stabilizer is not None:
        solution = controller.stabilizer.solution
        log(f"periodic Riccati ({solution.method}): {time.perf_counter() - started:.2f} s, "
            f"closed-loop |multiplier| max {abs(solution.closed_loop_multipliers[0]):.3f}")

    def progress(t: float) -> None:
        elapsed = time.perf_counter() - started
        log(f"  t = {t:6.2f} / {args.duration:.2f} s   real-time factor {t / elapsed:5.1f}")

    reaction = (None if args.no_degraded_reaction or args.estimator != "camera"
                else DegradedReaction(config.backstepping))
    run = run_closed_loop(plant, controller, q0, nu0, args.duration, timing,
                          progress=None if args.quiet else progress, estimator=estimator,
                          reaction=reaction,
                          cold_start=ColdStartConfig() if args.cold_start else None)
    wall = float(run.extra["wall_time"])
    summary = summarize(run, params, args.pole_dofs, config.backstepping.gamma_dot_d,
                        config.backstepping.z_od, realtime_factor=run.t[-1] / wall)
    summary["controller"] = config.variant
    summary["nullspace"] = config.nullspace
    summary["physics"] = args.physics
    summary["estimator"] = args.estimator
    summary["estimation"] = estimation_summary(run)
    summary["degraded_fraction"] = float(run.extra["degraded"].mean())
    save_timeseries(out / "timeseries.npz", run, args.pole_dofs)
    (out / "summary.json").write_text(json.dumps(jsonable(summary), indent=2) + "\n")
    (out / "config.json").write_text(json.dumps(
        {"params": dataclasses.asdict(params), "controller": dataclasses.asdict(config),
         "timing": dataclasses.asdict(timing), "pole_dofs": args.pole_dofs,
         "initial_q": q0.tolist(), "initial_nu": nu0.tolist(), "duration": args.duration,
         "physics": args.physics, "plant": plant_settings, "estimator": args.estimator,
         "camera": dataclasses.asdict(camera), "seed": args.seed,
         "degraded_reaction": None if reaction is None else dataclasses.asdict(reaction.policy)},
        indent=2) + "\n")
    if not args.no_figures:
        from hoop_core.report.figures import write_figures

        write_figures([(config.variant, run)], params, args.pole_dofs,
                      config.backstepping.gamma_dot_d, config.backstepping.z_od, out)
    print(f"run folder: {out}")
    print(f"stop reason: {run.stop_reason}")
    for key in ("gamma_dot_err_max", "z_o_err_max", "psi_abs_max", "phi_abs_max",
                "theta_dot_min", "pole_xy_abs_max", "pole_alpha_abs_max", "pole_drift_rate",
                "pole_amplitude_growth", "realtime_factor",
                *(key for key in summary if key.startswith("mujoco_"))):
        print(f"  {key:24s} {summary[key]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
