"""A sweep trial: a pure function of (spec, trial index) returning one flat table row.

Draws: `numpy.random.SeedSequence([spec.seed, index])` spawns three streams, one for the
spec's `vary` draws (in the sorted order of the names, so the YAML's order does not
matter), one for the camera's noise and drops (`camera_seed`), one for the late
commands. The row does not depend on the process, backend or order of the trials; only
`cpu_time` and `wall_time` [s] do.

The loop is built as `hoop-offline` builds it on the ideal pole (`hoop_core.offline`:
Table I, the spec's law (`capture`: the `default` controller with the capture strategy,
`hoop-offline --capture on`; `working`: the `default` controller; `paper`: the printed
law) for gamma_dot_d = 4 pi r_p / l_h and z_od = 0.3 m,
`LoopTiming()`, `hoop_core.closed_loop.run_closed_loop`, on the camera with the
degraded reaction, `hoop_core.control.degraded`), and as
`hoop_core.arm.closed_loop.run_arm_closed_loop` builds it on TALOS's arm (scenario
`spin1.5_lh045`, near-top grasp, 0.5 kg pole; the camera estimator handed the start's
hoop state, or nothing with the spec's cold_start: then on either plant the pole held
at its start pose until the estimate is good). The start: SPEC §4's initial state with
the spec's initial-state names applied, as `--init` does
(`hoop_core.scenario.initial_state`; on the arm the scenario's
`ArmScenario.initial_state`, the paper's start with the scenario's spin); the pole at
its nominal pose at rest (q_p = 0, qp_dot = 0), which on the arm is its nominal
posture (`ArmPlant.reset` maps the pole state onto the joints by inverse kinematics:
q_p = 0 is `TalosArm.q_nominal`, joints at rest). SPEC §8's launch set is then the
hoop's coordinates varied over this start.

Model mismatch (`plant.<name>`): the plant gets the changed `Params` (m_h, l_h, r_h;
pole_mass is m_p on the ideal pole, the real pole's mass on the arm), the controller,
the estimator and (on the arm) the inertia shaping keep the nominal ones; `friction` is
the contact's friction coefficient (module docstring of `hoop_core.sweep.spec`).

Row: trial; every fixed or drawn value under its spec name; success (the spec's
criteria); captured and capture_failures (SPEC §8's verdict, always, `capture_verdict`:
its tail and contact figures too); vision_failures (criteria vision); stop_reason; the
summary metrics of `report.metrics.summarize` (lists spread into name_0, name_1, ...;
None as NaN); with the camera its estimation RMS (`est_<name>`), frame counters;
late_commands; error (the exception's text, when the trial raised: then stop_reason is
"error: ..." and success False); cpu_time [s] (this process's CPU time in the trial,
including a first design of the shared controller) and wall_time [s].
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import math
import time
import traceback
from collections.abc import Callable, Mapping

import numpy as np

from hoop_core.closed_loop import LoopTiming, run_closed_loop
from hoop_core.control.capture import CaptureConfig
from hoop_core.control.cold_start import ColdStartConfig
from hoop_core.control.controller import ControllerConfig, HoopController, paper_gamma_dot_d
from hoop_core.control.degraded import DegradedReaction
from hoop_core.estimation.loop_estimators import estimation_summary, make_loop_estimator
from hoop_core.integrate import Trajectory
from hoop_core.late_command import LateCommandPlant
from hoop_core.model import HoopPoleModel
from hoop_core.params import Params
from hoop_core.plant import Plant
from hoop_core.report.capture import CaptureCriteria, capture_verdict, time_to_capture
from hoop_core.report.metrics import summarize
from hoop_core.scenario import initial_state
from hoop_core.sweep.criteria import failures
from hoop_core.sweep.spec import CAMERA_NAMES, LATE_NAME, SweepSpec
from hoop_core.vision.sensor import CameraConfig

Z_OD = 0.3  # [m] the ideal pole's target height (hoop-offline's default)
LATE_POLICY = "hold"  # SPEC §9: a late tick holds the previous command
TrialFunction = Callable[[SweepSpec, int], dict]


@dataclasses.dataclass(frozen=True)
class TrialDraw:
    """A trial's inputs: values by spec name, the camera's seed, the late commands'."""

    values: dict[str, float]
    camera_seed: int
    late_seed: int


def draw(spec: SweepSpec, index: int) -> TrialDraw:
    """Trial `index`'s values (fixed, then drawn in sorted name order) and seeds."""
    if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or index < 0:
        raise ValueError(f"trial index must be a non-negative integer, got {index!r}")
    streams = np.random.SeedSequence([spec.seed, int(index)]).spawn(3)
    rng = np.random.default_rng(streams[0])
    values = dict(spec.fixed)
    for name in sorted(spec.vary):
        values[name] = spec.vary[name].draw(rng)
    return TrialDraw({name: values[name] for name in spec.value_names},
                     int(streams[1].generate_state(1)[0]), int(streams[2].generate_state(1)[0]))


