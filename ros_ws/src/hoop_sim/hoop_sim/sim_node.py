"""``hoop_sim``: the plant (ideal pole, SPEC §1-§2, or TALOS's arm holding it, §5)
integrated with hoop_core; owns /clock.

Publishes at every control tick k (sim time t_k = k T, stamps exact in ns):
/pole/joint_states (q_p, qp_dot), /hoop/contact_state_truth (q_c and its rates),
/hoop/pose_truth (hoop centre and orientation in `world`), /pole/pose_truth (pole
centre of mass and orientation in `world`, for the vision node's occlusion),
then /clock = t_k, then /hoop/markers (every marker_period, half a period after the
camera's frames: `_publish_markers`). Applies /pole/effort_cmd (u on
the joint names of q_p) over [t_k, t_k+1] with u held: the plant is
hoop_core.plant.ModelPlant (the model, integrated by plant_method in steps of at most
plant_dt), as in hoop_core.closed_loop.

With `plant: talos_arm` the plant is hoop_core.arm.plant.ArmTorquePlant: TALOS's left arm
carrying the real pole and the hoop (the coupled model), driven by the joint torques of
/arm/effort_cmd (effort, the arm's joint names, stamped t_k; paired by stamp as
/pole/effort_cmd is on the ideal plant, which is then hoop_control's record of u),
saturated at the URDF effort limits (counted), with the optional joint friction
(joint_damping, joint_coulomb_friction), the joint limits checked (`plant: joint limit:
...` ends the run). /pole/joint_states carries the 7 arm joints; /pole/wrist_wrench
(geometry_msgs/WrenchStamped, frame `world`, published before the joint states of each
tick) is the wrist F/T reading: the hoop's wrench on the pole, force [N] and moment [N m]
about the pole's centre of mass, in world axes, for the accelerations under the torques
held over the period just ended (at t = 0: under the gravity torque, the arm holding its
posture), with seeded Gaussian noise (wrist_wrench_force_noise, _moment_noise, _seed).
`world` is then the hoop model's: TALOS's base_link axes, the origin at the pole's centre
of mass at the nominal posture (so poses compare with the ideal plant's); the markers
add the arm. The arm scenario, grasp and pole mass (arm_scenario, grasp, pole_mass, shared
with hoop_control) select the hoop and the start: without initial_state the scenario's
steady orbit (hoop_core.arm.feasibility.steady_orbit_state, computed at start-up: a few
seconds); with it a launch state (SPEC §8): the scenario's initial state with the
overrides, the pole at rest in its nominal pose and the arm at its nominal posture unless
the overrides move the pole (`hoop_core.arm.offline.arm_start`, hoop-offline --plant
talos_arm --init's own), put onto the arm by inverse kinematics (`coupled_state`).

Clock modes (parameter `mode`):
- lockstep: the plant advances one period only once the command stamped t_k has arrived,
  and the next state goes out at once: the run is deterministic and as fast as the graph
  allows. A command missing for command_timeout (wall) ends the node with exit code 1.
- realtime: a wall-clock timer paces the ticks at control_period / real_time_factor and
  publishes the state of each tick on time, from the first command on (tick 0 waits for
  it as in lockstep, for command_timeout at most: `_start_clock`). The plant integrates
  [t_k, t_k+1] as soon as the command stamped t_k arrives; if it has not arrived by the
  next timer tick, the plant integrates then with the command of the late-command rule
  (parameter late_command, hoop_core.late_command: `extrapolate` the line through the
  last commands received where they are smooth, else `hold` the last one; counted: held
  ticks; a command that comes after its tick is counted late, and still joins the rule's
  history). Tick period jitter and missed timer periods are measured and reported.

Before the first tick the node waits for the subscribers named in wait_for_subscribers
(the controller, the vision node, the recorder): nothing is lost at the start. The run ends
after `duration` with the final state and its command (stop_reason `completed`), when the
plant leaves its domain (`plant: ...`), or when hoop_control reports a stop_reason on
/diagnostics (`controller: ...`); the node then publishes its final diagnostics (with
stop_reason) and exits 0.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, WrenchStamped
from hoop_graph.contract import (
    ARM_EFFORT_CMD,
    CLOCK,
    DIAGNOSTICS,
    HOOP_CONTACT_STATE_TRUTH,
    HOOP_MARKERS,
    HOOP_POSE_TRUTH,
    POLE_EFFORT_CMD,
    POLE_JOINT_STATES,
    POLE_POSE_TRUTH,
    POLE_WRIST_WRENCH,
)
from hoop_graph.msg_conv import (
    MessageError,
    joint_arrays,
    joint_state,
    period_ns,
    pose_stamped,
    set_stamp,
    stamp_ns,
    wrench_stamped,
)
from hoop_graph.node import ERROR, OK, WARN, GraphNode, Histogram, run_node
from hoop_graph.params import (
    ARM_SPECS,
    CONTROL_PERIOD_SPEC,
    MODE_SPEC,
    POLE_DOFS_SPEC,
    REAL_TIME_FACTOR_SPEC,
    ParamSpec,
    arm_setup,
)
from hoop_graph.tick_profile import TickProfile
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from visualization_msgs.msg import MarkerArray

from hoop_core.arm.arm_mode import ArmSetup
from hoop_core.arm.offline import arm_start
from hoop_core.arm.plant import ArmTorquePlant, JointFriction, coupled_state
from hoop_core.contact_monitor import ON_CONTACT_LOSS, ContactMonitor
from hoop_core.contact_world.plant import MujocoPlant
from hoop_core.integrate import COMPLETED, METHODS, ButcherTableau, integration_method
from hoop_core.late_command import LATE_POLICIES, CommandHistory, late_command
from hoop_core.model import HoopPoleModel
from hoop_core.params import CONTACT_COORDS, Params
from hoop_core.plant import ModelPlant, PlantStep, model_acceleration
from hoop_core.scenario import initial_state, parse_assignments
from hoop_sim.markers import SceneMarkers
from hoop_sim.pacing import HISTOGRAM_BIN_NS, RealtimePacing

NODE_NAME = "hoop_sim"
CONTROLLER_NODE = "hoop_control"  # whose stop_reason on /diagnostics ends the run
PHYSICS = ("model", "mujoco")
_WATCHDOG_PERIOD_S = 0.05
_WAIT_HISTOGRAM_NS = 100_000_000  # lockstep command waits counted up to 100 ms

PHYSICS_SPEC = ParamSpec("physics", Parameter.Type.STRING,
                         "model: the rolling model (plant_method); mujoco: the contact world "
                         "(hoop_core.contact_world, friction, slip and contact loss)",
                         choices=PHYSICS)
INITIAL_STATE_SPEC = ParamSpec(
    "initial_state", Parameter.Type.STRING,
    "overrides NAME=VALUE (space separated) of the paper's initial state (SPEC section 4; "
    "plant talos_arm: of the arm scenario's, a launch state; empty: its steady orbit); "
    "names: gamma psi z_o theta phi, the pole coordinates, gamma_dot psi_dot, <pole>_dot")
PLANT_DT_SPEC = ParamSpec("plant_dt", Parameter.Type.DOUBLE,
                          "integration step of the plant (at most; at most control_period)",
                          "s", 1e-6, 1.0)
PLANT_METHOD_SPEC = ParamSpec("plant_method", Parameter.Type.STRING,
                              "Runge-Kutta method of the plant's integration "
                              "(hoop_core.integrate)", choices=tuple(sorted(METHODS)))
ARM_PLANT_SPECS = (
    ParamSpec("joint_damping", Parameter.Type.DOUBLE,
              "plant talos_arm: viscous friction of each arm joint", "N m s/rad", 0.0, 10.0),
    ParamSpec("joint_coulomb_friction", Parameter.Type.DOUBLE,
              "plant talos_arm: Coulomb friction of each arm joint (smoothed over 0.01 rad/s)",
              "N m", 0.0, 1.0),
    ParamSpec("wrist_wrench_force_noise", Parameter.Type.DOUBLE,
              "plant talos_arm: standard deviation of the F/T reading's force components",
              "N", 0.0, 100.0),
    ParamSpec("wrist_wrench_moment_noise", Parameter.Type.DOUBLE,
              "plant talos_arm: standard deviation of the F/T reading's moment components",
              "N m", 0.0, 10.0),
    ParamSpec("wrist_wrench_seed", Parameter.Type.INTEGER,
              "plant talos_arm: seed of the F/T reading's noise", "", 0, 2**31 - 1),
)
SPECS = (
    MODE_SPEC,
    *ARM_SPECS,
    *ARM_PLANT_SPECS,
    PHYSICS_SPEC,
    POLE_DOFS_SPEC,
    CONTROL_PERIOD_SPEC,
    PLANT_DT_SPEC,
    PLANT_METHOD_SPEC,
    ParamSpec("duration", Parameter.Type.DOUBLE, "sim time to run, 0 = until stopped", "s",
              0.0, 1e6),
    REAL_TIME_FACTOR_SPEC,
    ParamSpec("command_timeout", Parameter.Type.DOUBLE,
              "lockstep: wall time to wait for the command of a tick (realtime: for the "
              "first one)", "s", 0.01, 3600.0),
    ParamSpec("late_command", Parameter.Type.STRING,
              "realtime: the command applied over a tick whose own has not come "
              "(hoop_core.late_command): extrapolate the last two received, or hold the "
              "last one", choices=LATE_POLICIES),
    INITIAL_STATE_SPEC,
    ParamSpec("marker_period", Parameter.Type.DOUBLE,
              "sim-time period of /hoop/markers (50 Hz or less)", "s", 0.02, 3600.0),
    ParamSpec("on_contact_loss", Parameter.Type.STRING,
              "when the model's contact force pulls or needs more friction than "
              "friction_coefficient: record the event and go on, or stop the run "
              "(hoop_core.contact_monitor; physics model only)", choices=ON_CONTACT_LOSS),
    ParamSpec("friction_coefficient", Parameter.Type.DOUBLE,
              "Coulomb friction coefficient of the hoop-pole contact (contact-loss check)",
              "", 1e-3, 1e6),
)


@dataclass(frozen=True)
class SimArm:
    """plant talos_arm: the setup shared with hoop_control, the joint friction and the F/T
    reading's noise (standard deviations of its force [N] and moment [N m] components,
    the seed)."""

    setup: ArmSetup
    friction: JointFriction
    wrench_noise: tuple[float, float]
    wrench_seed: int


@dataclass(frozen=True)
class SimSettings:
    """The checked parameters of hoop_sim (ROS-free: the launcher checks with it too).

    model: the hoop-pole model whose coordinates the run is read in (with plant
    talos_arm: the scenario's xy_rxry model, Table I's apparent pole, the pole state by
    forward kinematics); q0, nu0: its initial state (with plant talos_arm: the launch
    state of initial_state, `arm_start`; None without it: the scenario's steady orbit,
    computed by the node); arm: the arm plant's settings, None for the ideal plant.
    """

    mode: str
    physics: str
    model: HoopPoleModel
    q0: np.ndarray | None
    nu0: np.ndarray | None
    control_period: float
    period_ns: int
    plant_dt: float
    plant_method: ButcherTableau
    n_ticks: int | None  # None: until stopped
    real_time_factor: float
    command_timeout: float
    late_command: str
    marker_ticks: int
    stop_on_contact_loss: bool
    friction_coefficient: float
    arm: SimArm | None = None

    @classmethod
    def from_params(cls, values: dict) -> SimSettings:
        """Settings from checked parameter values; raises ParameterError (ValueError)."""
        setup = arm_setup(values)
        T = values["control_period"]
        try:
            ns = period_ns(T, "control_period")
        except ValueError as exc:
            raise CONTROL_PERIOD_SPEC.error(str(exc)) from None
        if values["plant_dt"] > T:
            raise PLANT_DT_SPEC.error(
                f"{values['plant_dt']} s exceeds control_period ({T} s)"
            )
        arm = None
        try:
            overrides = parse_assignments(values["initial_state"].replace(",", " ").split())
        except ValueError as exc:
            raise INITIAL_STATE_SPEC.error(str(exc)) from None
        if setup is None:
            model = HoopPoleModel(Params.paper(), values["pole_dofs"])
            try:
                q0, nu0 = initial_state(model, overrides)
            except ValueError as exc:
                raise INITIAL_STATE_SPEC.error(str(exc)) from None
        else:
            if values["physics"] != "model":
                raise PHYSICS_SPEC.error(f"{values['physics']}: plant talos_arm runs on the "
                                         f"rolling model")
            model, q0, nu0 = HoopPoleModel(setup.scenario.params, "xy_rxry"), None, None
            if overrides:  # a launch state; without: the steady orbit, computed by the node
                try:
                    q0, nu0 = arm_start(setup, overrides)
                except ValueError as exc:
                    raise INITIAL_STATE_SPEC.error(str(exc)) from None
                violation = model.domain_violation(q0)
                if violation is not None:
                    raise INITIAL_STATE_SPEC.error(f"outside the model's domain: {violation}")
            arm = SimArm(setup, JointFriction(values["joint_damping"],
                                              values["joint_coulomb_friction"]),
                         (values["wrist_wrench_force_noise"],
                          values["wrist_wrench_moment_noise"]), values["wrist_wrench_seed"])
        duration = values["duration"]
        return cls(
            mode=values["mode"], physics=values["physics"], model=model, q0=q0, nu0=nu0,
            control_period=T, period_ns=ns,
            plant_dt=values["plant_dt"], plant_method=integration_method(values["plant_method"]),
            n_ticks=round(duration / T) if duration > 0.0 else None,
            real_time_factor=values["real_time_factor"],
            command_timeout=values["command_timeout"],
            late_command=values["late_command"],
            marker_ticks=max(1, round(values["marker_period"] / T)),
            stop_on_contact_loss=values["on_contact_loss"] == "stop",
            friction_coefficient=values["friction_coefficient"],
            arm=arm,
        )


class SimNode(GraphNode):
    """The plant node (module docstring)."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME, SPECS)
        self.settings = s = SimSettings.from_params(self.params)
        if s.arm is None:
            self.plant = (ModelPlant(s.model, s.plant_dt, s.plant_method) if s.physics == "model"
                          else MujocoPlant(s.model.params, s.model.pole_dofs))
            step = self.plant.reset(s.q0, s.nu0)
            self._command_topic = POLE_EFFORT_CMD
        else:
            self.plant, step = self._start_arm_plant(s.arm)
            self._command_topic = ARM_EFFORT_CMD
            self.use_arm_handshake()
        self.model = self.plant.model  # with the arm: the coupled model (q_p = the joints)
        self.q, self.nu = step.q, step.nu
        self._plant_diagnostics = step.diagnostics
        # The command applied last (held in realtime); on the arm the torque held before
        # the start (the gravity torque: zero torque would drop the arm).
        self.u = np.zeros(self.model.m) if s.arm is None else self.plant.applied.copy()
        self._contact = ContactMonitor(self.model, s.friction_coefficient)
        self.k = 0  # tick of the published state
        self._out: dict[str, object] = {}  # the state's messages by topic, reused per tick
        self._clock_msg = Clock()  # /clock, reused per tick
        self.stop_reason: str | None = None
        self._pole_names = self.model.pole_names
        self._pub_wrench = (None if s.arm is None
                            else self.graph_publisher(WrenchStamped, POLE_WRIST_WRENCH))
        self._pub_pole = self.graph_publisher(JointState, POLE_JOINT_STATES)
        self._pub_contact = self.graph_publisher(JointState, HOOP_CONTACT_STATE_TRUTH)
        self._pub_pose = self.graph_publisher(PoseStamped, HOOP_POSE_TRUTH)
        self._pub_pole_pose = self.graph_publisher(PoseStamped, POLE_POSE_TRUTH)
        self._pub_markers = self.graph_publisher(MarkerArray, HOOP_MARKERS)
        self._markers = SceneMarkers(self.model)
        self._pub_clock = self.graph_publisher(Clock, CLOCK)
        self.graph_subscription(JointState, self._command_topic, self._on_command)
        self.graph_subscription(DiagnosticArray, DIAGNOSTICS, self._on_diagnostics)
        self._started_ns: int | None = None
        self._tick_timer = None
        # Monitoring over the run: theta_dot; lockstep command waits; realtime timing.
        self._theta_dot = math.nan
        self._theta_dot_min = math.inf
        self._window = (0, 0)  # (wall ns, tick) at the last diagnostics
        self._command_waits = Histogram(0, _WAIT_HISTOGRAM_NS, HISTOGRAM_BIN_NS)
        self._awaiting_since_ns = 0
        self._commands = CommandHistory(self.u)  # realtime: the newest two, by tick
        self._next: PlantStep | None = None  # realtime: the state of tick k + 1, integrated
        self._pacing = RealtimePacing()
        self.profile = TickProfile()
        self.start_when_subscribed(self._start)

    def _start_arm_plant(self, arm: SimArm) -> tuple[ArmTorquePlant, PlantStep]:
        """The arm plant (plant talos_arm) at the launch state of initial_state, or on its
        scenario's steady orbit (module docstring); ValueError if the arm cannot take it."""
        started = time.perf_counter()
        setup, s = arm.setup, self.settings
        plant = ArmTorquePlant(setup.scenario.params, setup.make_arm(), s.plant_dt,
                               arm.friction, arm.wrench_noise, arm.wrench_seed,
                               s.plant_method)
        launch = s.q0 is not None
        step = plant.reset(*(coupled_state(plant.arm, s.model, s.q0, s.nu0) if launch
                             else setup.orbit_start(plant.arm)))
        self.get_logger().info(
            f"talos_arm: scenario {setup.scenario.name}, grasp {setup.grasp}, pole "
            f"{setup.pole_mass} kg; "
            + (f"launch state q_c {np.array2string(s.q0[:5], precision=4)}, gamma_dot, "
               f"psi_dot {np.array2string(s.nu0[:2], precision=4)}" if launch else
               f"steady orbit computed in {time.perf_counter() - started:.2f} s"))
        return plant, step

    # ---- ticking ----------------------------------------------------------------------------
    def _start(self) -> None:
        s = self.settings
        self._started_ns = self.steady_ns()
        self._window = (self._started_ns, 0)
        self.get_logger().info(
            f"{s.mode}: {'until stopped' if s.n_ticks is None else f'{s.n_ticks} ticks'} of "
            f"{s.control_period} s"
        )
        self.profile.start()
        self._publish_state()
        # Both modes wait for the first command (realtime: the wall clock starts once tick
        # 0 is integrated with it, `_start_clock`).
        self._awaiting_since_ns = self.steady_ns()
        self._watchdog_timer = self.create_timer(_WATCHDOG_PERIOD_S, self._watchdog,
                                                 clock=self.steady_clock)

    def _start_clock(self) -> None:
        """Realtime: the wall-clock ticks from now, the state of tick 1 one period on. The
        controller's first tick is its slowest (its first estimate and QP solve, every
        code path's first run: 5-8 ms on the arm on a loaded machine, against 2-3 ms
        later); timed from the state of tick 0 it was late and tick 0 was integrated with
        the gravity torque held, which on the arm's fast orbit (the wrist at 0.78 of its
        velocity limit) threw a joint past its limit within 50 ms in 3 of 3 runs."""
        s = self.settings
        self._watchdog_timer.cancel()  # from now on late commands are the rule's
        self._tick_timer = self.create_timer(
            s.control_period / s.real_time_factor, self._realtime_tick,
            clock=self.steady_clock,
        )

    def _publish_state(self) -> None:
        """Publish the state of tick k: the controller's inputs first, /clock last."""
        t_ns = self.k * self.settings.period_ns
        q, nu = self.q, self.nu
        state = self.model.split(q, nu)
        rates = self.model.qdot(q, nu)
        out = self._out
        self.profile.lap("compute")  # the state's kinematics
        # The controller's inputs go out first: its tick starts on them.
        if self._pub_wrench is not None:
            out[POLE_WRIST_WRENCH] = wrench_stamped(t_ns, self.plant.wrist_wrench,
                                                    out=out.get(POLE_WRIST_WRENCH))
            self._pub_wrench.publish(out[POLE_WRIST_WRENCH])
        out[POLE_JOINT_STATES] = joint_state(t_ns, self._pole_names, state.q_p, state.qp_dot,
                                             out=out.get(POLE_JOINT_STATES))
        self.profile.lap("build")
        self._pub_pole.publish(out[POLE_JOINT_STATES])
        self.profile.lap("publish")
        out[HOOP_CONTACT_STATE_TRUTH] = joint_state(
            t_ns, CONTACT_COORDS, state.q_c, rates[:len(CONTACT_COORDS)],
            out=out.get(HOOP_CONTACT_STATE_TRUTH))
        out[HOOP_POSE_TRUTH] = pose_stamped(t_ns, *self.model.hoop_pose_world(q),
                                            out=out.get(HOOP_POSE_TRUTH))
        out[POLE_POSE_TRUTH] = pose_stamped(t_ns, *self.model.pole_pose_world(q),
                                            out=out.get(POLE_POSE_TRUTH))
        set_stamp(self._clock_msg.clock, t_ns)
        self.profile.lap("build")
        for publisher, topic in ((self._pub_contact, HOOP_CONTACT_STATE_TRUTH),
                                 (self._pub_pose, HOOP_POSE_TRUTH),
                                 (self._pub_pole_pose, POLE_POSE_TRUTH)):
            publisher.publish(out[topic])
        self._pub_clock.publish(self._clock_msg)
        self.profile.lap("publish")
        self._publish_markers()
        self.profile.end_tick()
        self._theta_dot = rates[3]
        self._theta_dot_min = min(self._theta_dot_min, rates[3])

    def _publish_markers(self) -> None:
        """/hoop/markers of the published state, after its /clock (the controller computes
        meanwhile: the plant waits for its command anyway), on every marker_ticks-th tick
        half a marker period after the camera's frames (on the arm the markers take about
        1.5 ms to build and as much to publish, the camera's PnP 3 ms per frame on the
        same core: before, both came on the frame's tick, and the markers before /clock)."""
        ticks = self.settings.marker_ticks
        if self.k % ticks != ticks // 2:
            return
        markers = self._markers.update(self.q, self.k * self.settings.period_ns)
        self.profile.lap("build")
        self._pub_markers.publish(markers)
        self.profile.lap("publish")

    def _final(self) -> bool:
        """The published state is the last one of the run."""
        return self.settings.n_ticks is not None and self.k >= self.settings.n_ticks

    def _integrate(self, u: np.ndarray) -> PlantStep | None:
        """Apply u over [t_k, t_k+1]: the plant's state at t_k+1, or None if it left its
        domain (the run then ends)."""
        s = self.settings
        if self._contact_lost_stops(self.k * s.control_period, u):
            return None
        step = self.plant.advance(u, s.control_period)
        self.u = u
        self._plant_diagnostics = step.diagnostics
        if step.violation is not None:
            t = self.k * s.control_period
            self._finish(f"plant: {step.violation} at t = {t + s.control_period:.3f} s")
            return None
        return step

    def _contact_lost_stops(self, t: float, u: np.ndarray) -> bool:
        """Check the model's contact force at t [s] under u (hoop_core.contact_monitor); a
        new loss of contact is logged, and ends the run if on_contact_loss is `stop` (the
        physics is the model: in the contact world the hoop really separates or slides and
        the plant reports it). True if the run ends here."""
        try:
            event = self._contact.check(
                t, self.q, self.nu, model_acceleration(self.plant, self.q, self.nu, u))
        except (ValueError, np.linalg.LinAlgError):
            return False  # no contact force: the plant's own check reports the state
        if event is None:
            return False
        self.get_logger().warning(event.describe())
        if self.settings.stop_on_contact_loss and self.settings.physics == "model":
            self._finish(f"plant: {event.describe()}")
            return True
        return False

    def _publish_next(self, step: PlantStep) -> None:
        """Move on to tick k + 1 with the plant's state step and publish it."""
        self.q, self.nu = step.q, step.nu
        self.k += 1
        self._publish_state()

    def _finish(self, reason: str) -> None:
        """End the run with stop_reason `reason` (exit code 0)."""
        if self.exit_code is not None:
            return
        self.stop_reason = reason
        if self._tick_timer is not None:
            self._tick_timer.cancel()
        self.get_logger().info(
            f"stop_reason: {reason} (sim time {self.k * self.settings.control_period:.3f} s)"
        )
        self.exit_code = 0

    def on_stop_signal(self) -> None:
        """SIGINT / SIGTERM: end the run early."""
        self._finish(f"interrupted at t = {self.k * self.settings.control_period:.3f} s")

    # ---- lockstep -----------------------------------------------------------------------------
    def _watchdog(self) -> None:
        if self.exit_code is not None:
            return
        waited = self.steady_ns() - self._awaiting_since_ns
        if waited > self.settings.command_timeout * 1e9:
            self.fail(
                f"{self.settings.mode}: no {self._command_topic} for t = "
                f"{self.k * self.settings.control_period:.3f} s within "
                f"{self.settings.command_timeout:g} s "
                f"({self.count_publishers(self._command_topic)} "
                f"publishers on it: is {CONTROLLER_NODE} alive?)"
            )

    # ---- inputs -------------------------------------------------------------------------------
    def _on_command(self, msg: JointState) -> None:
        if self._started_ns is None or self.exit_code is not None:
            return
        self.profile.start()
        tick_ns = self.k * self.settings.period_ns
        topic = self._command_topic
        try:
            (u,) = joint_arrays(msg, self._pole_names, ("effort",), topic)
            # A command is for the current tick or an earlier one (late): later is refused.
            t_ns = self.inputs.accept_stamp(topic, stamp_ns(msg.header.stamp),
                                            now_ns=tick_ns, tolerance_ns=0)
        except MessageError as exc:
            self.drop(topic, exc)
            return
        self.profile.lap("convert")
        if self.settings.mode == "lockstep":
            if t_ns < tick_ns:  # newer than the last command but off the tick grid
                self.drop(topic, MessageError(
                    f"{topic}: stamp {t_ns * 1e-9:.6f} s is not the plant's tick "
                    f"({tick_ns * 1e-9:.6f} s)", "off_grid"))
            else:
                self._command_waits.add(self.steady_ns() - self._awaiting_since_ns)
                if self._final():
                    self._finish(COMPLETED)
                    return
                step = self._integrate(u)
                if step is not None:
                    self._publish_next(step)
                self._awaiting_since_ns = self.steady_ns()
            return
        self._commands.add(t_ns // self.settings.period_ns, u)
        if t_ns < tick_ns:
            self._pacing.late_commands += 1  # its tick was integrated with a held command
        elif t_ns == tick_ns and self._next is None and not self._final():
            self._next = self._integrate(u)  # published at the next timer tick
            self.profile.lap("compute")
            if self._tick_timer is None and self._next is not None:
                self._start_clock()

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if (status.hardware_id != self.graph_node_name(CONTROLLER_NODE)
                    or status.level != DiagnosticStatus.ERROR):  # another graph's: ignored
                continue
            reason = next((kv.value for kv in status.values if kv.key == "stop_reason"), "")
            if reason and self._started_ns is not None:
                self._finish(reason)

    # ---- realtime -----------------------------------------------------------------------------
    def _realtime_tick(self) -> None:
        """Publish the state of the next tick (integrated when its command came, or now
        with the late-command rule's)."""
        self._pacing.timer_fired(self.steady_ns(), self._tick_timer.timer_period_ns)
        self.profile.start()
        if self._final():
            self._finish(COMPLETED)
            return
        if self._next is None:
            self._pacing.held(self.k)
            self._next = self._integrate(
                late_command(self.settings.late_command, self._commands, self.k))
            if self._next is None:
                return
        step, self._next = self._next, None
        self._publish_next(step)

    # ---- diagnostics --------------------------------------------------------------------
    def diagnostic_status(self) -> tuple[bytes, str, dict[str, object]]:
        s = self.settings
        T = s.control_period
        values: dict[str, object] = {
            "mode": s.mode, "plant": "ideal" if s.arm is None else "talos_arm",
            "physics": s.physics, "tick": self.k, "sim_time": self.k * T}
        if s.arm is not None:
            values.update(self._arm_values())
        now = self.steady_ns()
        if self._started_ns is not None:
            wall_ns, tick = self._window
            window_s = (now - wall_ns) * 1e-9
            values["real_time_factor"] = (self.k - tick) * T / window_s if window_s > 0 else 0.0
            elapsed = (now - self._started_ns) * 1e-9
            values["real_time_factor_mean"] = self.k * T / elapsed if elapsed > 0 else 0.0
            values["tick_rate_hz"] = (self.k - tick) / window_s if window_s > 0 else 0.0
            self._window = (now, self.k)
        values.update(self._contact_margin())
        values.update({f"plant_{k}": v for k, v in self._plant_diagnostics.items()})
        if s.mode == "lockstep":
            p50, p99 = self._command_waits.percentiles_ms((50, 99))
            values.update(command_wait_ms_p50=p50, command_wait_ms_p99=p99)
        else:
            values.update(self._pacing.values(T))
        values.update(self.profile.values())
        if self.exit_code not in (None, 0):
            return ERROR, self.error_message, values
        if self.stop_reason is not None:
            values["stop_reason"] = self.stop_reason
            return OK, f"stopped: {self.stop_reason}", values
        if self._started_ns is None:
            return OK, "waiting for subscribers", values
        margin_ok = (self._contact.normal > 0.0 and values["theta_dot_margin"] > 0.0
                     and self._contact.friction_ratio <= s.friction_coefficient)
        return (OK if margin_ok else WARN), f"running, t = {self.k * T:.2f} s", values

    def _arm_values(self) -> dict[str, object]:
        """plant talos_arm: the torque saturation the plant applied (counted per joint)
        and the peak |tau| / limit commanded, the scenario and the F/T reading."""
        plant = self.plant
        values: dict[str, object] = {
            "arm_scenario": self.settings.arm.setup.scenario.name,
            "arm_saturated_steps": plant.saturated_steps, "arm_steps": plant.steps,
            "arm_peak_effort_ratio": plant.peak_effort_ratio,
            "wrist_force": float(np.linalg.norm(plant.wrist_wrench[:3]))}
        for name, count in zip(plant.arm.joint_names, plant.saturated_joint_steps,
                               strict=True):
            values[f"arm_saturated_steps {name}"] = int(count)
        return values

    def _contact_margin(self) -> dict[str, object]:
        """Contact margin: the model's normal force [N] and friction ratio at the last
        control instant, the contact-loss events so far, and theta_dot [rad/s] against
        sqrt(g0 / l_h) (paper (46))."""
        floor = self.model.params.min_contact_theta_dot
        return {"contact_normal": self._contact.normal,
                "contact_friction_ratio": self._contact.friction_ratio,
                **self._contact.summary(), "theta_dot": self._theta_dot,
                "theta_dot_min": self._theta_dot_min, "theta_dot_contact_min": floor,
                "theta_dot_margin": self._theta_dot - floor}


def main(argv: Sequence[str] | None = None) -> int:
    """``ros2 run hoop_sim hoop_sim [--ros-args ...]``; returns the exit code."""
    return run_node(SimNode, "hoop_sim", argv)


if __name__ == "__main__":
    sys.exit(main())
