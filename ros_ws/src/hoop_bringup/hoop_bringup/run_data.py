"""A graph run read back from its bag: the true state, the commands and the nodes' final
diagnostics, as a hoop_core Trajectory and the summary.json of hoop-offline.

Rows are the control ticks that have all three of /pole/joint_states,
/hoop/contact_state_truth and /pole/effort_cmd (paired by stamp), so a run that a
controller error ends has the same rows as hoop_core.closed_loop.run_closed_loop:
q = [truth position (q_c), pole position (q_p)], nu = [truth velocity[:2], pole
velocity], u = effort, t = k T with k = stamp / T (exactly the offline loop's times).
A message the nodes would have dropped (wrong names or sizes, non-finite values: injected
by a faulty publisher) is skipped and counted in `GraphRun.skipped`; of several messages
with one stamp on a topic the first valid one counts (the one the nodes used).

On TALOS's arm (hoop_sim's plant talos_arm) /pole/joint_states carries the arm's joints:
the rows also need /arm/effort_cmd, the pole's coordinates and rates are the joints'
forward kinematics (as hoop_control measures them), the contact force is the coupled
plant's under the applied (saturated) torques and the joint friction, and `GraphRun.arm`
is the run as `hoop_core.arm.closed_loop.ArmLoopRun` (the arm's log: joints, the
torques applied over each period, the F/T readings of /pole/wrist_wrench; the
saturation counts of hoop_control's inertia shaping, from its last diagnostics), whose
`arm_figures()` and `usage()` give the joint figures.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from hoop_graph.contract import (
    ARM_EFFORT_CMD,
    DIAGNOSTICS,
    HOOP_CONTACT_STATE,
    HOOP_CONTACT_STATE_TRUTH,
    POLE_EFFORT_CMD,
    POLE_JOINT_STATES,
    POLE_WRIST_WRENCH,
)
from hoop_graph.msg_conv import NS_PER_S, MessageError, joint_arrays, stamp_ns, wrench_array

from hoop_bringup.bag.reader import iter_messages
from hoop_core.arm.closed_loop import ArmLoopRun
from hoop_core.arm.plant import ArmCarrier, ArmLog, model_state, real_pole_params
from hoop_core.arm.talos import TalosArm
from hoop_core.estimation.inverse_kinematics import ANGLE_INDICES, wrap_angle
from hoop_core.integrate import Trajectory
from hoop_core.model import HoopPoleModel
from hoop_core.params import CONTACT_COORDS
from hoop_core.report.capture import capture_verdict
from hoop_core.report.metrics import TAIL_ERRORS, estimation_rms, summarize
from hoop_sim.sim_node import SimArm


@dataclass(frozen=True)
class NodeStatus:
    """One node's last /diagnostics status: level (0 OK, 1 WARN, 2 ERROR), message, values,
    hardware_id (the node's fully qualified name)."""

    level: int
    message: str
    values: dict[str, str] = field(default_factory=dict)
    hardware_id: str = ""

    @staticmethod
    def of(msg: object) -> dict[str, NodeStatus]:
        """The statuses of a DiagnosticArray by name (levels as ints)."""
        return {s.name: NodeStatus(ord(s.level), s.message, {kv.key: kv.value for kv in s.values},
                                   s.hardware_id)
                for s in msg.status}

    def number(self, key: str) -> float:
        """A value as a float (nan if absent or not a number)."""
        try:
            return float(self.values[key])
        except (KeyError, ValueError):
            return math.nan


@dataclass
class GraphRun:
    """The run in a bag: trajectory (true state per commanded tick), stamps [ns] of its rows,
    the last diagnostics status of each node, and the count of skipped (invalid) messages
    per topic."""

    trajectory: Trajectory
    stamps_ns: np.ndarray
    status: dict[str, NodeStatus]
    skipped: dict[str, int] = field(default_factory=dict)
    arm: ArmLoopRun | None = None

    @classmethod
    def read(cls, bag: str | Path, model: HoopPoleModel, control_period: float,
             with_contact: bool = True, arm: SimArm | None = None) -> GraphRun:
        """Read a bag. with_contact: add the contact normal force [N] and friction ratio per
        row (hoop-offline's contact_normal, contact_friction_ratio), from the model (the
        coupled plant's on the arm). arm: hoop_sim's arm settings for a run of plant
        talos_arm (module docstring)."""
        talos = None if arm is None else arm.setup.make_arm()
        joints = model.pole_names if talos is None else talos.joint_names
        fields = {POLE_JOINT_STATES: (joints, ("position", "velocity")),
                  HOOP_CONTACT_STATE_TRUTH: (CONTACT_COORDS, ("position", "velocity")),
                  POLE_EFFORT_CMD: (model.pole_names, ("effort",))}
        if talos is not None:
            fields[ARM_EFFORT_CMD] = (joints, ("effort",))
        series: dict[str, dict[int, list[np.ndarray]]] = {topic: {} for topic in fields}
        skipped = dict.fromkeys(fields, 0)
        status: dict[str, NodeStatus] = {}
        wrenches: dict[int, np.ndarray] = {}
        topics = [*series, DIAGNOSTICS, *(() if talos is None else (POLE_WRIST_WRENCH,))]
        for item in iter_messages(bag, topics):
            msg = item.message
            if item.topic == DIAGNOSTICS:
                status.update(NodeStatus.of(msg))
                continue
            try:
                if item.topic == POLE_WRIST_WRENCH:
                    wrenches.setdefault(stamp_ns(msg.header.stamp),
                                        wrench_array(msg, item.topic))
                    continue
                names, wanted = fields[item.topic]
                arrays = joint_arrays(msg, names, wanted, item.topic)
            except MessageError:
                skipped[item.topic] = skipped.get(item.topic, 0) + 1
                continue
            series[item.topic].setdefault(stamp_ns(msg.header.stamp), arrays)
        pole, truth, cmd = (series[t] for t in (POLE_JOINT_STATES, HOOP_CONTACT_STATE_TRUTH,
                                                 POLE_EFFORT_CMD))
        common = set(pole) & set(truth) & set(cmd)
        if talos is not None:
            common &= set(series[ARM_EFFORT_CMD])
        stamps = np.array(sorted(common), dtype=np.int64)
        period_ns = round(control_period * NS_PER_S)
        m = len(joints)
        q = np.empty((stamps.size, 5 + m))
        nu = np.empty((stamps.size, 2 + m))
        u = np.empty((stamps.size, model.m))
        for i, s in enumerate(stamps.tolist()):
            (q[i, :5], truth_rates), (q[i, 5:], nu[i, 2:]) = truth[s], pole[s]
            nu[i, :2] = truth_rates[:2]
            (u[i],) = cmd[s]
        t = (stamps // period_ns) * control_period
        skipped = {topic: n for topic, n in skipped.items() if n}
        if talos is None:
            extra = contact_series(model, q, nu, u) if with_contact else {}
            return cls(Trajectory(t=t, q=q, nu=nu, u=u, extra=extra), stamps, status, skipped)
        tau_command = np.array([series[ARM_EFFORT_CMD][s][0] for s in stamps.tolist()])
        wrench = np.array([wrenches.get(s, np.full(6, np.nan)) for s in stamps.tolist()])
        trajectory, log = _arm_rows(model, talos, arm, t, q, nu, u, tau_command, wrench,
                                    with_contact)
        control = status.get("hoop_control", NodeStatus(0, ""))
        per_joint = np.array([control.number(f"arm_saturated_steps {n}") for n in joints])
        arm_run = ArmLoopRun(
            run=trajectory, log=log, arm=talos, scenario=arm.setup.scenario,
            saturated_steps=int(np.nan_to_num(control.number("arm_saturated_steps"))),
            saturated_joint_steps=np.nan_to_num(per_joint).astype(int),
            saturation=control.values.get("arm_saturation", "unknown (no hoop_control "
                                                             "diagnostics)"),
            bound_steps={key.removeprefix("arm_bound_steps "): int(control.number(key))
                         for key in control.values if key.startswith("arm_bound_steps ")})
        return cls(trajectory, stamps, status, skipped, arm_run)

    def stop_reason(self, sim_node: str = "hoop_sim") -> str | None:
        """The stop_reason that hoop_sim reported last, if any."""
        sim = self.status.get(sim_node)
        return None if sim is None else sim.values.get("stop_reason")


def _arm_rows(model: HoopPoleModel, talos: TalosArm, arm: SimArm, t: np.ndarray,
              q: np.ndarray, nu: np.ndarray, u: np.ndarray, tau_command: np.ndarray,
              wrench: np.ndarray, with_contact: bool) -> tuple[Trajectory, ArmLog]:
    """The rows of an arm run (coupled states q, nu: joints in q_p's place) in the model's
    coordinates, with the arm's extra series (ArmPlant's DIAGNOSTICS but the per-period
    ones), and the arm's log. The torques applied over a row's period are the commands
    saturated at the effort limits, as hoop_sim applies them; the last row's command is
    not applied (the run ended there)."""
    n = t.size
    q_model = np.empty((n, model.nq))
    nu_model = np.empty((n, model.nv))
    residual = np.empty((n, 2))
    for i in range(n):
        q_model[i], nu_model[i], pole = model_state(talos, q[i], nu[i])
        residual[i] = pole.residual
    limit = talos.effort_limit
    applied = np.clip(tau_command, -limit, limit)
    extra = {"arm_residual_z": residual[:, 0], "arm_residual_alpha3": residual[:, 1]}
    if with_contact:
        coupled = HoopPoleModel(real_pole_params(model.params, talos), ArmCarrier(talos))
        friction = (np.array([arm.friction.torque(v) for v in nu[:, 2:]])
                    if arm.friction.active else 0.0)
        extra.update(contact_series(coupled, q, nu, applied + friction))
        extra["arm_contact_normal"] = extra["contact_normal"]
    periods = slice(0, max(n - 1, 0))
    log = ArmLog(t=t, q=q[:, 5:], v=nu[:, 2:], tau=applied[periods],
                 tau_command=tau_command[periods],
                 saturated=np.abs(tau_command[periods]) > limit, wrist_wrench=wrench[periods])
    return Trajectory(t=t, q=q_model, nu=nu_model, u=u, extra=extra), log


def contact_series(model: HoopPoleModel, q: np.ndarray, nu: np.ndarray,
                   u: np.ndarray) -> dict[str, np.ndarray]:
    """contact_normal [N] and contact_friction_ratio per row, as hoop-offline records them."""
    normal = np.empty(len(q))
    friction = np.empty(len(q))
    for i in range(len(q)):
        wrench = model.contact_wrench(q[i], nu[i], model.forward_dynamics(q[i], nu[i], u[i]))
        normal[i], friction[i] = wrench.normal, wrench.friction_ratio
    return {"contact_normal": normal, "contact_friction_ratio": friction}


def summarize_run(run: GraphRun, model: HoopPoleModel, gamma_dot_d: float, z_od: float,
                  stop_reason: str, extra_keys: Iterable[str] = ()) -> dict:
    """summary.json of hoop-offline for a graph run: hoop_core.report.metrics.summarize,
    with the real-time factor hoop_sim measured, plus the given keys of hoop_sim's final
    diagnostics (as numbers)."""
    run.trajectory.stop_reason = stop_reason
    sim = run.status.get("hoop_sim", NodeStatus(0, ""))
    summary = summarize(run.trajectory, model.params, model.pole_dofs, gamma_dot_d, z_od,
                        realtime_factor=sim.number("real_time_factor_mean"))
    for key in extra_keys:
        summary[key] = sim.number(key)
    return summary


def arm_summary(run: GraphRun) -> dict[str, object]:
    """The arm's figures of an arm run (JSON-ready): `ArmLoopRun.arm_figures` (per joint
    the peak |tau| / limit, applied and demanded, |qdot| / limit, the least margin to a
    position limit [rad], the saturated periods; the manipulability range; the shaping's
    saturation counts), the residuals z [m] and alpha3 [rad] the model does not control,
    and the saturated periods hoop_sim counted (its last diagnostics)."""
    sim = run.status.get("hoop_sim", NodeStatus(0, ""))
    summary = run.arm.arm_section()
    summary["sim_saturated_steps"] = sim.number("arm_saturated_steps")
    return summary


def capture_section(run: GraphRun, duration: float | None, gamma_dot_d: float, z_od: float
                    ) -> dict[str, object]:
    """The `capture` section of summary.json: SPEC §8's verdict on the run's true state
    (`hoop_core.report.capture.capture_verdict`, as hoop-offline's; the contact series of
    `GraphRun.read`) for the targets gamma_dot_d [rad/s], z_od [m], over the `duration`
    [s] hoop_sim was to run (None, until stopped: the run's own length), with the cold
    start of hoop_control's last diagnostics: `cold_start_ticks` held and
    `law_start_time` [s] (NaN without a cold start). The trajectory's stop_reason must be
    set (`summarize_run`)."""
    t = run.trajectory.t
    end = float(t[-1]) if t.size else 0.0
    section = capture_verdict(run.trajectory, end if duration is None else duration, z_od,
                              gamma_dot_d)
    control = run.status.get("hoop_control", NodeStatus(0, ""))
    section["cold_start_ticks"] = control.number("cold_start_ticks")
    section["law_start_time"] = control.number("law_start_time")
    return section


def estimation_errors(bag: str | Path, tail: float = TAIL_ERRORS) -> dict[str, object]:
    """/hoop/contact_state minus /hoop/contact_state_truth paired by stamp: the number of
    pairs, the first estimate's time [s] and, per contact coordinate, the RMS error of the
    position ([rad] or [m]; angles wrapped) and of the rate ([rad/s], [m/s]; `<name>_rate`),
    over the whole run (`_rms`) and over its last `tail` seconds (`_tail_rms`, the window
    of the convergence metrics; hoop_core.report.metrics.estimation_rms)."""
    series: dict[str, dict[int, object]] = {HOOP_CONTACT_STATE: {}, HOOP_CONTACT_STATE_TRUTH: {}}
    for item in iter_messages(bag, list(series)):
        series[item.topic].setdefault(stamp_ns(item.message.header.stamp), item.message)
    est, truth = series[HOOP_CONTACT_STATE], series[HOOP_CONTACT_STATE_TRUTH]
    stamps = sorted(set(est) & set(truth))
    n = len(CONTACT_COORDS)

    def diff(field_name: str) -> np.ndarray:
        rows = [np.subtract(getattr(est[s], field_name), getattr(truth[s], field_name))
                for s in stamps]
        return np.array([r if r.size == n else np.full(n, np.nan) for r in rows]).reshape(-1, n)

    position = diff("position")
    position[:, list(ANGLE_INDICES)] = wrap_angle(position[:, list(ANGLE_INDICES)])
    t = np.array(stamps, dtype=float) / NS_PER_S
    return {"pairs": len(stamps), "first_estimate_time": float(t[0]) if t.size else math.nan,
            **estimation_rms(t, position, CONTACT_COORDS, tail),
            **estimation_rms(t, diff("velocity"), [f"{c}_rate" for c in CONTACT_COORDS], tail)}
