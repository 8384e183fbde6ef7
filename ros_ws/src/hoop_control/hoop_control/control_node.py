"""``hoop_control``: the paper's controller (hoop_core HoopController) and the hoop state
estimator, at the control rate.

Inputs: /pole/joint_states (q_p, qp_dot: measured), /hoop/contact_state_truth (estimator
`truth_samples`: the true hoop state, used only at the vision instants, every
vision_period). Outputs per tick k: /pole/effort_cmd (effort = u, stamped t_k, the tick
the command is for), /hoop/contact_state (the estimate used for u: q_c and its rates).

Per tick, exactly as hoop_core.closed_loop.run_closed_loop: predict the estimate from the
previous tick with its v_p; at a vision instant, correct it with the sample; u_k =
HoopController.step(k T, estimate + measured pole state).

Modes:
- lockstep: message-driven. Tick k is computed as soon as its joint state (and, at a
  vision instant, its hoop sample) has arrived, in tick order; an input missing for
  input_timeout (wall) ends the node with exit code 1, naming the topic.
- realtime: a timer of period control_period on the node's clock computes from the
  latest state (each state at most once). With use_sim_time (the default) that clock is
  /clock, which hoop_sim paces to the wall clock and publishes after each tick's states:
  the timer fires once per tick, just after the states (so it follows real_time_factor
  without knowing it); the first state is answered on arrival. Timer periods without a
  new state, skipped states and missing vision samples are counted.

When the control law leaves its domain the node stops commanding and reports
stop_reason (`controller: ... at t = ... s`) on /diagnostics at level ERROR: hoop_sim
ends the run on it. The node itself keeps running until stopped.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from hoop_control.msg_conv import (
    HOOP_CONTACT_STATE,
    HOOP_CONTACT_STATE_TRUTH,
    POLE_EFFORT_CMD,
    POLE_JOINT_STATES,
    MessageError,
    joint_arrays,
    joint_state,
    period_ns,
    stamp_ns,
)
from hoop_control.node_support import (
    CONTROL_PERIOD_SPEC,
    ERROR,
    MODE_SPEC,
    OK,
    POLE_DOFS_SPEC,
    VISION_PERIOD_SPEC,
    GraphNode,
    ParamSpec,
    run_node,
)
from hoop_core.closed_loop import LoopTiming
from hoop_core.control.backstepping import HoopControlDomainError
from hoop_core.control.controller import (
    CONTROLLER_VARIANTS,
    ControllerConfig,
    HoopController,
    paper_gamma_dot_d,
)
from hoop_core.estimation.hoop_propagator import HoopStatePropagator
from hoop_core.model import HoopPoleModel
from hoop_core.params import CONTACT_COORDS, Params

NODE_NAME = "hoop_control"
ESTIMATORS = ("truth_samples", "camera")
_WATCHDOG_PERIOD_S = 0.05

ESTIMATOR_SPEC = ParamSpec(
    "estimator", Parameter.Type.STRING,
    "hoop state source: truth_samples (the true hoop state at the vision instants, "
    "propagated in between) or camera (later issue)", choices=ESTIMATORS)
GAMMA_DOT_D_SPEC = ParamSpec("gamma_dot_d", Parameter.Type.DOUBLE,
                             "desired hoop rate, 0 = the paper's 4 pi r_p / l_h", "rad/s",
                             0.0, 100.0)
Z_OD_SPEC = ParamSpec("z_od", Parameter.Type.DOUBLE, "desired hoop height on the pole", "m",
                      -10.0, 10.0)
SPECS = (
    MODE_SPEC,
    POLE_DOFS_SPEC,
    CONTROL_PERIOD_SPEC,
    VISION_PERIOD_SPEC,
    ESTIMATOR_SPEC,
    ParamSpec("controller", Parameter.Type.STRING,
              "control law: default (the working law, SPEC section 7) or paper (as printed)",
              choices=CONTROLLER_VARIANTS),
    ParamSpec("nullspace", Parameter.Type.BOOL,
              "null-space pole stabilizer on (false: plain NPFL, u_q = 0)"),
    GAMMA_DOT_D_SPEC,
    Z_OD_SPEC,
    ParamSpec("input_timeout", Parameter.Type.DOUBLE,
              "lockstep: wall time to wait for a missing input of a started tick", "s",
              0.01, 3600.0),
)


@dataclass(frozen=True)
class ControlSettings:
    """The checked parameters of hoop_control (ROS-free: the launcher checks with it too)."""

    mode: str
    model: HoopPoleModel
    config: ControllerConfig
    control_period: float
    period_ns: int
    ticks_per_frame: int
    input_timeout: float

    @classmethod
    def from_params(cls, values: dict) -> ControlSettings:
        """Settings from checked parameter values; raises ParameterError (ValueError)."""
        if values["estimator"] != "truth_samples":
            raise ESTIMATOR_SPEC.not_implemented(values["estimator"], "truth_samples")
        T, T_v = values["control_period"], values["vision_period"]
        try:
            ns = period_ns(T, "control_period")
            timing = LoopTiming(control_period=T, vision_period=T_v, plant_dt=T)
        except ValueError as exc:
            raise VISION_PERIOD_SPEC.error(str(exc)) from None
        params = Params.paper()
        if abs(values["z_od"]) >= 0.5 * params.l_p:
            raise Z_OD_SPEC.error(f"{values['z_od']} m is off the pole (l_p = {params.l_p} m)")
        gamma_dot_d = values["gamma_dot_d"] or paper_gamma_dot_d(params.r_p, params.l_h)
        config = ControllerConfig.preset(values["controller"], gamma_dot_d, values["z_od"])
        return cls(
            mode=values["mode"],
            model=HoopPoleModel(params, values["pole_dofs"]),
            config=dataclasses.replace(config, nullspace=values["nullspace"]),
            control_period=T, period_ns=ns, ticks_per_frame=timing.ticks_per_frame,
            input_timeout=values["input_timeout"],
        )


class ControlNode(GraphNode):
    """The controller node (module docstring)."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME, SPECS)
        self.settings = s = ControlSettings.from_params(self.params)
        self.model = s.model
        self._pole_names = self.model.pole_names
        self.controller = HoopController(self.model, s.config)  # periodic LQR design
        self.estimator = HoopStatePropagator(self.model.params)
        self.stop_reason: str | None = None
        self._pub_effort = self.graph_publisher(JointState, POLE_EFFORT_CMD)
        self._pub_estimate = self.graph_publisher(JointState, HOOP_CONTACT_STATE)
        # Inputs by tick: pole (q_p, qp_dot) and hoop samples (q_c, nu_h) at vision ticks.
        self._pole: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._samples: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._next_tick: int | None = None  # lockstep: the tick to compute next
        self._latest: tuple[int, np.ndarray, np.ndarray] | None = None  # realtime
        self._blocked_since_ns: int | None = None
        self._last_tick: int | None = None
        self._last_v_p = np.zeros(2)
        self._last_out = None
        self._commands = 0
        self._step_times_ns: list[int] = []
        self._idle_timer_periods = 0
        self._skipped_states = 0
        self._missing_samples = 0
        self._control_timer = None
        self.start_when_subscribed(self._subscribe_inputs)

    def _subscribe_inputs(self) -> None:
        """Subscribe to the inputs once our outputs are matched (start-up handshake): the
        plant, which waits for these subscriptions, then starts."""
        self.graph_subscription(JointState, POLE_JOINT_STATES, self._on_pole_state)
        self.graph_subscription(JointState, HOOP_CONTACT_STATE_TRUTH, self._on_sample)
        if self.settings.mode == "lockstep":
            self.create_timer(_WATCHDOG_PERIOD_S, self._watchdog, clock=self.steady_clock)
        else:
            self._control_timer = self.create_timer(self.settings.control_period,
                                                    self._timer_step)

    # ---- inputs ----------------------------------------------------------------------------
    def _tick_of(self, msg: JointState, topic: str) -> int:
        t_ns = stamp_ns(msg.header.stamp)
        k, rest = divmod(t_ns, self.settings.period_ns)
        if rest:
            raise MessageError(
                f"{topic}: stamp {t_ns} ns is not on the control grid of "
                f"{self.settings.control_period} s (control_period differs from hoop_sim's?)"
            )
        return k

    def _on_pole_state(self, msg: JointState) -> None:
        if self.exit_code is not None or self.stop_reason is not None:
            return
        try:
            k = self._tick_of(msg, POLE_JOINT_STATES)
            q_p, qp_dot = joint_arrays(msg, self._pole_names, ("position", "velocity"),
                                       POLE_JOINT_STATES)
        except MessageError as exc:
            self.fail(str(exc))
            return
        if self.settings.mode == "lockstep":
            self._pole[k] = (q_p, qp_dot)
            self._step_ready()
            return
        if self._latest is None or k > self._latest[0]:
            self._latest = (k, q_p, qp_dot)
        if not self._commands:
            self._timer_step()  # the sim-time timer first fires one period after the start

    def _on_sample(self, msg: JointState) -> None:
        if self.exit_code is not None or self.stop_reason is not None:
            return
        try:
            k = self._tick_of(msg, HOOP_CONTACT_STATE_TRUTH)
            if k % self.settings.ticks_per_frame:
                return  # not a vision instant
            q_c, rates = joint_arrays(msg, CONTACT_COORDS, ("position", "velocity"),
                                      HOOP_CONTACT_STATE_TRUTH)
        except MessageError as exc:
            self.fail(str(exc))
            return
        self._samples[k] = (q_c, rates[:2])
        if self.settings.mode == "lockstep":
            self._step_ready()
        elif not self._commands:
            self._timer_step()

    # ---- lockstep --------------------------------------------------------------------------
    def _step_ready(self) -> None:
        """Compute every tick whose inputs are all in, in tick order."""
        while self.stop_reason is None:
            k = self._next_tick if self._next_tick is not None else min(self._pole, default=None)
            if k is None or k not in self._pole:
                break
            vision = k % self.settings.ticks_per_frame == 0
            if not (vision or self.estimator.initialized):
                self.fail(f"lockstep: the first state (t = {k * self.settings.control_period:.3f}"
                          f" s) is not at a vision instant: no hoop sample to start from")
                return
            if vision and k not in self._samples:
                break
            pole = self._pole.pop(k)
            self._compute(k, *pole, self._samples.pop(k) if vision else None)
            self._next_tick = k + 1
        pending = self._pole or (self._samples and max(self._samples) >= (self._next_tick or 0))
        if not pending:
            self._blocked_since_ns = None
        elif self._blocked_since_ns is None:
            self._blocked_since_ns = self.steady_ns()

    def _watchdog(self) -> None:
        if self._blocked_since_ns is None or self.exit_code is not None:
            return
        if self.steady_ns() - self._blocked_since_ns <= self.settings.input_timeout * 1e9:
            return
        k = self._next_tick if self._next_tick is not None else min(self._pole or self._samples)
        missing = POLE_JOINT_STATES if k not in self._pole else HOOP_CONTACT_STATE_TRUTH
        self.fail(
            f"lockstep: no {missing} for t = {k * self.settings.control_period:.3f} s within "
            f"{self.settings.input_timeout:g} s (is hoop_sim alive?)"
        )

    # ---- realtime --------------------------------------------------------------------------
    def _timer_step(self) -> None:
        """Realtime: compute from the latest state, once per state."""
        if self.stop_reason is not None or self.exit_code is not None or self._latest is None:
            return
        k, q_p, qp_dot = self._latest
        if self._last_tick is not None and k <= self._last_tick:
            self._idle_timer_periods += 1
            return
        vision = k % self.settings.ticks_per_frame == 0
        sample = self._samples.get(k) if vision else None
        if sample is None and not self.estimator.initialized:
            return  # waiting for the first hoop sample
        if self._last_tick is not None:
            self._skipped_states += k - self._last_tick - 1
        if vision and sample is None:
            self._missing_samples += 1
        self._samples = {j: v for j, v in self._samples.items() if j > k}
        self._compute(k, q_p, qp_dot, sample)

    # ---- the control step ------------------------------------------------------------------
    def _compute(self, k: int, q_p: np.ndarray, qp_dot: np.ndarray,
                 sample: tuple[np.ndarray, np.ndarray] | None) -> None:
        """Estimate, control law and outputs of tick k (as run_closed_loop)."""
        T = self.settings.control_period
        started = time.perf_counter_ns()
        if self._last_tick is not None:
            self.estimator.predict((k - self._last_tick) * T, self._last_v_p)
        if sample is not None:
            self.estimator.correct(*sample)
        q_est = np.concatenate([self.estimator.q_c, q_p])
        nu_est = np.concatenate([self.estimator.nu_h, qp_dot])
        t = k * T
        try:
            out = self.controller.step(t, q_est, nu_est)
        except (HoopControlDomainError, ValueError, np.linalg.LinAlgError) as error:
            self._stop(f"controller: {error} at t = {t:.3f} s")
            return
        t_ns = k * self.settings.period_ns
        self._pub_effort.publish(joint_state(t_ns, self._pole_names, effort=out.u))
        rates = self.model.qdot(q_est, nu_est)
        self._pub_estimate.publish(
            joint_state(t_ns, CONTACT_COORDS, self.estimator.q_c, rates[:5]))
        self._last_tick, self._last_v_p, self._last_out = k, out.v_p, out
        self._commands += 1
        self._step_times_ns.append(time.perf_counter_ns() - started)

    def _stop(self, reason: str) -> None:
        """The control law failed: stop commanding and report why at once."""
        self.stop_reason = reason
        self.get_logger().error(f"stop_reason: {reason}")
        if self._control_timer is not None:
            self._control_timer.cancel()
        self.publish_diagnostics()

    # ---- diagnostics -----------------------------------------------------------------------
    def diagnostic_status(self) -> tuple[bytes, str, dict[str, object]]:
        s = self.settings
        values: dict[str, object] = {
            "mode": s.mode, "estimator": "truth_samples", "controller": s.config.variant,
            "nullspace": s.config.nullspace, "commands": self._commands,
            "sim_time": math.nan if self._last_tick is None else self._last_tick * s.control_period,
        }
        if self._step_times_ns:
            values["step_time_ms_mean"] = float(np.mean(self._step_times_ns)) * 1e-6
            values["step_time_ms_max"] = max(self._step_times_ns) * 1e-6
            self._step_times_ns = []
        if self.estimator.initialized:
            q_c, nu_h = self.estimator.q_c, self.estimator.nu_h
            values.update(estimate_age=self.estimator.age, gamma_dot=nu_h[0], psi=q_c[1],
                          z_o=q_c[2], phi=q_c[4])
        if self._last_out is not None:
            values.update(xi_norm=float(np.linalg.norm(self._last_out.xi)),
                          eta_norm=float(np.linalg.norm(self._last_out.eta)))
        if s.mode == "realtime":
            values.update(idle_timer_periods=self._idle_timer_periods,
                          skipped_states=self._skipped_states,
                          missing_samples=self._missing_samples)
        if self.exit_code not in (None, 0):
            return ERROR, self.error_message, values
        if self.stop_reason is not None:
            values["stop_reason"] = self.stop_reason
            return ERROR, f"stopped: {self.stop_reason}", values
        return OK, "running" if self._commands else "waiting for states", values


def main(argv: Sequence[str] | None = None) -> int:
    """``ros2 run hoop_control hoop_control [--ros-args ...]``; returns the exit code."""
    return run_node(ControlNode, "hoop_control", argv)


if __name__ == "__main__":
    sys.exit(main())
