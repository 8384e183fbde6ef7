"""hoop_vision_emu alone (a process), driven by a test peer: one estimate per vision
instant, stamped with the exposure, the truth pose with the configured covariance; with
noise on, seeded errors of the configured size."""

from __future__ import annotations

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from scipy.spatial.transform import Rotation

from hoop_control.msg_conv import (
    HOOP_POSE_ESTIMATE,
    HOOP_POSE_TRUTH,
    pose_arrays,
    pose_stamped,
    stamp_ns,
)
from hoop_control.testing import GraphPeer, fresh_domain_id, start_node, stop_node, write_params

T_NS, FRAME_NS = 5_000_000, 20_000_000
pytestmark = pytest.mark.slow


def run_frames(tmp_path, extra: dict) -> tuple[list, list]:
    """Feed 13 truth poses (ticks 0..12) to a fresh node; (truth poses, estimates)."""
    domain = fresh_domain_id()
    peer = GraphPeer(domain, subscribe={HOOP_POSE_ESTIMATE: PoseWithCovarianceStamped},
                     publish={HOOP_POSE_TRUTH: PoseStamped})
    params = write_params(tmp_path / "params.yaml", {
        "wait_for_subscribers": "/hoop/pose_estimate:1", "position_stddev": 0.002,
        "orientation_stddev": 0.02, **extra})
    proc = start_node("hoop_vision_emu.vision_node", params, domain)
    try:
        assert peer.wait_matched(60.0)
        rng = np.random.default_rng(0)
        truths = []
        for k in range(13):
            R = Rotation.from_rotvec(rng.normal(0.0, 0.3, 3)).as_matrix()
            truths.append(pose_stamped(k * T_NS, R, rng.normal(0.0, 0.1, 3)))
            peer.publish(HOOP_POSE_TRUTH, truths[-1])
        assert peer.wait_for(lambda: len(peer.received(HOOP_POSE_ESTIMATE)) == 4, 10.0)
        return truths, peer.received(HOOP_POSE_ESTIMATE)
    finally:
        stop_node(proc)
        peer.close()


def test_one_estimate_per_vision_instant_with_the_truth_and_covariance(tmp_path):
    truths, estimates = run_frames(tmp_path, {"noise": False})
    assert [stamp_ns(e.header.stamp) for e in estimates] == [0, FRAME_NS, 2 * FRAME_NS,
                                                              3 * FRAME_NS]
    for estimate in estimates:
        truth = truths[stamp_ns(estimate.header.stamp) // T_NS]
        assert estimate.header.frame_id == "world"
        assert estimate.pose.pose == truth.pose
        assert np.allclose(np.reshape(estimate.pose.covariance, (6, 6)),
                           np.diag([0.002**2] * 3 + [0.02**2] * 3))


def test_noise_is_seeded_and_of_the_configured_size(tmp_path):
    runs = [run_frames(tmp_path, {"noise": True, "seed": 5}) for _ in range(2)]
    assert runs[0][1] == runs[1][1]  # the same seed, the same frames
    truths, estimates = runs[0]
    for estimate in estimates:
        R_t, p_t = pose_arrays(truths[stamp_ns(estimate.header.stamp) // T_NS].pose)
        R_e, p_e = pose_arrays(estimate.pose.pose)
        assert 0.0 < np.linalg.norm(p_e - p_t) < 6 * 0.002 * np.sqrt(3)
        angle = Rotation.from_matrix(R_e @ R_t.T).magnitude()
        assert 0.0 < angle < 6 * 0.02 * np.sqrt(3)
