"""Report: the default controller with MuJoCo's contact world as the plant (issue #9).

The offline loop (`hoop_core.closed_loop.run_closed_loop`: 200 Hz control with zero-order
hold, 50 Hz hoop samples) on two plants: the rolling model (RK4 at 1 ms) and
`hoop_core.contact_world.plant.MujocoPlant` (the pole a dynamic 10 kg apparent body under
u, the hoop a free capsule ring in frictional contact, 0.25 ms steps). Prints

  * the summary metrics (`hoop_core.report.metrics.summarize`) side by side, model and
    MuJoCo, from three starts: the paper's (SPEC §4), and two starts nearer the orbit with
    gamma_dot = gamma_dot_d, psi = phi = 0, the pole at rest at q_p = 0: z_o = 0.25 m and
    z_o = z_od = 0.3 m;
  * the paper's and the z_o = 0.25 start again with a lenient contact-loss detection
    (does the hoop come back?);
  * a friction sweep of the MuJoCo plant from the z_o = 0.3 start and from the orbit
    (the model run's state at t = 20 s from the paper's start): stop reasons, slip and
    spin measures, normal force;
  * the orbit start with a contact twice as stiff, and with impratio 10 (the steady slip
    is MuJoCo's creep);
  * performance: the loop's real-time factor with each plant, and the MuJoCo plant's own
    share (steps/s inside `MujocoPlant.advance`, state read-back included).

Run: .venv/bin/python bench/mujoco_closed_loop.py [--duration 30] (about 3 minutes).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from hoop_core import HoopPoleModel, Params
from hoop_core.closed_loop import run_closed_loop
from hoop_core.contact_world.plant import MujocoPlant
from hoop_core.contact_world.scene import ContactWorldConfig
from hoop_core.control.controller import ControllerConfig, HoopController, paper_gamma_dot_d
from hoop_core.integrate import Trajectory
from hoop_core.plant import PlantStep
from hoop_core.report.metrics import summarize
from hoop_core.scenario import initial_state

FRICTIONS = (1.0, 0.7, 0.5, 0.4, 0.3, 0.2, 0.15, 0.1)
ORBIT_TIME = 20.0  # s: the model run's instant whose state is the orbit start
# (summary key, label, scale, format) of the side-by-side table.
ROWS = (
    ("duration", "duration [s]", 1.0, ".3f"),
    ("gamma_dot_err_max", "|gamma_dot - gamma_dot_d| [rad/s]", 1.0, ".2e"),
    ("z_o_err_max", "|z_o - z_od| [mm]", 1e3, ".3f"),
    ("psi_abs_max", "|psi| [rad]", 1.0, ".2e"),
    ("phi_abs_max", "|phi| [rad]", 1.0, ".2e"),
    ("theta_dot_min", "min theta_dot [rad/s] (whole run)", 1.0, ".2f"),
    ("pole_xy_amplitude", "wobble |x|, |y| [m] (last 5 s)", 1.0, ".4f"),
    ("pole_alpha_amplitude", "wobble |alpha| [rad] (last 5 s)", 1.0, ".4f"),
    ("pole_amplitude_growth", "wobble growth (last 5 s / 5 s before)", 1.0, ".5f"),
    ("pole_drift_rate", "pole drift of the period mean [m/s]", 1.0, ".1e"),
    ("pole_xy_abs_max", "max |x|, |y| [m] (whole run)", 1.0, ".3f"),
    ("pole_alpha_abs_max", "max |alpha| [rad] (whole run)", 1.0, ".3f"),
    ("contact_normal_min", "model's F_n min [N]", 1.0, ".3f"),
    ("contact_normal_negative_time", "model's F_n <= 0 for [s]", 1.0, ".3f"),
    ("contact_friction_ratio_max", "model's |F_t|/F_n max", 1.0, ".3f"),
    ("mujoco_normal_force_min", "MuJoCo F_n min [N]", 1.0, ".3f"),
    ("mujoco_normal_force_max", "MuJoCo F_n max [N]", 1.0, ".3f"),
    ("mujoco_slip_median", "MuJoCo slip median [mm/s]", 1e3, ".2f"),
    ("mujoco_slip_max", "MuJoCo slip max [mm/s]", 1e3, ".2f"),
    ("mujoco_spin_max", "MuJoCo |spin| max [rad/s]", 1.0, ".4f"),
    ("mujoco_penetration_max", "MuJoCo penetration max [um]", 1e6, ".1f"),
    ("mujoco_contact_free_time_sum", "MuJoCo contact-free time [ms]", 1e3, ".2f"),
    ("realtime_factor", "real-time factor", 1.0, ".2f"),
)


def cell(summary: dict, key: str, scale: float, fmt: str) -> str:
    """One table cell: the scaled value, or '-' when the summary lacks it."""
    value = summary.get(key)
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return format(value * scale, fmt)


class TimedPlant:
    """A MujocoPlant whose advances are timed (wall [s] and MuJoCo steps)."""

    def __init__(self, plant: MujocoPlant) -> None:
        self.plant = plant
        self.model = plant.model
        self.wall = 0.0
        self.steps = 0

    def reset(self, q: np.ndarray, nu: np.ndarray) -> PlantStep:
        """The plant's reset."""
        return self.plant.reset(q, nu)

    def advance(self, u: np.ndarray, duration: float) -> PlantStep:
        """The plant's advance, timed."""
        started = time.perf_counter()
        step = self.plant.advance(u, duration)
        self.wall += time.perf_counter() - started
        self.steps += round(duration / self.plant.world.config.timestep)
        return step


