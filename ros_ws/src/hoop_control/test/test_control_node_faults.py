"""hoop_control fed bad inputs by a test peer (issue #8): NaN values, wrong joint names,
wrong sizes, duplicated, out-of-order, off-grid and future stamps are dropped (never
used), counted per kind on /diagnostics, and the node keeps answering the good states;
a parameter change at run time is refused; a clock jumping back is counted."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from hoop_graph.contract import (
    CLOCK,
    DIAGNOSTICS,
    HOOP_CONTACT_STATE,
    HOOP_CONTACT_STATE_TRUTH,
    POLE_EFFORT_CMD,
    POLE_JOINT_STATES,
)
from hoop_graph.msg_conv import joint_state, stamp, stamp_ns
from hoop_graph.testing import GraphPeer, fresh_domain_id, start_node, stop_node, write_params
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from hoop_core import HoopPoleModel, Params
from hoop_core.params import CONTACT_COORDS
from hoop_core.scenario import initial_state

T_NS = 5_000_000
pytestmark = pytest.mark.slow


def _diagnostic_values(peer: GraphPeer) -> tuple[int | None, dict[str, str]]:
    """(level, key values) of hoop_control's latest diagnostics; (None, {}) before the
    first one arrives (diagnostics come at a wall-clock period: a fast test gets there
    first)."""
    status = [s for d in peer.received(DIAGNOSTICS) for s in d.status if s.name == "hoop_control"]
    if not status:
        return None, {}
    return status[-1].level, {kv.key: kv.value for kv in status[-1].values}


def _controller_peer(domain: int) -> GraphPeer:
    """A peer that plays hoop_sim (states, samples, /clock) and sees the outputs."""
    return GraphPeer(
        domain,
        subscribe={POLE_EFFORT_CMD: JointState, HOOP_CONTACT_STATE: JointState,
                   DIAGNOSTICS: DiagnosticArray},
        publish={POLE_JOINT_STATES: JointState, HOOP_CONTACT_STATE_TRUTH: JointState,
                 CLOCK: Clock},
    )


def test_bad_inputs_are_dropped_counted_and_never_used(tmp_path):
    domain = fresh_domain_id()
    peer = _controller_peer(domain)
    params = write_params(tmp_path / "params.yaml", {
        "wait_for_subscribers": "/pole/effort_cmd:1 /hoop/contact_state:1",
        "input_timeout": 30.0, "diagnostics_period": 0.1, "estimator": "truth_samples",
    })
    proc = start_node("hoop_control.control_node", params, domain)
    try:
        model = HoopPoleModel(Params.paper(), "xy_rxry")
        names = model.pole_names
        q, nu = initial_state(model)
        q_p, qp_dot = q[5:], nu[2:]
        assert peer.wait_matched(60.0), "hoop_control did not subscribe to its inputs"

        def pole(k: int, position=q_p, velocity=qp_dot, joint_names=names, t_ns=None):
            return joint_state(k * T_NS if t_ns is None else t_ns, joint_names, position,
                               velocity)

        def commands() -> int:
            return len(peer.received(POLE_EFFORT_CMD))

        # Bad hoop samples at the vision instant 0 first (never used), then the good one.
        bad_q = q[:5].copy()
        bad_q[2] = math.nan
        peer.publish(HOOP_CONTACT_STATE_TRUTH, joint_state(0, CONTACT_COORDS, bad_q, q[:5]))
        peer.publish(HOOP_CONTACT_STATE_TRUTH,
                     joint_state(0, CONTACT_COORDS[:4], q[:4], q[:4]))
        rates = model.qdot(q, nu)[:5]
        peer.publish(HOOP_CONTACT_STATE_TRUTH, joint_state(0, CONTACT_COORDS, q[:5], rates))
        peer.publish(POLE_JOINT_STATES, pole(0))
        assert peer.wait_for(lambda: commands() == 1, 10.0)
        # (the estimate is published after the command, on its own topic)
        assert peer.wait_for(lambda: len(peer.received(HOOP_CONTACT_STATE)) == 1, 5.0)
        # The estimate is the good sample: the bad ones were not used.
        estimate = peer.received(HOOP_CONTACT_STATE)[-1]
        assert np.array_equal(estimate.position, q[:5])

        bad = [
            pole(1, position=np.full(4, math.nan)),  # non-finite
            pole(1, joint_names=["x", "y", "alpha1", "spin"]),  # wrong names
            joint_state(T_NS, names, q_p[:3], qp_dot[:3]),  # wrong size
            pole(0),  # duplicate of tick 0
            pole(1, t_ns=T_NS + 1),  # off the control grid
            pole(500),  # 2.5 s ahead of the clock: from the future
        ]
        for msg in bad:
            peer.publish(POLE_JOINT_STATES, msg)
        peer.publish(POLE_JOINT_STATES, pole(1))
        peer.publish(POLE_JOINT_STATES, pole(2))
        assert peer.wait_for(lambda: commands() == 3, 10.0)
        peer.publish(POLE_JOINT_STATES, pole(1))  # out of order (after tick 2)
        peer.publish(POLE_JOINT_STATES, pole(3))
        assert peer.wait_for(lambda: commands() == 4, 10.0)
        assert [stamp_ns(c.header.stamp) for c in peer.received(POLE_EFFORT_CMD)] == [
            0, T_NS, 2 * T_NS, 3 * T_NS]
        assert all(np.isfinite(c.effort).all() for c in peer.received(POLE_EFFORT_CMD))

        expected = {
            f"dropped {HOOP_CONTACT_STATE_TRUTH} non_finite": "1",
            f"dropped {HOOP_CONTACT_STATE_TRUTH} names": "1",
            f"dropped {POLE_JOINT_STATES} non_finite": "1",
            f"dropped {POLE_JOINT_STATES} names": "1",
            f"dropped {POLE_JOINT_STATES} size": "1",
            f"dropped {POLE_JOINT_STATES} duplicate": "1",
            f"dropped {POLE_JOINT_STATES} off_grid": "1",
            f"dropped {POLE_JOINT_STATES} future": "1",
            f"dropped {POLE_JOINT_STATES} out_of_order": "1",
            "dropped_messages": "9",
        }

        def counted() -> bool:
            values = _diagnostic_values(peer)[1]
            return all(values.get(k) == v for k, v in expected.items())

        assert peer.wait_for(counted, 5.0), _diagnostic_values(peer)
        assert proc.poll() is None, "a bad message ended the node"

        # Parameters are read-only at run time: a change is refused with the reason.
        client = peer.node.create_client(SetParameters, "/hoop_control/set_parameters")
        assert client.wait_for_service(timeout_sec=10.0)
        request = SetParameters.Request(parameters=[ParameterMsg(
            name="z_od", value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                              double_value=0.1))])
        future = client.call_async(request)
        assert peer.wait_for(future.done, 10.0)
        (result,) = future.result().results
        assert not result.successful
        assert "read-only" in result.reason
        level, _ = _diagnostic_values(peer)
        assert level in (DiagnosticStatus.OK, DiagnosticStatus.WARN)

        # The clock jumps back (a bag looping): counted; a state from before the jump's
        # stream (more than 1 s back) is dropped as a clock jump.
        peer.publish(CLOCK, Clock(clock=stamp(2_000_000_000)))
        peer.publish(POLE_JOINT_STATES, pole(400))  # t = 2 s: accepted (waits for tick 4)
        time.sleep(0.3)
        peer.publish(CLOCK, Clock(clock=stamp(500_000_000)))
        peer.publish(POLE_JOINT_STATES, pole(5))

        def jumped() -> bool:
            values = _diagnostic_values(peer)[1]
            return (values.get("clock_jumps_back") == "1"
                    and values.get(f"dropped {POLE_JOINT_STATES} clock_jump") == "1")

        assert peer.wait_for(jumped, 5.0), _diagnostic_values(peer)
    finally:
        code, output = stop_node(proc)
        peer.close()
    assert code == 0, output
    assert "dropped a message" in output


@pytest.mark.wallclock
def test_pole_state_stale_in_realtime_goes_to_safe_hold(tmp_path):
    """Realtime, sim time from the peer: after 20 answered states the pole states stop
    while /clock goes on; past hold_after the controller reports a safe hold, and once
    states come again it commands the hold law (pole held at its last pose) instead of
    the hoop controller."""
    from hoop_core.control.safe_hold import SafeHold

    domain = fresh_domain_id()
    peer = _controller_peer(domain)
    params = write_params(tmp_path / "params.yaml", {
        "wait_for_subscribers": "/pole/effort_cmd:1 /hoop/contact_state:1", "mode": "realtime",
        "diagnostics_period": 0.1, "estimator": "truth_samples", "hold_after": 0.1,
    })
    proc = start_node("hoop_control.control_node", params, domain)
    try:
        model = HoopPoleModel(Params.paper(), "xy_rxry")
        q, nu = initial_state(model)
        rates = model.qdot(q, nu)[:5]
        assert peer.wait_matched(60.0), "hoop_control did not subscribe to its inputs"

        def commands() -> int:
            return len(peer.received(POLE_EFFORT_CMD))

        def tick(k: int, with_state: bool = True) -> None:
            if with_state:
                if k % 4 == 0:
                    peer.publish(HOOP_CONTACT_STATE_TRUTH,
                                 joint_state(k * T_NS, CONTACT_COORDS, q[:5], rates))
                peer.publish(POLE_JOINT_STATES,
                             joint_state(k * T_NS, model.pole_names, q[5:], nu[2:]))
            peer.publish(CLOCK, Clock(clock=stamp(k * T_NS)))

        for k in range(20):
            tick(k)
            assert peer.wait_for(lambda k=k: commands() == k + 1, 10.0), k
        for k in range(20, 60):  # 0.2 s of sim time without pole states
            tick(k, with_state=False)
            time.sleep(0.01)

        def holding() -> bool:
            status = [s for d in peer.received(DIAGNOSTICS) for s in d.status
                      if s.name == "hoop_control"]
            return bool(status) and status[-1].message.startswith("safe hold: no pole state")

        assert peer.wait_for(holding, 5.0)
        assert commands() == 20
        tick(60)
        assert peer.wait_for(lambda: commands() == 21, 10.0)
        assert peer.wait_for(lambda: stamp_ns(
            peer.received(HOOP_CONTACT_STATE)[-1].header.stamp) == 60 * T_NS, 5.0)
        command = peer.received(POLE_EFFORT_CMD)[-1]
        estimate = peer.received(HOOP_CONTACT_STATE)[-1]
        assert stamp_ns(command.header.stamp) == stamp_ns(estimate.header.stamp) == 60 * T_NS
        q_est = np.concatenate([estimate.position, q[5:]])
        nu_est = np.concatenate([estimate.velocity[:2], nu[2:]])
        hold = SafeHold(model, q[5:].copy(), "", 0.0, period=T_NS * 1e-9)  # the tick's
        assert np.allclose(command.effort, hold.u(q_est, nu_est, 60 * T_NS * 1e-9), rtol=0,
                           atol=1e-9)
    finally:
        code, output = stop_node(proc)
        peer.close()
    assert code == 0, output
    assert "safe hold from t =" in output
