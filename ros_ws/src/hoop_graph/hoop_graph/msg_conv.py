"""ROS messages <-> numpy for the hoop graph (SPEC §6): the one conversion module that
hoop_sim, hoop_control, hoop_vision_emu and hoop_bringup share.

Conventions: arrays are float64; times are integer nanoseconds of sim time (a
builtin_interfaces/Time, exact for every control tick k T when T is a whole number of
ns); poses are (R, p) with R a 3x3 rotation matrix from the body frame to `world` and p
the body origin in `world` [m]. A float64 survives the CDR round trip exactly, so
whatever one node publishes the next one reads back bit for bit.

Topic names and QoS are in `hoop_graph.contract`.
"""

from __future__ import annotations

import array
import math
from collections.abc import Sequence

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Pose, PoseStamped, PoseWithCovarianceStamped, WrenchStamped
from sensor_msgs.msg import JointState

from hoop_graph.contract import WORLD_FRAME

NS_PER_S = 1_000_000_000

# /hoop/pose_estimate for an exposure without a pose (frame dropped, PnP failed):
# covariance[0] = NO_ESTIMATE (a variance cannot be negative), covariance[1] = the reason's
# code, every other field zero / identity; stamped with the exposure as a pose would be.
NO_ESTIMATE = -1.0
NO_ESTIMATE_CODES = {"dropped": 1.0, "pnp_failed": 2.0}


class MessageError(ValueError):
    """A message that does not fit the graph contract; `reason` names the kind (names, size,
    non_finite, off_grid, ...: the key its drops are counted under, hoop_graph.input_guard)."""

    def __init__(self, message: str, reason: str = "invalid") -> None:
        super().__init__(message)
        self.reason = reason


# ---- times ------------------------------------------------------------------------------
def stamp(time_ns: int) -> Time:
    """builtin_interfaces/Time of a time [ns] (non-negative)."""
    sec, nanosec = divmod(int(time_ns), NS_PER_S)
    return Time(sec=sec, nanosec=nanosec)


def set_stamp(time: Time, time_ns: int) -> Time:
    """Set a builtin_interfaces/Time to a time [ns] (non-negative), in place; returns it."""
    time.sec, time.nanosec = divmod(int(time_ns), NS_PER_S)
    return time


def stamp_ns(time: Time) -> int:
    """Time [ns] of a builtin_interfaces/Time."""
    return time.sec * NS_PER_S + time.nanosec


def period_ns(period_s: float, name: str) -> int:
    """A period [s] as a whole number of ns; raises ValueError if it is not one."""
    ns = round(period_s * NS_PER_S)
    if ns <= 0 or abs(ns - period_s * NS_PER_S) > 1e-3:
        raise ValueError(f"{name} = {period_s} s is not a positive whole number of ns")
    return ns


# ---- joint states -------------------------------------------------------------------------
def float64_array(values: np.ndarray) -> array.array:
    """A float64[] message field's value from a numpy array, by its bytes: no Python list
    (rclpy checks every element of a list it is given; an array('d') it takes as is)."""
    return array.array("d", np.ascontiguousarray(values, dtype=np.float64).tobytes())


def joint_state(
    time_ns: int,
    names: Sequence[str],
    position: np.ndarray | None = None,
    velocity: np.ndarray | None = None,
    effort: np.ndarray | None = None,
    out: JointState | None = None,
) -> JointState:
    """A JointState stamped time_ns [ns] with the given arrays (in the order of names).
    out: a message this function built before for the same names and fields, refilled in
    place (a publisher's message reused tick after tick: rclpy serializes on publish)."""
    msg = out
    if msg is None:
        msg = JointState()
        msg.name = list(names)
    set_stamp(msg.header.stamp, time_ns)
    if position is not None:
        msg.position = float64_array(position)
    if velocity is not None:
        msg.velocity = float64_array(velocity)
    if effort is not None:
        msg.effort = float64_array(effort)
    return msg


def joint_arrays(
    msg: JointState, names: Sequence[str], fields: Sequence[str], topic: str
) -> list[np.ndarray]:
    """The arrays `fields` (position, velocity, effort) of msg, ordered as names.

    The message must name exactly these joints (in any order) and carry finite values of
    the right size in each requested field; raises MessageError naming the topic.
    """
    got = list(msg.name)
    if got == list(names):
        order = None
    else:
        if sorted(got) != sorted(names):
            raise MessageError(f"{topic}: joint names {got}, expected {list(names)}", "names")
        order = [got.index(n) for n in names]
    arrays = []
    for field in fields:
        values = np.array(getattr(msg, field), dtype=float)
        if values.shape != (len(names),):
            raise MessageError(
                f"{topic}: {field} has {values.size} values for {len(names)} joints", "size"
            )
        if not np.isfinite(values).all():
            raise MessageError(f"{topic}: non-finite {field} {values.tolist()}", "non_finite")
        arrays.append(values if order is None else values[order])
    return arrays