class Runner:
    """Runs the default controller on either plant and summarizes (SPEC §4 targets)."""

    def __init__(self, params: Params, duration: float) -> None:
        self.params = params
        self.duration = duration
        self.model = HoopPoleModel(params, "xy_rxry")
        self.gamma_dot_d = paper_gamma_dot_d(params.r_p, params.l_h)
        self.controller = HoopController(
            self.model, ControllerConfig.preset("default", self.gamma_dot_d))

    def run(self, q0: np.ndarray, nu0: np.ndarray, duration: float | None = None,
            mujoco: dict | None = None, **plant_options: float) -> tuple[Trajectory, dict]:
        """The run and its summary on the model (mujoco None) or on MuJoCo with the
        ContactWorldConfig changes `mujoco` and the MujocoPlant options; a MuJoCo run's
        summary adds plant_steps_per_second and plant_wall_share."""
        plant = self.model if mujoco is None else TimedPlant(MujocoPlant(
            self.params, "xy_rxry", ContactWorldConfig(**mujoco), **plant_options))
        run = run_closed_loop(plant, self.controller, q0, nu0, duration or self.duration)
        wall = float(run.extra["wall_time"])
        summary = summarize(run, self.params, "xy_rxry", self.gamma_dot_d, 0.3,
                            realtime_factor=run.t[-1] / wall)
        if isinstance(plant, TimedPlant):
            summary["plant_steps_per_second"] = plant.steps / plant.wall
            summary["plant_wall_share"] = plant.wall / wall
        return run, summary


def print_side_by_side(labels: list[str], summaries: list[dict]) -> None:
    """The summary metrics, one column per run, then the stop reasons."""
    width = 38
    print(f"{'':{width}s}" + "".join(f"{label:>16s}" for label in labels))
    for key, label, scale, fmt in ROWS:
        print(f"{label:{width}s}" + "".join(f"{cell(s, key, scale, fmt):>16s}"
                                            for s in summaries))
    for label, summary in zip(labels, summaries, strict=True):
        print(f"  stop reason, {label}: {summary['stop_reason']}")


