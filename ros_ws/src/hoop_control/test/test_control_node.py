"""hoop_control alone (a process), driven by a test peer: each state (with the hoop sample
at vision instants) answered by a command of its stamp, equal to hoop_core's controller
and estimator run in the test; a missing sample ends it with the topic named."""

from __future__ import annotations

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseWithCovarianceStamped
from hoop_graph.contract import (
    DIAGNOSTICS,
    HOOP_CONTACT_STATE,
    HOOP_CONTACT_STATE_TRUTH,
    HOOP_POSE_ESTIMATE,
    POLE_EFFORT_CMD,
    POLE_JOINT_STATES,
)
from hoop_graph.msg_conv import (
    joint_state,
    no_estimate,
    pose_estimate_arrays,
    pose_with_covariance,
    stamp_ns,
)
from hoop_graph.testing import GraphPeer, fresh_domain_id, start_node, stop_node, write_params
from sensor_msgs.msg import JointState

from hoop_core import HoopPoleModel, Params
from hoop_core.control.controller import ControllerConfig, HoopController, paper_gamma_dot_d
from hoop_core.estimation.estimators import CameraEstimator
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
        "estimator": "truth_samples",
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


def test_camera_mode_holds_waits_for_due_frames_and_counts_them(tmp_path):
    """estimator camera, 10 ms latency: ticks 0-1 hold u = 0 (no frame due yet); tick 2
    waits for the frame exposed at 0, which has no rates: u = 0 is held until the frame
    exposed at 4 is in (tick 6), then the node commands as the ROS-free estimator and
    the controller do; a duplicate and a "no estimate" frame are counted."""
    domain = fresh_domain_id()
    peer = GraphPeer(
        domain,
        subscribe={POLE_EFFORT_CMD: JointState, HOOP_CONTACT_STATE: JointState,
                   DIAGNOSTICS: DiagnosticArray},
        publish={POLE_JOINT_STATES: JointState, HOOP_POSE_ESTIMATE: PoseWithCovarianceStamped},
    )
    params = write_params(tmp_path / "params.yaml", {
        "wait_for_subscribers": "/pole/effort_cmd:1 /hoop/contact_state:1",
        "diagnostics_period": 0.2, "estimator": "camera", "vision_latency": 0.01,
    })
    proc = start_node("hoop_control.control_node", params, domain)
    try:
        model = HoopPoleModel(Params.paper(), "xy_rxry")
        p = model.params
        controller = HoopController(model, ControllerConfig.preset(
            "default", paper_gamma_dot_d(p.r_p, p.l_h), 0.3))
        estimator = CameraEstimator(model, T, 4, 0.01)
        assert peer.wait_matched(60.0), "hoop_control did not subscribe to its inputs"
        q, _ = initial_state(model)
        frame = pose_with_covariance(0, *model.hoop_pose_world(q),
                                     np.diag([1e-8] * 3 + [1e-6] * 3))
        q_p, qp_dot = np.zeros(4), np.zeros(4)
        last, applied = None, np.zeros(4)
        for k in range(9):
            peer.publish(POLE_JOINT_STATES, joint_state(k * T_NS, model.pole_names, q_p, qp_dot))
            estimator.pole(k, q_p)
            if k == 2:  # the frame of exposure 0 is due: no command without it
                assert not peer.wait_for(lambda: len(peer.received(POLE_EFFORT_CMD)) == 3, 1.0)
                peer.publish(HOOP_POSE_ESTIMATE, frame)
                peer.publish(HOOP_POSE_ESTIMATE, frame)  # twice
                estimator.frame(0, pose_estimate_arrays(frame, HOOP_POSE_ESTIMATE))
            if k == 6:
                later = pose_with_covariance(4 * T_NS, *model.hoop_pose_world(q),
                                             np.diag([1e-8] * 3 + [1e-6] * 3))
                peer.publish(HOOP_POSE_ESTIMATE, later)
                estimator.frame(4, pose_estimate_arrays(later, HOOP_POSE_ESTIMATE))
            if k == 8:
                peer.publish(HOOP_POSE_ESTIMATE, no_estimate(8 * T_NS, "dropped"))
                estimator.frame(8, None)
            assert peer.wait_for(lambda k=k: len(peer.received(POLE_EFFORT_CMD)) == k + 1, 10.0)
            cmd = peer.received(POLE_EFFORT_CMD)[-1]
            # the previous tick's input, u = 0 while holding (the estimator predicts with it)
            estimate = estimator.step(k, np.zeros(2) if last is None else last.v_p,
                                      None if k == 0 else (applied, q_p, qp_dot))
            applied = np.array(cmd.effort)
            if estimate is None:
                assert k < 6 and np.array_equal(cmd.effort, np.zeros(4))
                continue
            last = controller.step(k * T, np.concatenate([estimate.q_c, q_p]),
                                   np.concatenate([estimate.nu_h, qp_dot]))
            assert np.array_equal(cmd.effort, last.u), k
        assert last is not None  # commanded from tick 6 on
        assert peer.wait_for(lambda: len(peer.received(HOOP_CONTACT_STATE)) == 3, 5.0)

        def counted() -> dict[str, str]:
            statuses = [st for d in peer.received(DIAGNOSTICS) for st in d.status
                        if st.name == "hoop_control"]
            return {kv.key: kv.value for kv in statuses[-1].values} if statuses else {}

        assert peer.wait_for(lambda: counted().get("frames_no_estimate") == "1", 5.0)
        values = counted()
        assert values["frames_duplicates"] == "1" and values["frames_fused"] == "2"
        assert values["hold_ticks"] == "6" and values["estimator"] == "camera"
    finally:
        stop_node(proc)
        peer.close()