# ---- poses ------------------------------------------------------------------------------------
def quaternion_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (x, y, z, w), w >= 0, of a rotation matrix (Shepperd's method)."""
    trace = R[0, 0] + R[1, 1] + R[2, 2]
    if trace > 0.0:
        s = 2.0 * math.sqrt(1.0 + trace)
        q = [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s]
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = [0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s, (R[2, 1] - R[1, 2]) / s]
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = [(R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s, (R[0, 2] - R[2, 0]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = [(R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s, (R[1, 0] - R[0, 1]) / s]
    quat = np.array(q)
    quat /= np.linalg.norm(quat)
    return -quat if quat[3] < 0.0 else quat


def matrix_from_quaternion(quat: np.ndarray) -> np.ndarray:
    """Rotation matrix of a quaternion (x, y, z, w) (normalized first)."""
    x, y, z, w = np.asarray(quat, dtype=float) / np.linalg.norm(quat)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def fill_pose(pose: Pose, R: np.ndarray, p: np.ndarray) -> Pose:
    """Set a geometry_msgs/Pose from (R, p); returns it."""
    pose.position.x, pose.position.y, pose.position.z = np.asarray(p, dtype=float).tolist()
    o = pose.orientation
    o.x, o.y, o.z, o.w = quaternion_from_matrix(R).tolist()
    return pose


UNIT_QUATERNION_TOLERANCE = 1e-3  # | |quat| - 1 | accepted (publishers send unit ones)


def pose_arrays(pose: Pose) -> tuple[np.ndarray, np.ndarray]:
    """(R, p) of a geometry_msgs/Pose; raises MessageError on non-finite values
    (`non_finite`) or a quaternion that is not a unit one (`not_unit`)."""
    p = np.array([pose.position.x, pose.position.y, pose.position.z])
    o = pose.orientation
    quat = np.array([o.x, o.y, o.z, o.w])
    if not (np.isfinite(p).all() and np.isfinite(quat).all()):
        raise MessageError(f"invalid pose: position {p.tolist()}, quaternion {quat.tolist()}",
                           "non_finite")
    if not abs(math.sqrt(sum(v * v for v in quat.tolist())) - 1.0) <= UNIT_QUATERNION_TOLERANCE:
        raise MessageError(f"invalid pose: quaternion {quat.tolist()} is not a unit one",
                           "not_unit")
    return matrix_from_quaternion(quat), p


def pose_stamped(time_ns: int, R: np.ndarray, p: np.ndarray,
                 out: PoseStamped | None = None) -> PoseStamped:
    """PoseStamped in `world` stamped time_ns [ns]; out: one this function built before,
    refilled in place (as `joint_state`'s)."""
    msg = out
    if msg is None:
        msg = PoseStamped()
        msg.header.frame_id = WORLD_FRAME
    set_stamp(msg.header.stamp, time_ns)
    fill_pose(msg.pose, R, p)
    return msg


def pose_with_covariance(
    time_ns: int, R: np.ndarray, p: np.ndarray, covariance: np.ndarray
) -> PoseWithCovarianceStamped:
    """PoseWithCovarianceStamped in `world`; covariance 6x6 over (x, y, z, rot x, y, z)
    [m^2, rad^2], the rotation part about the world axes as in REP 103 / geometry_msgs."""
    msg = PoseWithCovarianceStamped()
    msg.header.stamp = stamp(time_ns)
    msg.header.frame_id = WORLD_FRAME
    fill_pose(msg.pose.pose, R, p)
    msg.pose.covariance = np.asarray(covariance, dtype=float).reshape(36).tolist()
    return msg


def no_estimate(time_ns: int, reason: str) -> PoseWithCovarianceStamped:
    """The /hoop/pose_estimate message "no estimate for the exposure at time_ns [ns]",
    reason one of NO_ESTIMATE_CODES."""
    msg = pose_with_covariance(time_ns, np.eye(3), np.zeros(3), np.zeros(36))
    msg.pose.covariance[0] = NO_ESTIMATE
    msg.pose.covariance[1] = NO_ESTIMATE_CODES[reason]
    return msg


def pose_estimate_arrays(
    msg: PoseWithCovarianceStamped, topic: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(R, p, covariance (6, 6)) of a pose estimate, or None for a no-estimate message;
    raises MessageError (naming the topic) on an invalid pose or covariance."""
    covariance = np.array(msg.pose.covariance, dtype=float)
    if covariance.size == 36 and covariance[0] == NO_ESTIMATE:
        return None
    if covariance.size != 36 or not np.isfinite(covariance).all():
        raise MessageError(f"{topic}: covariance must be 36 finite values")
    covariance = covariance.reshape(6, 6)
    if (np.diag(covariance) <= 0.0).any():
        raise MessageError(f"{topic}: covariance has non-positive variances "
                           f"{np.diag(covariance).tolist()}")
    try:
        R, p = pose_arrays(msg.pose.pose)
    except MessageError as exc:
        raise MessageError(f"{topic}: {exc}") from None
    return R, p, covariance


# ---- wrenches ---------------------------------------------------------------------------------
def wrench_stamped(time_ns: int, wrench: np.ndarray,
                   out: WrenchStamped | None = None) -> WrenchStamped:
    """WrenchStamped of a wrench [force [N]; moment [N m]] (6) stamped time_ns [ns], frame
    `world`: the world's axes; the reference point is the publisher's to document (the
    wrist F/T reading /pole/wrist_wrench: the moment about the pole's centre of mass).
    out: one this function built before, refilled in place (as `joint_state`'s)."""
    msg = out
    if msg is None:
        msg = WrenchStamped()
        msg.header.frame_id = WORLD_FRAME
    set_stamp(msg.header.stamp, time_ns)
    f, m = msg.wrench.force, msg.wrench.torque
    f.x, f.y, f.z, m.x, m.y, m.z = np.asarray(wrench, dtype=float).tolist()
    return msg


def wrench_array(msg: WrenchStamped, topic: str) -> np.ndarray:
    """[force; moment] (6) of a WrenchStamped in `world`; raises MessageError on another
    frame or non-finite values."""
    if msg.header.frame_id != WORLD_FRAME:
        raise MessageError(f"{topic}: frame {msg.header.frame_id!r}, expected {WORLD_FRAME!r}",
                           "frame")
    f, m = msg.wrench.force, msg.wrench.torque
    wrench = np.array([f.x, f.y, f.z, m.x, m.y, m.z])
    if not np.isfinite(wrench).all():
        raise MessageError(f"{topic}: non-finite wrench {wrench.tolist()}", "non_finite")
    return wrench