def sweep_row(start: str, friction: float, s: dict) -> str:
    """One line of the friction sweep."""
    return (f"{start:9s} {friction:4.2f} {s['duration']:7.3f} "
            f"{cell(s, 'contact_friction_ratio_max', 1.0, '.3f'):>6s} "
            f"{cell(s, 'mujoco_slip_median', 1e3, '.2f'):>9s} "
            f"{cell(s, 'mujoco_slip_max', 1e3, '.2f'):>9s} "
            f"{cell(s, 'mujoco_spin_max', 1.0, '.4f'):>9s} "
            f"{cell(s, 'mujoco_normal_force_min', 1.0, '.3f'):>8s} "
            f"{cell(s, 'mujoco_contact_free_time_sum', 1e3, '.2f'):>7s} "
            f"{cell(s, 'z_o_err_max', 1e3, '.3f'):>9s} "
            f"{cell(s, 'psi_abs_max', 1.0, '.2e'):>8s}  {s['stop_reason']}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=30.0, help="run length [s]")
    args = parser.parse_args()
    params = Params.paper()
    runner = Runner(params, args.duration)
    model = runner.model
    near = {"psi": 0.0, "phi": 0.0, "gamma_dot": runner.gamma_dot_d}
    starts = {"paper": initial_state(model),
              "z_o 0.25": initial_state(model, {**near, "z_o": 0.25}),
              "z_o 0.30": initial_state(model, {**near, "z_o": 0.3})}
    orbit_duration = min(args.duration, 10.0)

    print(f"== default controller, {args.duration:.0f} s, model plant vs MuJoCo plant "
          f"(friction 1.0)")
    labels, summaries, model_runs = [], [], {}
    for name, (q0, nu0) in starts.items():
        model_runs[name], model_summary = runner.run(q0, nu0)
        _, mujoco_summary = runner.run(q0, nu0, mujoco={})
        labels += [f"{name} model", f"{name} MuJoCo"]
        summaries += [model_summary, mujoco_summary]
    print_side_by_side(labels, summaries)
    print("  with a lenient contact-loss detection (pose tolerance 2 cm, 1 s without "
          "contact allowed):")
    for name in ("paper", "z_o 0.25"):
        _, s = runner.run(*starts[name], mujoco={}, pose_tolerance=0.02, loss_time=1.0)
        print(f"    {name}: {s['stop_reason']}")

    paper_run = model_runs["paper"]
    k = int(np.argmin(np.abs(paper_run.t - ORBIT_TIME)))
    orbit = (paper_run.q[k], paper_run.nu[k])
    print(f"\n== friction sweep (MuJoCo plant); starts: z_o 0.30 as above ({args.duration:.0f} s)"
          f", and the orbit: the model run's state at t = {paper_run.t[k]:.1f} s from the "
          f"paper's start ({orbit_duration:.0f} s). need: the model's |F_t|/F_n max along "
          f"the run")
    print(f"{'start':9s} {'mu':>4s} {'t_end':>7s} {'need':>6s} {'slip med':>9s} "
          f"{'slip max':>9s} {'spin max':>9s} {'F_n min':>8s} {'free':>7s} {'|z_o err|':>9s} "
          f"{'|psi|':>8s}  stop reason")
    print(f"{'':9s} {'':>4s} {'s':>7s} {'':>6s} {'mm/s':>9s} {'mm/s':>9s} {'rad/s':>9s} "
          f"{'N':>8s} {'ms':>7s} {'mm':>9s} {'rad':>8s}")
    orbit_default = None
    for start_name, (q0, nu0), duration in (("z_o 0.30", starts["z_o 0.30"], args.duration),
                                            ("orbit", orbit, orbit_duration)):
        for friction in FRICTIONS:
            _, s = runner.run(q0, nu0, duration, mujoco={"friction": friction})
            print(sweep_row(start_name, friction, s))
            if start_name == "orbit" and friction == 1.0:
                orbit_default = s

    print(f"\n== the steady slip is the soft contact's creep: orbit start, {orbit_duration:.0f} s,"
          " friction 1.0")
    _, stiff = runner.run(*orbit, orbit_duration,
                          mujoco={"solref": (2.5e-4, 1.0), "timestep": 1.25e-4})
    _, impratio = runner.run(*orbit, orbit_duration, mujoco={"impratio": 10.0})
    for label, s in (("solref 5e-4 s, step 2.5e-4 s (default)", orbit_default),
                     ("solref 2.5e-4 s, step 1.25e-4 s", stiff), ("impratio 10", impratio)):
        print(f"{label:40s} slip median {s['mujoco_slip_median'] * 1e3:5.2f} mm/s, |z_o - z_od|"
              f" {s['z_o_err_max'] * 1e3:5.3f} mm, |phi| {s['phi_abs_max']:.2e}, |psi| "
              f"{s['psi_abs_max']:.2e} rad, |gamma_dot - gamma_dot_d| "
              f"{s['gamma_dot_err_max']:.2e} rad/s")

    print(f"\n== performance (z_o 0.30 start, {args.duration:.0f} s)")
    model_summary, mujoco_summary = summaries[-2:]
    timestep = ContactWorldConfig().timestep
    rate = mujoco_summary["plant_steps_per_second"]
    print(f"closed loop on the model plant:  {model_summary['realtime_factor']:5.2f} x real time")
    print(f"closed loop on the MuJoCo plant: {mujoco_summary['realtime_factor']:5.2f} x real time;"
          f" the plant takes {mujoco_summary['plant_wall_share'] * 100:.0f} % of it, "
          f"{rate:.0f} MuJoCo steps/s ({rate * timestep:.1f} x real time) with the state "
          f"read back every 5 ms")


if __name__ == "__main__":
    main()
