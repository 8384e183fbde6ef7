"""``hoop_vision_emu``: emulated hoop measurements at the vision rate (50 Hz).

For now (the camera model is a later issue) it republishes /hoop/pose_truth at the vision
instants (stamps on the vision_period grid) as /hoop/pose_estimate, stamped with the
exposure time (the truth stamp), with a fixed diagonal covariance (position_stddev^2,
orientation_stddev^2; rotation about the world axes). With `noise` on, it adds Gaussian
errors of those standard deviations, drawn from a generator seeded by `seed` (the same
seed gives the same frames). Message-driven in both clock modes.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

import numpy as np
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from rclpy.parameter import Parameter
from scipy.spatial.transform import Rotation

from hoop_control.msg_conv import (
    HOOP_POSE_ESTIMATE,
    HOOP_POSE_TRUTH,
    MessageError,
    fill_pose,
    period_ns,
    pose_arrays,
    stamp_ns,
)
from hoop_control.node_support import (
    ERROR,
    OK,
    VISION_PERIOD_SPEC,
    GraphNode,
    ParamSpec,
    run_node,
)

NODE_NAME = "hoop_vision_emu"

SPECS = (
    VISION_PERIOD_SPEC,
    ParamSpec("position_stddev", Parameter.Type.DOUBLE,
              "standard deviation of the hoop centre measurement", "m", 0.0, 1.0),
    ParamSpec("orientation_stddev", Parameter.Type.DOUBLE,
              "standard deviation of the hoop orientation measurement", "rad", 0.0, 3.14),
    ParamSpec("noise", Parameter.Type.BOOL,
              "add Gaussian measurement errors (else the truth, with the covariance)"),
    ParamSpec("seed", Parameter.Type.INTEGER, "seed of the measurement noise", "",
              0, 2**31 - 1),
)


class VisionNode(GraphNode):
    """The vision emulator node (module docstring)."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME, SPECS)
        p = self.params
        try:
            self._frame_ns = period_ns(p["vision_period"], "vision_period")
        except ValueError as exc:
            raise VISION_PERIOD_SPEC.error(str(exc)) from None
        self._sigma_p, self._sigma_o = p["position_stddev"], p["orientation_stddev"]
        self._covariance = np.diag([self._sigma_p**2] * 3 + [self._sigma_o**2] * 3).reshape(36)
        self._noise = p["noise"]
        self._rng = np.random.default_rng(p["seed"])
        self._pub = self.graph_publisher(PoseWithCovarianceStamped, HOOP_POSE_ESTIMATE)
        self._frames = 0
        self._window_frames = 0
        self._window_ns = self.steady_ns()
        self._last_frame_ns: int | None = None
        self.start_when_subscribed(
            lambda: self.graph_subscription(PoseStamped, HOOP_POSE_TRUTH, self._on_truth)
        )

    def _on_truth(self, msg: PoseStamped) -> None:
        t_ns = stamp_ns(msg.header.stamp)
        if t_ns % self._frame_ns:
            return  # between two exposures
        out = PoseWithCovarianceStamped()
        out.header = msg.header
        if self._noise:
            try:
                R, p = pose_arrays(msg.pose)
            except MessageError as exc:
                self.fail(f"{HOOP_POSE_TRUTH}: {exc}")
                return
            dp = self._rng.normal(0.0, self._sigma_p, 3)
            dR = Rotation.from_rotvec(self._rng.normal(0.0, self._sigma_o, 3)).as_matrix()
            fill_pose(out.pose.pose, dR @ R, p + dp)
        else:
            out.pose.pose = msg.pose
        out.pose.covariance = self._covariance.tolist()
        self._pub.publish(out)
        self._frames += 1
        self._window_frames += 1
        self._last_frame_ns = t_ns

    def diagnostic_status(self) -> tuple[bytes, str, dict[str, object]]:
        now = self.steady_ns()
        window_s = (now - self._window_ns) * 1e-9
        values: dict[str, object] = {
            "frames": self._frames,
            "frame_rate_hz": self._window_frames / window_s if window_s > 0 else 0.0,
            "noise": self._noise,
            "last_exposure_time": -1.0 if self._last_frame_ns is None
            else self._last_frame_ns * 1e-9,
        }
        self._window_ns, self._window_frames = now, 0
        if self.exit_code not in (None, 0):
            return ERROR, self.error_message, values
        return OK, "publishing" if self._frames else "waiting for poses", values


def main(argv: Sequence[str] | None = None) -> int:
    """``ros2 run hoop_vision_emu hoop_vision_emu [--ros-args ...]``; returns the exit code."""
    return run_node(VisionNode, "hoop_vision_emu", argv)


if __name__ == "__main__":
    sys.exit(main())
