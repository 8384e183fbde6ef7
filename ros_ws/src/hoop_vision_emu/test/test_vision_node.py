"""hoop_vision_emu alone (a process), driven by a test peer with the truth poses of a
closed-loop run: one message per exposure (vision instant), published when sim time
reaches exposure + latency, stamped with the exposure; the PnP pose near the truth with
its covariance; dropped frames announced as "no estimate"; the same seed, the same
frames, as the core's sensor gives them."""

from __future__ import annotations

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from hoop_graph.contract import HOOP_POSE_ESTIMATE, HOOP_POSE_TRUTH, POLE_POSE_TRUTH
from hoop_graph.msg_conv import NO_ESTIMATE, pose_estimate_arrays, pose_stamped, stamp_ns
from hoop_graph.testing import GraphPeer, fresh_domain_id, start_node, stop_node, write_params

from hoop_core import HoopPoleModel, Params
from hoop_core.scenario import initial_state
from hoop_core.vision.sensor import CameraConfig, CameraPoseSensor

T_NS, FRAME_NS = 5_000_000, 20_000_000
TICKS = 21  # ticks 0..20: exposures at 0, 4, ..., 20
pytestmark = pytest.mark.slow


def truth_poses() -> list[tuple[tuple, tuple]]:
    """(hoop pose, pole pose) of ticks 0..TICKS-1 of a spinning hoop (initial state moved
    on by its rates)."""
    model = HoopPoleModel(Params.paper(), "xy_rxry")
    q0, nu0 = initial_state(model)
    poses = []
    for k in range(TICKS):
        q = q0 + model.qdot(q0, nu0) * k * 0.005
        poses.append((model.hoop_pose_world(q), model.pole_pose_world(q)))
    return poses


def run_frames(tmp_path, extra: dict, upto: int = TICKS) -> list[PoseWithCovarianceStamped]:
    """Feed the truth poses of ticks 0..upto-1 to a fresh node; its estimates, in order."""
    domain = fresh_domain_id()
    peer = GraphPeer(domain, subscribe={HOOP_POSE_ESTIMATE: PoseWithCovarianceStamped},
                     publish={HOOP_POSE_TRUTH: PoseStamped, POLE_POSE_TRUTH: PoseStamped})
    params = write_params(tmp_path / "params.yaml", {
        "wait_for_subscribers": "/hoop/pose_estimate:1", **extra})
    proc = start_node("hoop_vision_emu.vision_node", params, domain)
    latency_ns = round(extra.get("vision_latency", 0.01) * 1e9)
    expected = len([e for e in range(0, upto * T_NS, FRAME_NS) if e + latency_ns < upto * T_NS])
    try:
        assert peer.wait_matched(60.0)
        for k, (hoop, pole) in enumerate(truth_poses()[:upto]):
            peer.publish(POLE_POSE_TRUTH, pose_stamped(k * T_NS, *pole))  # any order
            peer.publish(HOOP_POSE_TRUTH, pose_stamped(k * T_NS, *hoop))
            if k < upto - 1:  # nothing goes out before its time
                due = len([e for e in range(0, (k + 1) * T_NS, FRAME_NS)
                           if e + latency_ns <= k * T_NS])
                assert peer.wait_for(
                    lambda n=due: len(peer.received(HOOP_POSE_ESTIMATE)) >= n, 10.0)
        assert peer.wait_for(lambda: len(peer.received(HOOP_POSE_ESTIMATE)) == expected, 10.0)
        return peer.received(HOOP_POSE_ESTIMATE)
    finally:
        stop_node(proc)
        peer.close()


def test_frames_stamped_with_the_exposure_after_the_latency_near_the_truth(tmp_path):
    estimates = run_frames(tmp_path, {"vision_latency": 0.01, "seed": 4})
    # Exposure 20 ms (tick 4) is due at tick 6 ... exposure 100 ms at 110 ms: never.
    expected = [0, 20_000_000, 40_000_000, 60_000_000, 80_000_000]
    assert [stamp_ns(e.header.stamp) for e in estimates] == expected
    poses = truth_poses()
    for estimate in estimates:
        R, p, covariance = pose_estimate_arrays(estimate, HOOP_POSE_ESTIMATE)
        (R_true, p_true), _ = poses[stamp_ns(estimate.header.stamp) // T_NS]
        error = p - p_true
        sigma = np.sqrt(np.diag(covariance)[:3])
        assert estimate.header.frame_id == "world"
        assert 0.0 < np.abs(error).max() < 5e-3 and (np.abs(error) < 6 * sigma).all()
        angle = np.arccos(np.clip((np.trace(R @ R_true.T) - 1) / 2, -1, 1))
        assert angle < 0.02
    # The core's sensor with the same seed gives these poses.
    sensor = CameraPoseSensor(CameraConfig().emulator(Params.paper()),
                              np.random.default_rng(4))
    for estimate in estimates:
        (hoop, pole) = poses[stamp_ns(estimate.header.stamp) // T_NS]
        frame = sensor.frame(*hoop, *pole, stamp_ns(estimate.header.stamp) * 1e-9)
        got = pose_estimate_arrays(estimate, HOOP_POSE_ESTIMATE)
        assert np.allclose(got[1], frame.o_h, atol=1e-9)
        assert np.allclose(got[2], frame.covariance, rtol=1e-6)


def test_zero_latency_and_seeded_drops_announced_as_no_estimate(tmp_path):
    extra = {"vision_latency": 0.0, "drop_rate": 0.5, "seed": 11}
    runs = [run_frames(tmp_path, extra) for _ in range(2)]
    assert runs[0] == runs[1]  # the same seed, the same frames and drops
    estimates = runs[0]
    assert [stamp_ns(e.header.stamp) for e in estimates] == list(range(0, 101_000_000,
                                                                     FRAME_NS))
    none = [e for e in estimates if e.pose.covariance[0] == NO_ESTIMATE]
    assert 0 < len(none) < len(estimates)
    for e in none:
        assert pose_estimate_arrays(e, HOOP_POSE_ESTIMATE) is None
        assert e.pose.covariance[1] == 1.0  # reason: dropped
    different = run_frames(tmp_path, {**extra, "seed": 12})
    assert different != estimates
