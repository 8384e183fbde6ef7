"""Property-based tests (hypothesis) of what the nodes do with their inputs (issue #8):
the message conversions, the stamp checks and the parameter checks either return valid
values or raise their documented error; nothing else escapes and no NaN comes out."""

from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import Pose
from hoop_graph.input_guard import FUTURE, InputGuard, StampError
from hoop_graph.msg_conv import (
    MessageError,
    joint_arrays,
    joint_state,
    pose_arrays,
    quaternion_from_matrix,
)
from hoop_graph.params import ParameterError, ParamSpec
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.parameter import Parameter

NAMES = ("x", "y", "alpha1", "alpha2")
any_float = st.floats(allow_nan=True, allow_infinity=True, width=64)


@settings(max_examples=300, deadline=None)
@given(names=st.lists(st.sampled_from([*NAMES, "z", "spin", ""]), max_size=6),
       position=st.lists(any_float, max_size=6), velocity=st.lists(any_float, max_size=6))
def test_joint_arrays_returns_finite_arrays_in_order_or_raises(names, position, velocity):
    msg = joint_state(0, names)
    msg.position, msg.velocity = position, velocity
    try:
        q, v = joint_arrays(msg, NAMES, ("position", "velocity"), "/t")
    except MessageError as exc:
        assert exc.reason in ("names", "size", "non_finite")
        return
    assert sorted(names) == sorted(NAMES)
    for array, given_values in ((q, position), (v, velocity)):
        assert array.shape == (4,) and np.isfinite(array).all()
        assert [array[NAMES.index(n)] for n in names] == given_values  # reordered by name


@settings(max_examples=300, deadline=None)
@given(values=st.lists(any_float, min_size=7, max_size=7))
def test_pose_arrays_gives_a_rotation_or_raises(values):
    pose = Pose()
    (pose.position.x, pose.position.y, pose.position.z, pose.orientation.x,
     pose.orientation.y, pose.orientation.z, pose.orientation.w) = values
    try:
        R, p = pose_arrays(pose)
    except MessageError:
        return
    assert np.isfinite(p).all() and np.isfinite(R).all()
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-9) and math.isclose(
        np.linalg.det(R), 1.0, abs_tol=1e-9)
    quat = np.array(values[3:])
    q_back = quaternion_from_matrix(R)
    unit = quat / np.linalg.norm(quat)
    assert np.allclose(q_back, unit, atol=1e-6) or np.allclose(q_back, -unit, atol=1e-6)


@settings(max_examples=300, deadline=None)
@given(stamps=st.lists(st.tuples(st.sampled_from(["/a", "/b"]),
                                 st.integers(0, 5 * 10**9)), max_size=40),
       now_ns=st.integers(0, 5 * 10**9), tolerance=st.integers(0, 2 * 10**9))
def test_input_guard_accepts_an_increasing_stream_and_counts_the_rest(stamps, now_ns,
                                                                       tolerance):
    guard = InputGuard(log=lambda line: None)
    accepted: dict[str, list[int]] = {"/a": [], "/b": []}
    for topic, t_ns in stamps:
        try:
            accepted[topic].append(guard.accept_stamp(topic, t_ns, now_ns, tolerance))
        except StampError as exc:
            guard.drop(topic, exc)
            if exc.reason == FUTURE:
                assert t_ns > now_ns + tolerance
            else:
                assert accepted[topic] and t_ns <= accepted[topic][-1]
    for stream in accepted.values():
        assert all(b > a for a, b in zip(stream, stream[1:], strict=False))
        assert all(t <= now_ns + tolerance for t in stream)
    n_accepted = sum(len(s) for s in accepted.values())
    assert guard.total == len(stamps) - n_accepted
    assert guard.diagnostic_values()["dropped_messages"] == guard.total


SPECS = (
    ParamSpec("period", Parameter.Type.DOUBLE, "a period", "s", 1e-4, 1.0),
    ParamSpec("count", Parameter.Type.INTEGER, "a count", "", 0, 10),
    ParamSpec("mode", Parameter.Type.STRING, "a mode", choices=("a", "b")),
    ParamSpec("flag", Parameter.Type.BOOL, "a flag"),
)


@settings(max_examples=300, deadline=None)
@given(spec=st.sampled_from(SPECS),
       value=st.one_of(any_float, st.integers(-100, 100), st.booleans(), st.text(max_size=3),
                       st.none()))
def test_param_check_returns_an_allowed_value_or_names_the_parameter(spec, value):
    try:
        checked = spec.check(value)
    except ParameterError as exc:
        assert f"parameter '{spec.name}'" in str(exc)
        return
    if spec.type == Parameter.Type.DOUBLE:
        assert isinstance(checked, float) and spec.low <= checked <= spec.high
    elif spec.type == Parameter.Type.INTEGER:
        assert type(checked) is int and spec.low <= checked <= spec.high
    elif spec.type == Parameter.Type.STRING:
        assert checked in spec.choices
    else:
        assert type(checked) is bool
