"""hoop_control alone (a process), driven by a test peer: each state (with the hoop sample
at vision instants) answered by a command of its stamp, equal to hoop_core's controller
and estimator run in the test; a missing sample ends it with the topic named."""

from __future__ import annotations

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from sensor_msgs.msg import JointState

from hoop_control.msg_conv import (
    DIAGNOSTICS,
    HOOP_CONTACT_STATE,
    HOOP_CONTACT_STATE_TRUTH,
    POLE_EFFORT_CMD,
    POLE_JOINT_STATES,
    joint_state,
    stamp_ns,
)
from hoop_control.testing import GraphPeer, fresh_domain_id, start_node, stop_node, write_params
from hoop_core import HoopPoleModel, Params
from hoop_core.control.controller import ControllerConfig, HoopController, paper_gamma_dot_d
from hoop_core.estimation.hoop_propagator import HoopStatePropagator
from hoop_core.params import CONTACT_COORDS
from hoop_core.scenario import initial_state

T, T_NS = 0.005, 5_000_000
INPUT_TIMEOUT = 1.5
pytestmark = pytest.mark.slow


def test_commands_match_the_core_and_a_missing_sample_ends_the_node(tmp_path):
    domain = fresh_domain_id()
    peer = GraphPeer(
        domain,
        subscribe={POLE_EFFORT_CMD: JointState, HOOP_CONTACT_STATE: JointState,
                   DIAGNOSTICS: DiagnosticArray},
        publish={POLE_JOINT_STATES: JointState, HOOP_CONTACT_STATE_TRUTH: JointState},
    )
    params = write_params(tmp_path / "params.yaml", {
        "wait_for_subscribers": "/pole/effort_cmd:1 /hoop/contact_state:1",
        "input_timeout": INPUT_TIMEOUT, "diagnostics_period": 0.2,
    })
    proc = start_node("hoop_control.control_node", params, domain)
    try:
        model = HoopPoleModel(Params.paper(), "xy_rxry")
        p = model.params
        controller = HoopController(model, ControllerConfig.preset(
            "default", paper_gamma_dot_d(p.r_p, p.l_h), 0.3))
        estimator = HoopStatePropagator(p)
        assert peer.wait_matched(60.0), "hoop_control did not subscribe to its inputs"

        q, nu = initial_state(model)
        rng = np.random.default_rng(1)
        v_p = None
        for k in range(4):  # tick 0 is a vision instant, 1-3 are not
            q_p, qp_dot = rng.normal(0.0, 0.01, 4), rng.normal(0.0, 0.01, 4)
            if k == 0:
                peer.publish(HOOP_CONTACT_STATE_TRUTH, joint_state(
                    0, CONTACT_COORDS, q[:5], model.qdot(q, nu)[:5]))
                estimator.correct(q[:5], nu[:2])
            else:
                estimator.predict(T, v_p)
            peer.publish(POLE_JOINT_STATES, joint_state(k * T_NS, model.pole_names, q_p, qp_dot))
            assert peer.wait_for(lambda k=k: len(peer.received(POLE_EFFORT_CMD)) == k + 1, 10.0)
            cmd = peer.received(POLE_EFFORT_CMD)[-1]
            assert stamp_ns(cmd.header.stamp) == k * T_NS
            assert list(cmd.name) == list(model.pole_names)
            assert len(cmd.effort) == 4 and np.isfinite(cmd.effort).all()
            out = controller.step(k * T, np.concatenate([estimator.q_c, q_p]),
                                  np.concatenate([estimator.nu_h, qp_dot]))
            assert np.array_equal(cmd.effort, out.u)
            v_p = out.v_p
            assert peer.wait_for(lambda k=k: len(peer.received(HOOP_CONTACT_STATE)) == k + 1, 5.0)
            estimate = peer.received(HOOP_CONTACT_STATE)[-1]
            assert stamp_ns(estimate.header.stamp) == k * T_NS
            assert list(estimate.name) == list(CONTACT_COORDS)
            assert np.array_equal(estimate.position, estimator.q_c)

        # Tick 4 is a vision instant: without its hoop sample there is no command, and
        # after input_timeout the node ends, naming the missing input.
        peer.publish(POLE_JOINT_STATES, joint_state(4 * T_NS, model.pole_names, q_p, qp_dot))
        proc.wait(INPUT_TIMEOUT + 10.0)
        code, output = stop_node(proc)
        assert code == 1, output
        assert len(peer.received(POLE_EFFORT_CMD)) == 4
        assert "no /hoop/contact_state_truth for t = 0.020 s" in output
        errors = [s for d in peer.received(DIAGNOSTICS) for s in d.status
                  if s.name == "hoop_control" and s.level == DiagnosticStatus.ERROR]
        assert errors and "/hoop/contact_state_truth" in errors[-1].message
    finally:
        stop_node(proc)
        peer.close()


def test_camera_estimator_is_not_implemented_yet(tmp_path):
    params = write_params(tmp_path / "params.yaml", {"estimator": "camera"})
    code, output = stop_node(start_node("hoop_control.control_node", params, fresh_domain_id()),
                             timeout=60.0, interrupt=False)
    assert code == 2
    assert "parameter 'estimator': camera is not implemented yet" in output
