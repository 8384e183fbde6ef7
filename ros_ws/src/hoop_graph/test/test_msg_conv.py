"""Message <-> numpy conversions of hoop_graph.msg_conv."""

from __future__ import annotations

import numpy as np
import pytest
from hoop_graph.msg_conv import (
    MessageError,
    joint_arrays,
    joint_state,
    matrix_from_quaternion,
    period_ns,
    pose_arrays,
    pose_stamped,
    quaternion_from_matrix,
    stamp,
    stamp_ns,
)
from scipy.spatial.transform import Rotation

NAMES = ("x", "y", "alpha1", "alpha2")


def test_stamps_are_exact_nanoseconds():
    for t_ns in (0, 5_000_000, 1_999_999_999, 123 * 1_000_000_000 + 7):
        assert stamp_ns(stamp(t_ns)) == t_ns
    assert period_ns(0.005, "T") == 5_000_000
    with pytest.raises(ValueError, match="T = 1e-10 s"):
        period_ns(1e-10, "T")


def test_joint_state_round_trip_reorders_by_name_and_checks():
    position, velocity = np.array([1.0, 2.0, 3.0, 4.0]), np.array([0.1, 0.2, 0.3, 0.4])
    msg = joint_state(5_000_000, NAMES, position, velocity)
    assert stamp_ns(msg.header.stamp) == 5_000_000
    got = joint_arrays(msg, NAMES, ("position", "velocity"), "/t")
    assert np.array_equal(got[0], position) and np.array_equal(got[1], velocity)
    swapped = joint_state(0, ("y", "x", "alpha1", "alpha2"), position, velocity)
    (p,) = joint_arrays(swapped, NAMES, ("position",), "/t")
    assert np.array_equal(p, [2.0, 1.0, 3.0, 4.0])
    with pytest.raises(MessageError, match="/t: joint names"):
        joint_arrays(joint_state(0, ("x", "y"), position[:2]), NAMES, ("position",), "/t")
    with pytest.raises(MessageError, match="effort has 0 values"):
        joint_arrays(msg, NAMES, ("effort",), "/t")
    bad = joint_state(0, NAMES, np.array([1.0, np.nan, 0.0, 0.0]))
    with pytest.raises(MessageError, match="non-finite position"):
        joint_arrays(bad, NAMES, ("position",), "/t")


def test_quaternions_and_poses():
    rng = np.random.default_rng(3)
    for R in [np.eye(3), np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]),
              np.diag([-1.0, -1.0, 1.0]), *Rotation.random(50, random_state=4).as_matrix()]:
        quat = quaternion_from_matrix(R)
        assert quat[3] >= 0.0 and np.isclose(np.linalg.norm(quat), 1.0)
        assert np.allclose(matrix_from_quaternion(quat), R, atol=1e-12)
        p = rng.normal(size=3)
        msg = pose_stamped(7, R, p)
        assert msg.header.frame_id == "world"
        R_back, p_back = pose_arrays(msg.pose)
        assert np.allclose(R_back, R, atol=1e-12) and np.array_equal(p_back, p)
    msg.pose.orientation.w = msg.pose.orientation.x = 0.0
    msg.pose.orientation.y = msg.pose.orientation.z = 0.0
    with pytest.raises(MessageError, match="invalid pose"):
        pose_arrays(msg.pose)