def _split(values: Mapping[str, float]) -> tuple[dict, dict, dict, float]:
    """(initial-state overrides, camera fields, plant changes, late-command rate)."""
    init = {n: v for n, v in values.items()
            if n not in CAMERA_NAMES and n != LATE_NAME and not n.startswith("plant.")}
    camera = {n: v for n, v in values.items() if n in CAMERA_NAMES}
    plant = {n.removeprefix("plant."): v for n, v in values.items() if n.startswith("plant.")}
    return init, camera, plant, values.get(LATE_NAME, 0.0)


def _flat(summary: Mapping[str, object], prefix: str = "") -> dict[str, object]:
    """Scalars as they are (None as NaN), lists spread into name_i."""
    row: dict[str, object] = {}
    for key, value in summary.items():
        if isinstance(value, (list, tuple, np.ndarray)):
            row.update({f"{prefix}{key}_{i}": float(v) for i, v in enumerate(value)})
        elif value is None:
            row[f"{prefix}{key}"] = math.nan
        elif isinstance(value, (str, bool)):
            row[f"{prefix}{key}"] = value
        elif isinstance(value, Mapping):
            row.update(_flat(value, f"{prefix}{key}_"))
        else:
            row[f"{prefix}{key}"] = float(value)
    return row


@functools.cache
def _designed_controller(law: str) -> HoopController:
    """The ideal pole's controller for `law` (`hoop_core.sweep.spec.LAWS`), designed once
    per process (the periodic Riccati design is about 0.3 s of CPU): Table I's `default`
    preset (`paper`: the printed law's) for gamma_dot_d = 4 pi r_p / l_h and z_od = Z_OD,
    with `CaptureConfig()` for `capture` (`hoop-offline --capture on`). Never stepped:
    `nominal_controller` hands out fresh ones."""
    nominal = Params.paper()
    gamma_dot_d = paper_gamma_dot_d(nominal.r_p, nominal.l_h)
    config = ControllerConfig.preset("paper" if law == "paper" else "default", gamma_dot_d,
                                     Z_OD)
    if law == "capture":
        config = dataclasses.replace(config, capture=CaptureConfig())
    return HoopController(HoopPoleModel(nominal, "xy_rxry"), config)


def nominal_controller(law: str = "working") -> HoopController:
    """The ideal pole's designed controller for `law`, fresh (`HoopController.fresh`): the
    capture strategy's governor, hand-over and guard keep state over a run, so no two
    trials may share them."""
    return _designed_controller(law).fresh()


def _ideal(spec: SweepSpec, d: TrialDraw) -> tuple[Trajectory, dict, dict]:
    """The ideal pole's run: (run, summary, verdict keywords)."""
    init, camera_fields, changes, rate = _split(d.values)
    nominal = Params.paper()
    friction = changes.pop("friction", None)
    if "pole_mass" in changes:
        changes["m_p"] = changes.pop("pole_mass")
    true = nominal.with_changes(**changes)
    controller = nominal_controller(spec.law)
    model = controller.model
    plant_model = HoopPoleModel(true, "xy_rxry") if changes else model
    gamma_dot_d = controller.config.backstepping.gamma_dot_d
    timing = LoopTiming()
    q0, nu0 = initial_state(plant_model, init)
    estimator = make_loop_estimator(spec.estimator, model, timing.control_period,
                                    timing.ticks_per_frame, CameraConfig(**camera_fields),
                                    d.camera_seed)
    if spec.physics == "model":
        plant: Plant = timing.model_plant(plant_model)
    else:
        from hoop_core.contact_world.plant import MujocoPlant
        from hoop_core.contact_world.scene import ContactWorldConfig

        plant = MujocoPlant(true, "xy_rxry", None if friction is None
                            else ContactWorldConfig(friction=friction))
    if rate > 0.0:  # SPEC §9: the previous command held on a late tick
        plant = LateCommandPlant(plant, rate, d.late_seed, LATE_POLICY)
    # The camera's estimate is judged by the degraded reaction (hoop-offline's default).
    reaction = (DegradedReaction(controller.config.backstepping)
                if spec.estimator == "camera" else None)
    run = run_closed_loop(plant, controller, q0, nu0, spec.duration, timing,
                          estimator=estimator, record_contact=spec.physics == "model",
                          reaction=reaction,
                          cold_start=ColdStartConfig() if spec.cold_start else None)
    summary = summarize(run, true, "xy_rxry", gamma_dot_d, Z_OD, math.nan)
    summary["late_commands"] = getattr(plant, "late_ticks", 0)
    summary["time_to_capture"] = time_to_capture(run, Z_OD, gamma_dot_d)
    if spec.estimator == "camera":
        summary["est"] = estimation_summary(run)
        summary["frames"] = dataclasses.asdict(estimator.estimator.core.counters)
    criteria = CaptureCriteria() if friction is None or spec.physics == "mujoco" else \
        CaptureCriteria(friction_max=friction)
    return run, summary, {"z_od": Z_OD, "gamma_dot_d": gamma_dot_d, "criteria": criteria}


