"""Offline closed loop (no ROS): plant integrated finely, controller sampled with
zero-order hold, hoop measured at the vision rate and propagated in between.

Timing per control tick k (t_k = k T): the offline sensors hand the estimator the
tick's inputs from the true state (`hoop_core.estimation.loop_estimators`: by default
the true hoop state at the vision instants; or the camera chain); the control tick
(`hoop_core.control.tick.ControlTick`, the one the ROS node runs) gives u_k from the
estimate and the measured pole state (u_k = 0 while the estimator has no estimate yet:
the camera's, until its rates are known, its second frame, unless it was handed a prior
at t = 0; the safe hold once the estimate has been stale for hold_after); the plant
integrates [t_k, t_k+1] with u_k held.
The plant is the model (`hoop_core.plant.ModelPlant`) or any `hoop_core.plant.Plant`
(MuJoCo's contact world, TALOS's arm).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from hoop_core.control.cold_start import ColdStartConfig
from hoop_core.control.controller import HoopController
from hoop_core.control.degraded import DegradedReaction
from hoop_core.control.tick import ControlTick, TickResult
from hoop_core.estimation.loop_estimators import LoopEstimator, TruthSampleEstimator
from hoop_core.integrate import COMPLETED, ButcherTableau, Trajectory, integration_method
from hoop_core.model import HoopPoleModel, StateParts
from hoop_core.plant import PLANT_DT, PLANT_METHOD, ModelPlant, Plant, model_acceleration


@dataclass(frozen=True)
class LoopTiming:
    """control_period T [s] (200 Hz), vision_period T_v [s] (50 Hz), plant_dt [s] and
    plant_method (`hoop_core.integrate.METHODS`): the step and method of the plant's
    integration (`plant.PLANT_DT`, `plant.PLANT_METHOD`: one Dormand-Prince step per
    control period)."""

    control_period: float = 0.005
    vision_period: float = 0.02
    plant_dt: float = PLANT_DT
    plant_method: str = PLANT_METHOD.name

    def __post_init__(self) -> None:
        for name in ("control_period", "vision_period", "plant_dt"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be positive, got {value}")
        ratio = self.vision_period / self.control_period
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ValueError(
                f"vision_period ({self.vision_period} s) must be a whole multiple of "
                f"control_period ({self.control_period} s)"
            )
        if self.plant_dt > self.control_period:
            raise ValueError(f"plant_dt ({self.plant_dt} s) exceeds the control period")
        integration_method(self.plant_method)  # ValueError naming the methods

    @property
    def method(self) -> ButcherTableau:
        """The plant's Runge-Kutta method (plant_method's tableau); ValueError if unknown."""
        return integration_method(self.plant_method)

    def model_plant(self, model: HoopPoleModel) -> ModelPlant:
        """The model as the plant, integrated by this timing's method and step."""
        return ModelPlant(model, self.plant_dt, self.method)

    @property
    def ticks_per_frame(self) -> int:
        """Control ticks per vision frame."""
        return round(self.vision_period / self.control_period)


RECORDED = ("v_p", "u_p", "u_q", "xi", "eta", "hoop_estimate_error", "contact_normal",
            "contact_friction_ratio", "degraded")


def _estimate_error(model: HoopPoleModel, result: TickResult, true: StateParts) -> np.ndarray:
    """(q_c, nu_h) of the tick's estimate minus the true ones (NaN without an estimate)."""
    est = model.split(result.q_est, result.nu_est)
    return np.concatenate([est.q_c - true.q_c, est.nu_h - true.nu_h])


def run_closed_loop(
    plant: HoopPoleModel | Plant,
    controller: HoopController,
    q0: np.ndarray,
    nu0: np.ndarray,
    duration: float,
    timing: LoopTiming | None = None,
    progress: Callable[[float], None] | None = None,
    record_contact: bool = True,
    estimator: LoopEstimator | None = None,
    hold_after: float = math.inf,
    reaction: DegradedReaction | None = None,
    cold_start: ColdStartConfig | None = None,
) -> Trajectory:
    """Run the loop for `duration` [s]; stops early with the reason if the plant leaves its
    domain or the controller its own. plant: a model (integrated at timing.plant_dt by
    timing.plant_method, `ModelPlant`) or a `Plant`. extra holds the RECORDED series per tick,
    the plant's diagnostics per tick (by their names) and `wall_time` [s]. contact_*
    (normal force [N], friction ratio) are the model's, from its accelerations, when
    record_contact is set. estimator: the hoop sensors and estimator (default
    TruthSampleEstimator); hold_after [s]: the safe hold begins once the estimate has been
    stale that long (`ControlTick`; default never); reaction: what the law does with a
    degraded estimate (`ControlTick`; None: the full gains); cold_start: hold the pole
    until the estimate is good (`ControlTick`; None: u = 0 until the first estimate).
    `degraded` (the estimate's flag) is recorded per tick."""
    timing = timing or LoopTiming()
    if not (math.isfinite(duration) and duration >= 0.0):
        raise ValueError(f"duration must be a non-negative number, got {duration}")
    if isinstance(plant, HoopPoleModel):
        plant = timing.model_plant(plant)
    model = plant.model
    step = plant.reset(*model.check_state(q0, nu0))
    q, nu = step.q, step.nu
    T = timing.control_period
    n_ticks = round(duration / T)
    if estimator is None:
        estimator = TruthSampleEstimator(model, T, timing.ticks_per_frame)
    series = (*RECORDED, *step.diagnostics)
    rows: dict[str, list[np.ndarray]] = {name: [] for name in ("t", "q", "nu", "u", *series)}
    tick = ControlTick(model, controller, estimator.estimator, T, hold_after, reaction,
                       cold_start)
    reason = COMPLETED
    started = time.perf_counter()
    for k in range(n_ticks + 1):
        t = k * T
        estimator.deliver(k, q, nu)
        true = model.split(q, nu)
        result = tick.step(k, true.q_p, true.qp_dot)
        if result.out is None:
            reason = result.stop_reason
            break
        out = result.out
        if record_contact:
            wrench = model.contact_wrench(q, nu, model_acceleration(plant, q, nu, out.u))
            normal, friction = wrench.normal, wrench.friction_ratio
        else:
            normal = friction = math.nan
        for name, value in (("t", t), ("q", q), ("nu", nu), ("u", out.u), ("v_p", out.v_p),
                            ("u_p", out.u_p), ("u_q", out.u_q), ("xi", out.xi),
                            ("eta", out.eta),
                            ("hoop_estimate_error", _estimate_error(model, result, true)),
                            ("contact_normal", normal), ("contact_friction_ratio", friction),
                            ("degraded", result.estimate is not None
                             and result.estimate.degraded),
                            *step.diagnostics.items()):
            rows[name].append(value)
        if k == n_ticks:
            break
        step = plant.advance(out.u, T)
        if step.violation is not None:
            reason = f"plant: {step.violation} at t = {t + T:.3f} s"
            break
        q, nu = step.q, step.nu
        if step.applied is not None:
            tick.applied(step.applied)
        if progress is not None and (k + 1) % 200 == 0:
            progress((k + 1) * T)
    wall = time.perf_counter() - started
    arrays = {name: np.array(values) for name, values in rows.items()}
    extra = {name: arrays[name] for name in series}
    extra["wall_time"] = np.array(wall)
    return Trajectory(
        t=arrays["t"], q=arrays["q"], nu=arrays["nu"], u=arrays["u"], stop_reason=reason,
        extra=extra,
    )
