"""hoop_control in real time on the camera when the camera's first frames are late (issue
#16: the node waited for them without bound, sent 2 commands in 3.8 s and the plant ran
on u = 0): a command for every state the peer's /clock passes, u = 0 until the late frames
give the first estimate, then the law; the late frames are fused and counted."""

from __future__ import annotations

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseWithCovarianceStamped
from hoop_graph.contract import (
    CLOCK,
    DIAGNOSTICS,
    HOOP_CONTACT_STATE,
    HOOP_POSE_ESTIMATE,
    POLE_EFFORT_CMD,
    POLE_JOINT_STATES,
)
from hoop_graph.msg_conv import joint_state, pose_with_covariance, stamp, stamp_ns
from hoop_graph.testing import GraphPeer, fresh_domain_id, start_node, stop_node, write_params
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from hoop_core import HoopPoleModel, Params
from hoop_core.scenario import initial_state

T_NS = 5_000_000
TICKS, LATE_AT = 60, 44  # the frames exposed at 36 and 40 come at tick 44 (due 38, 42)
pytestmark = pytest.mark.slow


def test_realtime_camera_commands_every_tick_while_its_first_frames_are_late(tmp_path):
    domain = fresh_domain_id()
    peer = GraphPeer(
        domain,
        subscribe={POLE_EFFORT_CMD: JointState, HOOP_CONTACT_STATE: JointState,
                   DIAGNOSTICS: DiagnosticArray},
        publish={POLE_JOINT_STATES: JointState, HOOP_POSE_ESTIMATE: PoseWithCovarianceStamped,
                 CLOCK: Clock},
    )
    params = write_params(tmp_path / "params.yaml", {
        "wait_for_subscribers": "/pole/effort_cmd:1 /hoop/contact_state:1", "mode": "realtime",
        "diagnostics_period": 0.1, "estimator": "camera", "vision_latency": 0.01,
        "warmup_ticks": 0,
    })
    proc = start_node("hoop_control.control_node", params, domain)
    try:
        model = HoopPoleModel(Params.paper(), "xy_rxry")
        q, _ = initial_state(model)
        q_p, qp_dot = np.zeros(4), np.zeros(4)
        assert peer.wait_matched(60.0), "hoop_control did not subscribe to its inputs"

        def stamps() -> list[int]:
            return [stamp_ns(m.header.stamp) // T_NS for m in peer.received(POLE_EFFORT_CMD)]

        for k in range(TICKS):
            if k == LATE_AT:
                for k_e in (36, 40):
                    peer.publish(HOOP_POSE_ESTIMATE, pose_with_covariance(
                        k_e * T_NS, *model.hoop_pose_world(q), np.diag([1e-8] * 3 + [1e-6] * 3)))
            peer.publish(POLE_JOINT_STATES, joint_state(k * T_NS, model.pole_names, q_p, qp_dot))
            peer.publish(CLOCK, Clock(clock=stamp(k * T_NS)))
            # The state is computed on its input or at the latest by the watchdog at the
            # next /clock (if the clock was taken before the state); without the bounded
            # wait no command after tick 1.
            assert peer.wait_for(lambda k=k: stamps() and stamps()[-1] >= k - 1, 10.0), (
                k, stamps()[-3:])
        ticks = stamps()
        assert ticks == sorted(set(ticks)) and len(ticks) >= TICKS - 10, ticks
        commands = {t: np.array(m.effort) for t, m in zip(ticks, peer.received(POLE_EFFORT_CMD),
                                                          strict=True)}
        assert all((u == 0.0).all() for t, u in commands.items() if t < LATE_AT)
        assert peer.wait_for(lambda: bool(peer.received(HOOP_CONTACT_STATE)), 5.0)
        first = stamp_ns(peer.received(HOOP_CONTACT_STATE)[0].header.stamp) // T_NS
        assert LATE_AT <= first <= LATE_AT + 2, first
        assert np.isfinite(commands[max(ticks)]).all() and (commands[max(ticks)] != 0.0).any()

        def values() -> dict[str, str]:
            status = [s for d in peer.received(DIAGNOSTICS) for s in d.status
                      if s.name == "hoop_control"]
            return {kv.key: kv.value for kv in status[-1].values} if status else {}

        assert peer.wait_for(lambda: values().get("frames_fused") == "2", 5.0), values()
        assert values()["frames_late"] == "2" and int(values()["frames_missing"]) >= 9
    finally:
        code, output = stop_node(proc)
        peer.close()
    assert code == 0, output