def _arm(spec: SweepSpec, d: TrialDraw) -> tuple[Trajectory, dict, dict]:
    """TALOS's arm's run: (run, summary, verdict keywords)."""
    from hoop_core.arm.closed_loop import run_arm_closed_loop
    from hoop_core.arm.feasibility import ARM_SCENARIOS, DEFAULT_ARM_SCENARIO

    init, camera_fields, changes, rate = _split(d.values)  # no plant.friction (spec)
    scenario = ARM_SCENARIOS[DEFAULT_ARM_SCENARIO]
    start = scenario.initial_state(HoopPoleModel(scenario.params, "xy_rxry"), init)
    # the shaping logs its first saturation; the row counts them (saturated_periods)
    logging.getLogger("hoop_core.arm.inertia_shaping").setLevel(logging.ERROR)
    arm_run = run_arm_closed_loop(scenario, spec.duration, start, estimator=spec.estimator,
                                  camera=CameraConfig(**camera_fields), seed=d.camera_seed,
                                  handover=not spec.cold_start,
                                  plant_changes=changes or None,
                                  late_command_rate=rate, late_seed=d.late_seed,
                                  late_policy=LATE_POLICY)
    summary = arm_run.summary(realtime_factor=math.nan)
    summary["late_commands"] = arm_run.late_ticks
    summary["saturated_periods"] = arm_run.saturated_steps
    summary["time_to_capture"] = time_to_capture(arm_run.run, scenario.z_od,
                                                 scenario.gamma_dot_d)
    summary["bound_periods"] = dict(arm_run.bound_steps)
    try:  # the peak limit ratios (a run stopped within two periods has none)
        usage = arm_run.usage()
        summary.update(peak_effort_ratio=usage.peak_effort_ratio,
                       peak_velocity_ratio=usage.peak_velocity_ratio,
                       least_limit_margin=float(usage.limit_margin.min()))
    except ValueError:
        pass
    if spec.estimator == "camera":
        summary["est"] = estimation_summary(arm_run.run)
    return arm_run.run, summary, {"z_od": scenario.z_od, "gamma_dot_d": scenario.gamma_dot_d,
                                  "criteria": CaptureCriteria()}


def run_trial(spec: SweepSpec, index: int) -> dict:
    """Trial `index` of `spec`: its row (module docstring); raises what the loop raises
    (`safe_trial` records it)."""
    started, cpu = time.perf_counter(), time.process_time()
    d = draw(spec, index)
    run, summary, targets = (_arm if spec.plant == "talos_arm" else _ideal)(spec, d)
    verdict = capture_verdict(run, spec.duration, **targets)
    vision = failures(summary)
    row = {"trial": int(index), **d.values,
           "success": bool(verdict["captured"] if spec.criteria == "capture" else not vision),
           "captured": bool(verdict["captured"]),
           "capture_failures": "; ".join(verdict.pop("capture_failures")),
           "vision_failures": "; ".join(vision),
           "stop_reason": run.stop_reason,
           **_flat({k: v for k, v in verdict.items() if k != "captured"}, "verdict_"),
           **_flat({k: v for k, v in summary.items()
                    if k not in ("stop_reason", "realtime_factor")})}
    row["error"] = ""
    row["cpu_time"] = time.process_time() - cpu
    row["wall_time"] = time.perf_counter() - started
    return row


def error_row(spec: SweepSpec, index: int, error: str, wall_time: float = math.nan) -> dict:
    """The row of a trial that did not give one: its values, success and captured False,
    stop_reason "error: <error>", the error text."""
    values = draw(spec, index).values
    return {"trial": int(index), **values, "success": False, "captured": False,
            "stop_reason": f"error: {error.splitlines()[-1] if error else 'unknown'}",
            "error": error, "wall_time": wall_time}


def safe_trial(fn: TrialFunction, spec: SweepSpec, index: int) -> dict:
    """fn(spec, index), or the error row when it raises (the trial's exception is
    recorded, never fatal to the sweep)."""
    started = time.perf_counter()
    try:
        return fn(spec, index)
    except Exception as error:  # noqa: BLE001 - any trial failure is data
        text = "".join(traceback.format_exception_only(type(error), error)).strip()
        return error_row(spec, index, text, time.perf_counter() - started)
