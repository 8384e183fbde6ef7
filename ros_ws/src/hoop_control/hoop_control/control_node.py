"""``hoop_control``: the paper's controller (hoop_core HoopController) and the hoop state
estimator, at the control rate.

Inputs: /pole/joint_states (q_p, qp_dot: measured), and by estimator (hoop_core.
estimation.estimators; both are subscribed, the other one is ignored): `camera` (default)
/hoop/pose_estimate (the vision node's PnP poses stamped with the exposure, published
vision_latency later, "no estimate" frames included), `truth_samples`
/hoop/contact_state_truth (the true hoop state, used only at the vision instants).
Outputs per tick k: /pole/effort_cmd (effort = u, stamped t_k, the tick the command is
for), /hoop/contact_state (the estimate used for u: q_c and its rates; effort = the
standard deviations of q_c (camera), header.frame_id "stale" while the camera estimate
is stale; not published before the first estimate).

Per tick, the control tick of the offline loop (hoop_core.control.tick.ControlTick): the
estimator predicts from the previous tick (v_p, and u for the camera's prediction), takes
the hoop inputs due by tick k (the sample of a vision instant, or the frames with
exposure + latency <= t_k); u_k = HoopController.step(k T, estimate + measured pole
state), u_k = 0 while there is no estimate yet (the first frame is late by the latency,
and the camera's estimate waits for its rates: the second frame, or from tick 0 on the
arm, handed the orbit's state), the safe hold once the inputs have gone stale. With
the camera the tick reacts to a degraded estimate (hoop_core.control.degraded: the
estimate's flag; degraded for longer than its hold_after, 3 s, the node stops with
"safe hold: ..." as the offline loop does), and the estimate's own stale rule waits as
long (a burst of lost frames is the degraded rule's to judge, not hold_after's);
hold_after then bounds the pole states' silence (realtime).
cold_start (hoop-launch sets it for a launch state on the arm): the camera estimator is
handed nothing, and until its estimate is good the pole is held at its first pose (on
the arm: its nominal posture), then the law starts (hoop_core.control.cold_start; the
time is reported on /diagnostics: cold_start_ticks, law_start_time). capture: the
capture strategy (ControllerConfig.capture, hoop_core.control.capture, docs/capture.md).

Modes:
- lockstep: message-driven. Tick k is computed as soon as its joint state and the hoop
  inputs due by then have arrived, in tick order; an input missing for
  input_timeout (wall) ends the node with exit code 1, naming the topic.
- realtime: tick k is computed as soon as its inputs from hoop_sim are in (the joint
  state; on the arm the F/T reading, which hoop_sim publishes first; with truth_samples
  the hoop sample of a vision tick), without waiting for the rest of hoop_sim's tick
  (poses, markers, /clock) nor for the camera's frames (another process: a frame that
  comes after its tick is fused at the next one, by the delayed-measurement filter;
  the first estimate's frames are waited for until the tick's watchdog period, no
  longer: then the tick is computed without them, u = 0 as the offline loop before an
  estimate, and the frames are fused when they come). A timer of period control_period on the
  node's clock is the watchdog: with use_sim_time (the default) that clock is /clock,
  which hoop_sim paces to the wall clock and publishes last in each tick, so the timer
  fires once per tick (following real_time_factor without knowing it); a state its
  inputs never completed is computed then with what is there (the latest F/T
  reading), and timer periods without a new state are counted (and end in the safe
  hold after hold_after). Each state is computed at most once; skipped states and
  missing hoop inputs are counted. An estimator that raises (in the tick or fusing a
  late frame) begins the safe hold (ControlTick.estimator_failed: logged, reported as
  safe_hold and estimator_error on /diagnostics); the node never dies of it.

Arm mode (`plant: talos_arm`, with arm_scenario, grasp and pole_mass as hoop_sim's):
/pole/joint_states carries TALOS's 7 arm joints; the pole state for the controller and the
estimator is their forward kinematics (hoop_core.arm.talos.TalosArm.pole_state); the
controller runs on the scenario's xy_rxry model (Table I's apparent pole, the scenario's
hoop; gamma_dot_d 0 = the scenario's, z_od must be the scenario's); its u and the tick's
/pole/wrist_wrench (a further lockstep input) go through the inertia shaping
(hoop_control.arm_mode, hoop_core.arm.arm_mode.ArmModeController) into joint torques
published on /arm/effort_cmd (stamped t_k, before /pole/effort_cmd, which is then the
record of u: what the plant waits for goes out first). Torque saturation, measured
joints beyond their limits (or in the shaping's limit zone) and singular postures are
counted on /diagnostics (`arm_...`; level WARN once any happened; the first of each kind
is logged); a singular shaping task stops the node as the control law's domain does.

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
from geometry_msgs.msg import PoseWithCovarianceStamped, WrenchStamped
from hoop_graph.contract import (
    ARM_EFFORT_CMD,
    HOOP_CONTACT_STATE,
    HOOP_CONTACT_STATE_TRUTH,
    HOOP_POSE_ESTIMATE,
    POLE_EFFORT_CMD,
    POLE_JOINT_STATES,
    POLE_WRIST_WRENCH,
)
from hoop_graph.input_guard import check_not_future
from hoop_graph.msg_conv import (
    MessageError,
    joint_arrays,
    joint_state,
    period_ns,
    pose_estimate_arrays,
    stamp_ns,
    wrench_array,
)
from hoop_graph.node import ERROR, OK, WARN, GraphNode, run_node
from hoop_graph.params import (
    ARM_SPECS,
    CONTROL_PERIOD_SPEC,
    MODE_SPEC,
    POLE_DOFS_SPEC,
    VISION_LATENCY_SPEC,
    VISION_PERIOD_SPEC,
    ParamSpec,
    arm_setup,
)
from hoop_graph.tick_profile import TickProfile
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from hoop_control.arm_mode import ArmInputs
from hoop_control.warmup import TickParts, warm_up
from hoop_core.arm.arm_mode import ArmModeController, ArmSetup
from hoop_core.arm.feasibility import with_arm_capture
from hoop_core.closed_loop import LoopTiming
from hoop_core.control.capture import CaptureConfig
from hoop_core.control.cold_start import ColdStartConfig
from hoop_core.control.controller import (
    CONTROLLER_VARIANTS,
    ControllerConfig,
    HoopController,
    paper_gamma_dot_d,
)
from hoop_core.control.degraded import tick_policy
from hoop_core.control.tick import ESTIMATOR_ERRORS, ControlTick, stop_message
from hoop_core.estimation.camera_estimator import HoopEstimate, Prior
from hoop_core.estimation.estimators import ESTIMATORS, make_estimator
from hoop_core.model import HoopPoleModel
from hoop_core.params import CONTACT_COORDS, Params
from hoop_core.scenario import initial_state

NODE_NAME = "hoop_control"
_WATCHDOG_PERIOD_S = 0.05
STALE_FRAME = "stale"  # /hoop/contact_state header.frame_id of a stale estimate
# An input stamped more than this many ticks ahead of the node's clock (/clock follows the
# states by one tick) is from the future: dropped.
INPUT_AHEAD_TICKS = 10

ESTIMATOR_SPEC = ParamSpec(
    "estimator", Parameter.Type.STRING,
    "hoop state source: camera (/hoop/pose_estimate, inverse kinematics and the delayed-"
    "measurement filter) or truth_samples (the true hoop state at the vision instants, "
    "propagated in between)", choices=ESTIMATORS)
GAMMA_DOT_D_SPEC = ParamSpec("gamma_dot_d", Parameter.Type.DOUBLE,
                             "desired hoop rate, 0 = the paper's 4 pi r_p / l_h", "rad/s",
                             0.0, 100.0)
Z_OD_SPEC = ParamSpec("z_od", Parameter.Type.DOUBLE, "desired hoop height on the pole", "m",
                      -10.0, 10.0)
SPECS = (
    MODE_SPEC,
    *ARM_SPECS,
    POLE_DOFS_SPEC,
    CONTROL_PERIOD_SPEC,
    VISION_PERIOD_SPEC,
    VISION_LATENCY_SPEC,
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
    ParamSpec("capture", Parameter.Type.BOOL,
              "the capture strategy: reference governor and contact guard "
              "(hoop_core.control.capture), on the arm with its softer pole LQR until "
              "captured (feasibility.ARM_CAPTURE); false: the law alone"),
    ParamSpec("cold_start", Parameter.Type.BOOL,
              "no hand-over to the camera estimator (plant talos_arm: otherwise the steady "
              "orbit's hoop state); the pole held at its first pose until the estimate is "
              "good (hoop_core.control.cold_start; false: u = 0 until the first estimate)"),
    ParamSpec("warmup_ticks", Parameter.Type.INTEGER,
              "dry ticks on a spare copy of the tick before the first real one, discarded "
              "(hoop_control.warmup: the first ticks' first-run costs off the clock; the "
              "commands are unchanged); 0: none", "", 0, 10000),
    ParamSpec("hold_after", Parameter.Type.DOUBLE,
              "safe hold (pole held still, hoop released) once the hoop estimate has been "
              "stale (truth_samples; camera: at least the degraded reaction's 3 s), or "
              "(realtime) no new pole state has come, for this long", "s",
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
    estimator: str
    latency: float
    hold_after: float
    arm: ArmSetup | None = None  # plant talos_arm
    cold_start: ColdStartConfig | None = None
    warmup_ticks: int = 0

    @classmethod
    def from_params(cls, values: dict) -> ControlSettings:
        """Settings from checked parameter values; raises ParameterError (ValueError)."""
        T, T_v = values["control_period"], values["vision_period"]
        try:
            ns = period_ns(T, "control_period")
            timing = LoopTiming(control_period=T, vision_period=T_v, plant_dt=T)
        except ValueError as exc:
            raise VISION_PERIOD_SPEC.error(str(exc)) from None
        arm = arm_setup(values)
        params = Params.paper() if arm is None else arm.scenario.params
        if abs(values["z_od"]) >= 0.5 * params.l_p:
            raise Z_OD_SPEC.error(f"{values['z_od']} m is off the pole (l_p = {params.l_p} m)")
        if arm is not None and abs(values["z_od"] - arm.scenario.z_od) > 1e-12:
            raise Z_OD_SPEC.error(f"{values['z_od']} m, but arm scenario {arm.scenario.name} "
                                  f"(and its grasp) has z_od = {arm.scenario.z_od} m")
        default_gamma_dot_d = (paper_gamma_dot_d(params.r_p, params.l_h) if arm is None
                               else arm.scenario.gamma_dot_d)
        gamma_dot_d = values["gamma_dot_d"] or default_gamma_dot_d
        config = ControllerConfig.preset(values["controller"], gamma_dot_d, values["z_od"])
        if values["capture"]:  # on the arm its own strategy, as the offline arm loop's
            config = (dataclasses.replace(config, capture=CaptureConfig()) if arm is None
                      else with_arm_capture(config))
        return cls(
            mode=values["mode"],
            model=HoopPoleModel(params, values["pole_dofs"]),
            config=dataclasses.replace(config, nullspace=values["nullspace"]),
            control_period=T, period_ns=ns, ticks_per_frame=timing.ticks_per_frame,
            input_timeout=values["input_timeout"],
            estimator=values["estimator"], latency=values["vision_latency"],
            hold_after=values["hold_after"], arm=arm,
            cold_start=ColdStartConfig() if values["cold_start"] else None,
            warmup_ticks=values["warmup_ticks"],
        )

    def tick_parts(self, prior: Prior | None, model: HoopPoleModel | None = None
                   ) -> TickParts:
        """The estimator, control tick and arm inputs of one tick, built from these settings
        (prior: the camera estimator's hand-over prior; model: the tick's, default
        `self.model`; the warm-up's spare has one of its own)."""
        model = model or self.model
        arm = None if self.arm is None else ArmInputs(ArmModeController(self.arm))
        estimator = make_estimator(self.estimator, model, self.control_period,
                                   self.ticks_per_frame, self.latency, prior,
                                   measured_pole=self.arm is not None)
        # The camera's estimate is judged by the degraded reaction (module docstring).
        stale_hold, reaction = tick_policy(self.estimator, self.config.backstepping,
                                           self.hold_after)
        tick = ControlTick(model, HoopController(model, self.config),  # LQR design
                           estimator, self.control_period, stale_hold, reaction,
                           cold_start=self.cold_start)
        return TickParts(estimator, tick, arm)


class ControlNode(GraphNode):
    """The controller node (module docstring)."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME, SPECS)
        self.settings = s = ControlSettings.from_params(self.params)
        self.model = s.model
        self._pole_names = self.model.pole_names
        # On the arm, hoop_sim starts on the steady orbit unless it starts from a launch
        # state (cold_start): the camera is then handed the orbit's state. On the arm the
        # camera predicts the hoop under the pole's measured motion (as run_arm_closed_loop).
        prior = None if s.arm is None or s.cold_start is not None else s.arm.orbit_prior()
        parts = s.tick_parts(prior)
        self.estimator, self.tick, self.arm = parts.estimator, parts.tick, parts.arm
        # The joints of /pole/joint_states: the pole coordinates, or the arm's joints.
        self._joint_names = self._pole_names if self.arm is None else self.arm.joint_names
        # The warm-up's spare (hoop_control.warmup: the real tick's prior, so that
        # without one the camera's start from frames is run too; its nominal hoop the
        # prior's or the paper's start); run at the first pole state, dropped after.
        self._spare: tuple[TickParts, tuple[np.ndarray, np.ndarray]] | None = None
        if s.warmup_ticks:
            self._spare = spare_parts(s, prior)
        self.stop_reason: str | None = None
        self._pub_effort = self.graph_publisher(JointState, POLE_EFFORT_CMD)
        self._pub_estimate = self.graph_publisher(JointState, HOOP_CONTACT_STATE)
        if self.arm is not None:
            self._pub_arm = self.graph_publisher(JointState, ARM_EFFORT_CMD)
            self.use_arm_handshake()
        # Pole states (q_p, qp_dot) by tick; the hoop inputs are the estimator's.
        self._pole: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._next_tick: int | None = None  # lockstep: the tick to compute next
        self._latest: tuple[int, np.ndarray, np.ndarray] | None = None  # realtime
        self._blocked_since_ns: int | None = None
        self._last_tick: int | None = None
        self._commands = 0
        self._step_times_ns: list[int] = []
        self._idle_timer_periods = 0
        self._skipped_states = 0
        self._idle_streak = 0  # realtime: timer periods in a row without a new pole state
        self._timer_tick: int | None = None  # realtime: the newest state at the last timer
        self._control_timer = None
        self.profile = TickProfile()
        self._out: dict[str, JointState] = {}  # the command messages, reused per tick
        self.start_when_subscribed(self._subscribe_inputs)

    def _subscribe_inputs(self) -> None:
        """Subscribe to the inputs once our outputs are matched (start-up handshake): the
        plant, which waits for these subscriptions, then starts."""
        self.graph_subscription(JointState, POLE_JOINT_STATES, self._on_pole_state)
        self.graph_subscription(JointState, HOOP_CONTACT_STATE_TRUTH, self._on_sample)
        self.graph_subscription(PoseWithCovarianceStamped, HOOP_POSE_ESTIMATE, self._on_frame)
        if self.arm is not None:
            self.graph_subscription(WrenchStamped, POLE_WRIST_WRENCH, self._on_wrench)
        if self.settings.mode == "lockstep":
            self.create_timer(_WATCHDOG_PERIOD_S, self._watchdog, clock=self.steady_clock)
        else:
            self._control_timer = self.create_timer(self.settings.control_period,
                                                    self._timer_step)

    # ---- inputs ----------------------------------------------------------------------------
    def _tick_of(self, msg: JointState, topic: str) -> int:
        """The control tick of msg's stamp: on the control grid, later than the topic's
        last one and at most INPUT_AHEAD_TICKS ahead of the node's clock; raises
        MessageError (the message is then dropped)."""
        t_ns = stamp_ns(msg.header.stamp)
        k, rest = divmod(t_ns, self.settings.period_ns)
        if rest:
            raise MessageError(
                f"{topic}: stamp {t_ns} ns is not on the control grid of "
                f"{self.settings.control_period} s (control_period differs from hoop_sim's?)",
                "off_grid")
        self.inputs.accept_stamp(topic, t_ns, now_ns=self.clock_ns(),
                                 tolerance_ns=INPUT_AHEAD_TICKS * self.settings.period_ns)
        return k

    def _on_pole_state(self, msg: JointState) -> None:
        if self.exit_code is not None or self.stop_reason is not None:
            return
        self.profile.start()
        try:
            q_p, qp_dot = joint_arrays(msg, self._joint_names, ("position", "velocity"),
                                       POLE_JOINT_STATES)
            k = self._tick_of(msg, POLE_JOINT_STATES)
        except MessageError as exc:
            self.drop(POLE_JOINT_STATES, exc)
            return
        self.profile.lap("convert")
        if self._spare is not None:
            self._warm_up(q_p, qp_dot)
        if self.arm is not None:  # the arm's joints: the pole by forward kinematics
            q_p, qp_dot = self.arm.joints(k, q_p, qp_dot)
        self.estimator.pole(k, q_p)
        self.profile.lap("compute")
        if self.settings.mode == "lockstep":
            self._pole[k] = (q_p, qp_dot)
            self._step_ready()
            return
        if self._latest is None or k > self._latest[0]:
            self._latest = (k, q_p, qp_dot)
        self._realtime_ready()

    def _warm_up(self, q: np.ndarray, v: np.ndarray) -> None:
        """The warm-up (hoop_control.warmup) on the spare with the first measured joints
        (q, v), before the first tick and so before hoop_sim's wall clock starts."""
        (spare, nominal), self._spare = self._spare, None
        took = warm_up(spare, nominal, q, v, self.settings.ticks_per_frame,
                       self.settings.warmup_ticks)
        self.get_logger().info(f"warm-up: {self.settings.warmup_ticks} dry ticks in "
                               f"{took * 1e3:.0f} ms")
        self.profile.start()  # the warm-up is not this tick's conversion

    def _on_sample(self, msg: JointState) -> None:
        if self.exit_code is not None or self.stop_reason is not None:
            return
        try:
            q_c, rates = joint_arrays(msg, CONTACT_COORDS, ("position", "velocity"),
                                      HOOP_CONTACT_STATE_TRUTH)
            k = self._tick_of(msg, HOOP_CONTACT_STATE_TRUTH)
        except MessageError as exc:
            self.drop(HOOP_CONTACT_STATE_TRUTH, exc)
            return
        self.estimator.sample(k, q_c, rates[:2])
        self._hoop_input_in()

    def _on_frame(self, msg: PoseWithCovarianceStamped) -> None:
        if self.exit_code is not None or self.stop_reason is not None:
            return
        # Not through _tick_of's stamp-order guard: the estimator handles (and counts)
        # duplicate and out-of-order frames itself, and fuses a late one while it can; a
        # frame from the future would mask the real one (a duplicate then): dropped.
        try:
            t_ns = check_not_future(HOOP_POSE_ESTIMATE, stamp_ns(msg.header.stamp),
                                    self.clock_ns(),
                                    INPUT_AHEAD_TICKS * self.settings.period_ns)
            k, rest = divmod(t_ns, self.settings.period_ns)
            if rest:
                raise MessageError(f"{HOOP_POSE_ESTIMATE}: exposure {t_ns} ns is not on the "
                                   f"control grid", "off_grid")
            self.estimator.frame(k, pose_estimate_arrays(msg, HOOP_POSE_ESTIMATE))
        except ValueError as exc:  # MessageError, or off the vision grid
            self.drop(HOOP_POSE_ESTIMATE, exc if isinstance(exc, MessageError)
                      else MessageError(str(exc), "off_grid"))
            return
        if self.settings.mode == "realtime" and self.estimator.name == "camera":
            self._fuse_late(k)
        self._hoop_input_in()

    def _on_wrench(self, msg: WrenchStamped) -> None:
        if self.exit_code is not None or self.stop_reason is not None:
            return
        try:
            wrench = wrench_array(msg, POLE_WRIST_WRENCH)
            k = self._tick_of(msg, POLE_WRIST_WRENCH)
        except MessageError as exc:
            self.drop(POLE_WRIST_WRENCH, exc)
            return
        self.arm.wrench(k, wrench)
        self._hoop_input_in()

    def _hoop_input_in(self) -> None:
        if self.settings.mode == "lockstep":
            self._step_ready()
        else:
            self._realtime_ready()

    # ---- lockstep --------------------------------------------------------------------------
    def _step_ready(self) -> None:
        """Compute every tick whose inputs are all in, in tick order."""
        while self.stop_reason is None:
            k = self._next_tick if self._next_tick is not None else min(self._pole, default=None)
            if k is None or k not in self._pole:
                break
            if self.estimator.awaited(k) is not None:
                break
            if self.arm is not None and not self.arm.ready(k):
                break
            self._compute(k, *self._pole.pop(k))
            self._next_tick = k + 1
        pending = self._pole or self.estimator.ahead(self._next_tick or 0)
        if not pending:
            self._blocked_since_ns = None
        elif self._blocked_since_ns is None:
            self._blocked_since_ns = self.steady_ns()

    def _watchdog(self) -> None:
        if self._blocked_since_ns is None or self.exit_code is not None:
            return
        if self.steady_ns() - self._blocked_since_ns <= self.settings.input_timeout * 1e9:
            return
        k = self._next_tick if self._next_tick is not None else min(self._pole, default=0)
        topic = {"camera": HOOP_POSE_ESTIMATE}.get(self.estimator.name,
                                                   HOOP_CONTACT_STATE_TRUTH)
        awaited = self.estimator.awaited(k)
        missing = POLE_JOINT_STATES if k not in self._pole or awaited is None else topic
        if k in self._pole and awaited is None and self.arm is not None:
            missing = POLE_WRIST_WRENCH
        self.fail(
            f"lockstep: no {missing} for t = {k * self.settings.control_period:.3f} s within "
            f"{self.settings.input_timeout:g} s"
            + (f" (waiting for {awaited})" if missing == topic else " (is hoop_sim alive?)")
        )

    # ---- realtime --------------------------------------------------------------------------
    def _realtime_ready(self) -> None:
        """Realtime, on an input: compute the latest state once the inputs hoop_sim sends
        with it are in (module docstring); the camera's frames are not waited for once
        there is an estimate."""
        if self.stop_reason is not None or self.exit_code is not None or self._latest is None:
            return
        k = self._latest[0]
        if self._last_tick is not None and k <= self._last_tick:
            return
        if self.arm is not None and not self.arm.ready(k):
            return
        if self.estimator.awaited(k) is not None and (
                self.estimator.name != "camera" or self.estimator.estimate is None):
            return
        self._realtime_step()

    def _fuse_late(self, k_e: int) -> None:
        """Realtime, camera: a frame exposed at tick k_e that comes after the tick it was
        due at was computed is fused now, between ticks. It is the filter update the next
        tick would make (the same measurement into the same history: the next estimate is
        the same), with its re-propagation over the ticks since the exposure taken off the
        next tick's critical path: the ticks after a late frame were the slow ones (the
        arm: command 4.1 ms after its state, median, against 2.0 ms on the other ticks)."""
        core = self.estimator.core
        if (self._last_tick is None or k_e + core.latency_ticks > self._last_tick
                or self.tick.estimator_error is not None):
            return
        try:
            self.estimator.estimate = core.fuse(self._last_tick)
        except ESTIMATOR_ERRORS as error:
            self.tick.estimator_failed(error, self._last_tick + 1, self._latest[1])
            self._say_safe_hold()

    def _timer_step(self) -> None:
        """Realtime watchdog, once per period of the node's clock: a period without a new
        state is counted (the safe hold after hold_after); a state not yet computed (its
        inputs incomplete) is computed now."""
        if self.stop_reason is not None or self.exit_code is not None or self._latest is None:
            return
        k, q_p, _ = self._latest
        if self._timer_tick is not None and k <= self._timer_tick:
            self._idle_timer_periods += 1
            self._idle_streak += 1
            silent = self._idle_streak * self.settings.control_period
            if self.tick.safe_hold is None and silent > self.settings.hold_after:
                self._enter_safe_hold(f"no pole state for {silent:.3f} s", k, q_p)
            return
        self._idle_streak = 0
        self._timer_tick = k
        if self._last_tick is None or k > self._last_tick:
            self._realtime_step(watchdog=True)

    def _realtime_step(self, watchdog: bool = False) -> None:
        """Realtime: compute the latest state (once per state); from the watchdog
        (`watchdog`), without the camera's first frames if they have not come."""
        k, q_p, qp_dot = self._latest
        if self.arm is not None and not (self.arm.has_reading(k) and (
                self._commands or self.estimator.awaited(k) is None)):
            # The arm's first command waits for the tick's F/T reading and hoop input (a
            # held u = 0 would throw the arm off its orbit); their arrival calls us again.
            return
        camera_late = watchdog and self.estimator.name == "camera"
        if (not camera_late and self.estimator.estimate is None
                and self.estimator.awaited(k) is not None):
            # The first hoop input due is not in yet: wait for it (as lockstep); the
            # camera's (another process's) only until the watchdog's period (issue #16:
            # its first frames came 0.24-0.44 s late, the node waited for them and sent 2
            # commands in 3.8 s). hoop_sim's truth sample comes within its tick.
            return
        if self._last_tick is not None:
            self._skipped_states += k - self._last_tick - 1
        self._compute(k, q_p, qp_dot)

    # ---- the control step ------------------------------------------------------------------
    def _compute(self, k: int, q_p: np.ndarray, qp_dot: np.ndarray) -> None:
        """The control tick k (`ControlTick`, as run_closed_loop), then the outputs."""
        started = time.perf_counter_ns()
        self.profile.start()
        result = self.tick.step(k, q_p, qp_dot)
        if result.out is None:
            self._stop(result.stop_reason)
            return
        out = result.out
        tau = None
        if self.arm is not None:
            try:
                shaped = self.arm.torques(k, out.u)
            except np.linalg.LinAlgError as error:
                self._stop(stop_message(f"inertia shaping: {error}",
                                        k * self.settings.control_period))
                return
            tau = shaped.tau
            self.tick.applied(shaped.u_applied)  # the QP at a limit: what was applied
        t_ns = k * self.settings.period_ns
        self.profile.lap("compute")
        # What the plant waits for goes out first (the arm's torques, else u), then the
        # record of u and the estimate.
        messages = self._out
        messages[POLE_EFFORT_CMD] = joint_state(t_ns, self._pole_names, effort=out.u,
                                                out=messages.get(POLE_EFFORT_CMD))
        outputs = [(self._pub_effort, messages[POLE_EFFORT_CMD])]
        if tau is not None:
            messages[ARM_EFFORT_CMD] = joint_state(t_ns, self._joint_names, effort=tau,
                                                   out=messages.get(ARM_EFFORT_CMD))
            outputs.insert(0, (self._pub_arm, messages[ARM_EFFORT_CMD]))
        self.profile.lap("build")
        for publisher, msg in outputs:
            publisher.publish(msg)
        self.profile.lap("publish")
        if result.estimate is not None:
            messages[HOOP_CONTACT_STATE] = estimate = contact_estimate(
                t_ns, result.estimate, result.q_est, result.nu_est, self.model,
                out=messages.get(HOOP_CONTACT_STATE))
            self.profile.lap("build")
            self._pub_estimate.publish(estimate)
            self.profile.lap("publish")
        self.profile.end_tick()
        self._last_tick = k
        self._commands += 1
        self._step_times_ns.append(time.perf_counter_ns() - started)
        # Logs and diagnostics after the commands: the safe hold's first tick said so
        # before them and its command came two ticks late (the soak, docs/ros_graph.md).
        if self.arm is not None:
            for event in self.arm.controller.events():
                self.get_logger().warning(event)
        if result.safe_hold_began is not None:
            self._say_safe_hold()

    def _enter_safe_hold(self, why: str, k: int, q_p: np.ndarray) -> None:
        """Pole states silent (realtime): from now on hold the pole still at q_p."""
        self.tick.enter_safe_hold(why, k, q_p)
        self._say_safe_hold()

    def _say_safe_hold(self) -> None:
        hold = self.tick.safe_hold
        self.get_logger().error(f"safe hold from t = {hold.since:.3f} s: {hold.reason}; the "
                                f"pole is held still, the hoop released")
        self.publish_diagnostics()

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
            "mode": s.mode, "estimator": s.estimator, "controller": s.config.variant,
            "nullspace": s.config.nullspace, "commands": self._commands,
            "sim_time": math.nan if self._last_tick is None else self._last_tick * s.control_period,
        }
        if self._step_times_ns:
            values["step_time_ms_mean"] = float(np.mean(self._step_times_ns)) * 1e-6
            values["step_time_ms_max"] = max(self._step_times_ns) * 1e-6
            self._step_times_ns = []
        estimate = self.estimator.estimate
        if estimate is not None:
            coords = dict(zip(CONTACT_COORDS, estimate.q_c, strict=True))
            values.update(estimate_age=estimate.age, gamma_dot=estimate.nu_h[0],
                          **{name: coords[name] for name in ("psi", "z_o", "phi")})
        failed = self.tick.estimator_error
        if failed is None:  # a failed estimator's state is not read again
            values.update(self.estimator.values())
        else:
            values["estimator_error"] = failed
        values.update(hold_ticks=self.tick.hold_ticks, limited_ticks=self.tick.limited_ticks)
        cold = self.tick.cold_start
        if cold is not None:
            values.update(cold_start_ticks=cold.ticks, law_start_time=cold.law_start)
        last = self.tick.last_out
        if last is not None:
            values.update(xi_norm=float(np.linalg.norm(last.xi)),
                          eta_norm=float(np.linalg.norm(last.eta)))
        values.update(self.profile.values())
        if s.mode == "realtime":
            values.update(idle_timer_periods=self._idle_timer_periods,
                          skipped_states=self._skipped_states)
        if self.arm is not None:
            values.update(self.arm.controller.diagnostic_values(),
                          arm_stale_wrenches=self.arm.stale_wrenches)
        if self.exit_code not in (None, 0):
            return ERROR, self.error_message, values
        if self.stop_reason is not None:
            values["stop_reason"] = self.stop_reason
            return ERROR, f"stopped: {self.stop_reason}", values
        hold = self.tick.safe_hold
        if hold is not None:
            values.update(safe_hold=hold.reason, safe_hold_since=hold.since)
            return WARN, f"safe hold: {hold.reason}", values
        if self._commands and failed is None and self.estimator.stale:
            return WARN, "running, hoop estimate stale", values
        if self.arm is not None and self.arm.controller.warning:
            return WARN, f"running, arm: {self.arm.controller.last_event}", values
        return OK, "running" if self._commands else "waiting for states", values


