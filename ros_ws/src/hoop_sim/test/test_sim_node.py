"""hoop_sim alone (a process), driven by a test peer: its first state on every topic,
exactly one tick per command in lockstep, the command timeout, a bad parameter."""

from __future__ import annotations

import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from hoop_graph.contract import (
    CLOCK,
    DIAGNOSTICS,
    HOOP_CONTACT_STATE_TRUTH,
    HOOP_MARKERS,
    HOOP_POSE_TRUTH,
    POLE_EFFORT_CMD,
    POLE_JOINT_STATES,
)
from hoop_graph.msg_conv import joint_state, pose_arrays, stamp_ns
from hoop_graph.testing import GraphPeer, fresh_domain_id, start_node, stop_node, write_params
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker, MarkerArray

from hoop_core import HoopPoleModel, Params
from hoop_core.params import CONTACT_COORDS
from hoop_core.plant import PLANT_DT, ModelPlant
from hoop_core.scenario import initial_state

T_NS = 5_000_000
COMMAND_TIMEOUT = 1.5
pytestmark = pytest.mark.slow


@pytest.fixture
def sim(tmp_path):
    """A lockstep hoop_sim and a peer that sees all its topics and sends the commands."""
    domain = fresh_domain_id()
    peer = GraphPeer(
        domain,
        subscribe={POLE_JOINT_STATES: JointState, HOOP_CONTACT_STATE_TRUTH: JointState,
                   HOOP_POSE_TRUTH: PoseStamped, HOOP_MARKERS: MarkerArray, CLOCK: Clock,
                   DIAGNOSTICS: DiagnosticArray},
        publish={POLE_EFFORT_CMD: JointState},
    )
    params = write_params(tmp_path / "params.yaml", {
        "wait_for_subscribers": "/pole/joint_states:1 /hoop/contact_state_truth:1 "
                                "/hoop/pose_truth:1 /hoop/markers:1",
        "command_timeout": COMMAND_TIMEOUT, "duration": 1.0, "diagnostics_period": 0.2,
    })
    proc = start_node("hoop_sim.sim_node", params, domain)
    yield peer, proc
    stop_node(proc)
    peer.close()


def test_first_state_then_one_tick_per_command_then_timeout(sim):
    peer, proc = sim
    model = HoopPoleModel(Params.paper(), "xy_rxry")
    q, nu = initial_state(model)
    first_state = (POLE_JOINT_STATES, HOOP_CONTACT_STATE_TRUTH, HOOP_POSE_TRUTH, CLOCK)
    assert peer.wait_for(lambda: all(peer.received(t) for t in first_state), 60.0), \
        "no first state"
    assert peer.wait_matched(10.0)

    # The first state, at t = 0, on every topic.
    (pole,) = peer.received(POLE_JOINT_STATES)
    assert stamp_ns(pole.header.stamp) == 0
    assert list(pole.name) == list(model.pole_names)
    assert np.array_equal(pole.position, q[5:]) and np.array_equal(pole.velocity, nu[2:])
    (truth,) = peer.received(HOOP_CONTACT_STATE_TRUTH)
    assert list(truth.name) == list(CONTACT_COORDS)
    assert np.array_equal(truth.position, q[:5])
    assert np.array_equal(truth.velocity, model.qdot(q, nu)[:5])
    (pose,) = peer.received(HOOP_POSE_TRUTH)
    R, o_h = model.hoop_pose_world(q)
    R_msg, p_msg = pose_arrays(pose.pose)
    assert pose.header.frame_id == "world"
    assert np.allclose(p_msg, o_h, atol=1e-12) and np.allclose(R_msg, R, atol=1e-12)
    assert not peer.received(HOOP_MARKERS)  # half a marker period after the frames
    assert stamp_ns(peer.received(CLOCK)[0].clock) == 0

    time.sleep(0.5)
    assert len(peer.received(POLE_JOINT_STATES)) == 1, "advanced without a command"

    # One tick per command, exactly the plant of hoop_core.
    plant = ModelPlant(model, PLANT_DT)  # hoop_sim's default plant_dt
    plant.reset(q, nu)
    for k in range(3):
        u = np.array([10.0, -5.0, 1.0, 0.5]) * (k + 1)
        peer.publish(POLE_EFFORT_CMD, joint_state(k * T_NS, model.pole_names, effort=u))
        assert peer.wait_for(lambda k=k: all(  # one message per tick on each topic
            len(peer.received(topic)) == k + 2
            for topic in (POLE_JOINT_STATES, HOOP_CONTACT_STATE_TRUTH, CLOCK)), 10.0)
        step = plant.advance(u, 0.005)
        state = peer.received(POLE_JOINT_STATES)[-1]
        assert stamp_ns(state.header.stamp) == (k + 1) * T_NS
        assert np.array_equal(state.position, step.q[5:])
        assert np.array_equal(peer.received(HOOP_CONTACT_STATE_TRUTH)[-1].position, step.q[:5])
        assert stamp_ns(peer.received(CLOCK)[-1].clock) == (k + 1) * T_NS
    # The markers of tick 2 (marker_period 0.02 s: every 4th tick, 2 after the frames'),
    # once its state went out.
    assert peer.wait_for(lambda: peer.received(HOOP_MARKERS), 10.0)
    (markers,) = peer.received(HOOP_MARKERS)
    assert [m.type for m in markers.markers] == [Marker.CYLINDER, Marker.LINE_STRIP,
                                                 Marker.SPHERE]
    assert all(m.header.frame_id == "world" for m in markers.markers)
    assert {stamp_ns(m.header.stamp) for m in markers.markers} == {2 * T_NS}
    # A stale command (an old stamp) does not advance the plant.
    peer.publish(POLE_EFFORT_CMD, joint_state(0, model.pole_names, effort=np.zeros(4)))
    time.sleep(0.3)
    assert len(peer.received(POLE_JOINT_STATES)) == 4

    # No command for t = 0.015 s: the sim gives up after command_timeout, naming the input.
    proc.wait(COMMAND_TIMEOUT + 10.0)
    code, output = stop_node(proc)
    assert code == 1, output
    assert "no /pole/effort_cmd for t = 0.015 s" in output
    errors = [s for d in peer.received(DIAGNOSTICS) for s in d.status
              if s.name == "hoop_sim" and s.level == DiagnosticStatus.ERROR]
    assert errors and "/pole/effort_cmd" in errors[-1].message


def test_bad_parameter_fails_at_start_naming_it(tmp_path):
    params = write_params(tmp_path / "params.yaml", {"control_period": -0.005})
    code, output = stop_node(start_node("hoop_sim.sim_node", params, fresh_domain_id()),
                             timeout=60.0, interrupt=False)
    assert code == 2
    assert "parameter 'control_period'" in output and "out of range" in output
