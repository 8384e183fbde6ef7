"""A graph run read back from its bag: the true state, the commands and the nodes' final
diagnostics, as a hoop_core Trajectory and the summary.json of hoop-offline.

Rows are the control ticks that have all three of /pole/joint_states,
/hoop/contact_state_truth and /pole/effort_cmd (paired by stamp), so a run that a
controller error ends has the same rows as hoop_core.closed_loop.run_closed_loop:
q = [truth position (q_c), pole position (q_p)], nu = [truth velocity[:2], pole
velocity], u = effort, t = k T with k = stamp / T (exactly the offline loop's times).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hoop_bringup.bag.reader import iter_messages
from hoop_control.msg_conv import (
    DIAGNOSTICS,
    HOOP_CONTACT_STATE_TRUTH,
    NS_PER_S,
    POLE_EFFORT_CMD,
    POLE_JOINT_STATES,
    stamp_ns,
)
from hoop_core.integrate import Trajectory
from hoop_core.model import HoopPoleModel
from hoop_core.report.metrics import summarize


@dataclass(frozen=True)
class NodeStatus:
    """One node's last /diagnostics status: level (0 OK, 1 WARN, 2 ERROR), message, values."""

    level: int
    message: str
    values: dict[str, str] = field(default_factory=dict)

    @staticmethod
    def of(msg: object) -> dict[str, NodeStatus]:
        """The statuses of a DiagnosticArray by name (levels as ints)."""
        return {s.name: NodeStatus(ord(s.level), s.message, {kv.key: kv.value for kv in s.values})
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
    and the last diagnostics status of each node."""

    trajectory: Trajectory
    stamps_ns: np.ndarray
    status: dict[str, NodeStatus]

    @classmethod
    def read(cls, bag: str | Path, model: HoopPoleModel, control_period: float,
             with_contact: bool = True) -> GraphRun:
        """Read a bag. with_contact: add the contact normal force [N] and friction ratio per
        row (hoop-offline's contact_normal, contact_friction_ratio), from the model."""
        names = {POLE_JOINT_STATES: list(model.pole_names), POLE_EFFORT_CMD: list(model.pole_names)}
        series: dict[str, dict[int, object]] = {
            POLE_JOINT_STATES: {}, HOOP_CONTACT_STATE_TRUTH: {}, POLE_EFFORT_CMD: {}}
        status: dict[str, NodeStatus] = {}
        for item in iter_messages(bag, [*series, DIAGNOSTICS]):
            msg = item.message
            if item.topic == DIAGNOSTICS:
                status.update(NodeStatus.of(msg))
                continue
            if item.topic in names and list(msg.name) != names[item.topic]:
                raise ValueError(f"{bag}: {item.topic} names {list(msg.name)}, expected "
                                 f"{names[item.topic]}")
            series[item.topic][stamp_ns(msg.header.stamp)] = msg
        pole, truth, cmd = (series[t] for t in (POLE_JOINT_STATES, HOOP_CONTACT_STATE_TRUTH,
                                                 POLE_EFFORT_CMD))
        stamps = np.array(sorted(set(pole) & set(truth) & set(cmd)), dtype=np.int64)
        period_ns = round(control_period * NS_PER_S)
        m = model.m
        q = np.empty((stamps.size, 5 + m))
        nu = np.empty((stamps.size, 2 + m))
        u = np.empty((stamps.size, m))
        for i, s in enumerate(stamps.tolist()):
            q[i, :5], q[i, 5:] = truth[s].position, pole[s].position
            nu[i, :2], nu[i, 2:] = truth[s].velocity[:2], pole[s].velocity
            u[i] = cmd[s].effort
        t = (stamps // period_ns) * control_period
        extra = contact_series(model, q, nu, u) if with_contact else {}
        return cls(Trajectory(t=t, q=q, nu=nu, u=u, extra=extra), stamps, status)

    def stop_reason(self, sim_node: str = "hoop_sim") -> str | None:
        """The stop_reason that hoop_sim reported last, if any."""
        sim = self.status.get(sim_node)
        return None if sim is None else sim.values.get("stop_reason")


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