def spare_parts(s: ControlSettings, prior: Prior | None
                ) -> tuple[TickParts, tuple[np.ndarray, np.ndarray]]:
    """The warm-up's spare tick (with a model and a prior of its own, copied from the real
    tick's `prior`) and its nominal hoop state (q_c, nu_h): the prior's, else the paper's
    start."""
    if prior is None:
        q0, nu0 = initial_state(s.model)
        nominal = (q0[:5], nu0[:2])
    else:
        nominal = (prior[0][:5].copy(), prior[0][5:].copy())
    own = None if prior is None else (prior[0].copy(), prior[1].copy())
    return s.tick_parts(own, HoopPoleModel(s.model.params, s.model.carrier)), nominal


def contact_estimate(t_ns: int, estimate: HoopEstimate, q_est: np.ndarray,
                     nu_est: np.ndarray, model: HoopPoleModel,
                     out: JointState | None = None) -> JointState:
    """/hoop/contact_state: q_c, its five rates (constraints (3)-(5)), effort = the
    standard deviations of q_c (when the estimator has a covariance), header.frame_id
    "stale" for a stale estimate; out: the message of an earlier tick, refilled."""
    std = None if estimate.covariance is None else np.sqrt(np.diag(estimate.covariance)[:5])
    msg = joint_state(t_ns, CONTACT_COORDS, estimate.q_c, model.qdot(q_est, nu_est)[:5], std,
                      out=out)
    msg.header.frame_id = STALE_FRAME if estimate.stale else ""
    return msg


def main(argv: Sequence[str] | None = None) -> int:
    """``ros2 run hoop_control hoop_control [--ros-args ...]``; returns the exit code."""
    return run_node(ControlNode, "hoop_control", argv)


if __name__ == "__main__":
    sys.exit(main())
