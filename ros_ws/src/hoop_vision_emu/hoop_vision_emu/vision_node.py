"""``hoop_vision_emu``: the emulated 50 Hz camera and its pose estimator (issue #6).

At every vision instant (truth stamps on the vision_period grid) it emulates the camera
frame of the true hoop pose (/hoop/pose_truth) with the pole (/pole/pose_truth) hiding
what is behind it: hoop_core.vision.sensor.CameraPoseSensor projects the fiducials
(pinhole camera, points behind the camera, out of the image or behind the pole
dropped), adds seeded pixel noise, loses frames at drop_rate and in occlusion bursts
(burst_mean, burst_fraction) or a blackout (blackout_start, blackout_duration;
hoop_core.vision.occlusion), and runs PnP warm-started from the previous frame. It
publishes /hoop/pose_estimate stamped with the exposure:
the PnP pose with its covariance (ROS PoseWithCovariance order, world axes), or, for a
dropped frame or a failed PnP, the "no estimate" message (covariance[0] = -1,
covariance[1] the reason code; hoop_graph.msg_conv.no_estimate), so that every
exposure is announced and a lockstep consumer never waits forever.

Latency: a frame goes out when sim time reaches exposure + vision_latency, i.e. on the
first truth state at or after it (message-driven, so lockstep stays deterministic; in
realtime the same). The random stream depends only on the seed and the exposures: the
same seed gives the same frames, and the offline loop (hoop_core.estimation.
loop_estimators.CameraLoopEstimator) draws the same numbers. Frames exposed less than
the latency before the end of the run are never published.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from hoop_graph.contract import HOOP_POSE_ESTIMATE, HOOP_POSE_TRUTH, POLE_POSE_TRUTH
from hoop_graph.msg_conv import (
    MessageError,
    no_estimate,
    period_ns,
    pose_arrays,
    pose_with_covariance,
    stamp_ns,
)
from hoop_graph.node import ERROR, OK, WARN, GraphNode, run_node
from hoop_graph.params import (
    ARM_SCENARIO_SPEC,
    PLANT_SPEC,
    VISION_LATENCY_SPEC,
    VISION_PERIOD_SPEC,
    ParameterError,
    ParamSpec,
    hoop_params,
)
from rclpy.parameter import Parameter

from hoop_core.model import HoopPoleModel
from hoop_core.params import Params
from hoop_core.scenario import initial_state
from hoop_core.vision.sensor import CameraConfig, PoseFrame

NODE_NAME = "hoop_vision_emu"
WARMUP_FRAMES = 5  # dry frames before the start (`warm_up`)
_D = Parameter.Type.DOUBLE
_I = Parameter.Type.INTEGER

MARKER_OFFSET_SPEC = ParamSpec(
    "marker_offset", _D, "distinct marker's offset out of the ring plane along the hoop axis "
    "z_h (non-zero)", "m", -0.5, 0.5)
SPECS = (
    PLANT_SPEC,  # the hoop's size: Table I's, or the arm scenario's
    ARM_SCENARIO_SPEC,
    VISION_PERIOD_SPEC,
    VISION_LATENCY_SPEC,
    ParamSpec("pixel_noise", _D, "standard deviation of the pixel noise, per image axis",
              "px", 0.0, 100.0),
    ParamSpec("drop_rate", _D, "probability that a frame is lost", "", 0.0, 1.0),
    ParamSpec("burst_mean", _D, "mean duration of an occlusion burst (Gilbert-Elliott)", "s",
              1e-3, 60.0),
    ParamSpec("burst_fraction", _D, "fraction of the time occluded by bursts (0: none)", "",
              0.0, 0.99),
    ParamSpec("blackout_start", _D, "start of a single camera outage (sim time)", "s", 0.0,
              1e6),
    ParamSpec("blackout_duration", _D, "length of the single outage (0: none)", "s", 0.0,
              1e6),
    ParamSpec("seed", _I, "seed of the camera's pixel noise, frame drops and occlusions", "",
              0, 2**31 - 1),
    ParamSpec("fiducials", _I, "fiducial points on the ring (plus one distinct marker)", "",
              4, 256),
    MARKER_OFFSET_SPEC,
    ParamSpec("camera_width", _I, "image width", "px", 16, 100000),
    ParamSpec("camera_height", _I, "image height", "px", 16, 100000),
    ParamSpec("camera_hfov", _D, "horizontal field of view", "deg", 1.0, 179.0),
    *(ParamSpec(f"camera_{axis}", _D, f"camera optical centre, world {axis}", "m", -100.0,
                100.0) for axis in "xyz"),
    *(ParamSpec(f"camera_target_{axis}", _D, f"point the camera looks at, world {axis}", "m",
                -100.0, 100.0) for axis in "xyz"),
)


@dataclass(frozen=True)
class VisionSettings:
    """The checked parameters of hoop_vision_emu (ROS-free: the launcher checks with it
    too): the frame period [ns], the latency [ns], the camera and the hoop-pole
    parameters (Table I, or the arm scenario's with plant talos_arm)."""

    frame_ns: int
    latency_ns: int
    camera: CameraConfig
    params: Params

    @classmethod
    def from_params(cls, values: dict) -> VisionSettings:
        """Settings from checked parameter values; raises ParameterError (ValueError)."""
        try:
            frame_ns = period_ns(values["vision_period"], "vision_period")
        except ValueError as exc:
            raise VISION_PERIOD_SPEC.error(str(exc)) from None
        if values["marker_offset"] == 0.0:
            raise MARKER_OFFSET_SPEC.error("0 puts the marker in the ring plane")
        camera = CameraConfig(
            width=values["camera_width"], height=values["camera_height"],
            hfov=values["camera_hfov"],
            position=tuple(values[f"camera_{a}"] for a in "xyz"),
            target=tuple(values[f"camera_target_{a}"] for a in "xyz"),
            fiducials=values["fiducials"], marker_offset=values["marker_offset"],
            pixel_noise=values["pixel_noise"], drop_rate=values["drop_rate"],
            latency=values["vision_latency"], burst_mean=values["burst_mean"],
            burst_fraction=values["burst_fraction"], blackout_start=values["blackout_start"],
            blackout_duration=values["blackout_duration"])
        params = hoop_params(values)
        try:
            camera.emulator(params)
            camera.occlusion()
        except ValueError as exc:  # e.g. looking straight down, or at its own position
            raise ParameterError(f"camera parameters: {exc}") from None
        return cls(frame_ns, round(values["vision_latency"] * 1e9), camera, params)


class VisionNode(GraphNode):
    """The vision emulator node (module docstring)."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME, SPECS)
        s = VisionSettings.from_params(self.params)
        self._frame_ns, self._latency_ns = s.frame_ns, s.latency_ns
        self.sensor = s.camera.sensor(s.params, self.params["seed"])
        took = warm_up(s, self.params["seed"])
        self.get_logger().info(f"warm-up: {WARMUP_FRAMES} dry frames in {took * 1e3:.0f} ms")
        self._pub = self.graph_publisher(PoseWithCovarianceStamped, HOOP_POSE_ESTIMATE)
        # Truth poses by stamp until both of a tick are in; frames waiting for their time.
        self._hoop: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._pole: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._pending: list[tuple[int, PoseFrame]] = []
        self._published = 0
        self._window = (self.steady_ns(), 0, 0, 0)  # wall ns, published, dropped, failures
        self._visible: list[int] = []
        self._pnp_ns: list[int] = []
        self._last_exposure_ns: int | None = None
        self.start_when_subscribed(self._subscribe)

    def _subscribe(self) -> None:
        self.graph_subscription(PoseStamped, HOOP_POSE_TRUTH,
                                lambda msg: self._on_truth(msg, HOOP_POSE_TRUTH, self._hoop))
        self.graph_subscription(PoseStamped, POLE_POSE_TRUTH,
                                lambda msg: self._on_truth(msg, POLE_POSE_TRUTH, self._pole))

    def _on_truth(self, msg: PoseStamped, topic: str,
                  store: dict[int, tuple[np.ndarray, np.ndarray]]) -> None:
        if self.exit_code is not None:
            return
        try:
            pose = pose_arrays(msg.pose)
            t_ns = self.inputs.accept_stamp(topic, stamp_ns(msg.header.stamp),
                                            now_ns=self.clock_ns())
        except MessageError as exc:
            self.drop(topic, exc)
            return
        store[t_ns] = pose
        if t_ns in self._hoop and t_ns in self._pole:
            self._tick(t_ns)

    def _tick(self, t_ns: int) -> None:
        """Both truth poses of t_ns are in: expose if it is a vision instant, then publish
        the frames whose time has come."""
        hoop, pole = self._hoop.pop(t_ns), self._pole.pop(t_ns)
        for store in (self._hoop, self._pole):  # a tick never completed is not waited for
            for stale in [s for s in store if s < t_ns]:
                del store[stale]
        if t_ns % self._frame_ns == 0:
            started = time.perf_counter_ns()
            frame = self.sensor.frame(*hoop, *pole, t_ns * 1e-9)
            self._pnp_ns.append(time.perf_counter_ns() - started)
            if frame.visible:
                self._visible.append(frame.visible)
            self._pending.append((t_ns, frame))
            self._last_exposure_ns = t_ns
        while self._pending and self._pending[0][0] + self._latency_ns <= t_ns:
            exposure_ns, frame = self._pending.pop(0)
            self._pub.publish(
                pose_with_covariance(exposure_ns, frame.R_wh, frame.o_h, frame.covariance)
                if frame.ok else no_estimate(exposure_ns, frame.status))
            self._published += 1

    def diagnostic_status(self) -> tuple[bytes, str, dict[str, object]]:
        s = self.sensor
        now = self.steady_ns()
        wall_ns, published, dropped, failures = self._window
        window_s = (now - wall_ns) * 1e-9
        values: dict[str, object] = {
            "frames": s.frames, "published": self._published, "pending": len(self._pending),
            "dropped": s.dropped, "pnp_failures": s.pnp_failures,
            "frame_rate_hz": (self._published - published) / window_s if window_s > 0 else 0.0,
            "pixel_noise": s.emulator.pixel_noise, "drop_rate": s.emulator.drop_probability,
            "occluded": s.occluded,
            "latency": self._latency_ns * 1e-9,
            "last_exposure_time": -1.0 if self._last_exposure_ns is None
            else self._last_exposure_ns * 1e-9,
        }
        if self._visible:
            values.update(visible_min=min(self._visible),
                          visible_mean=float(np.mean(self._visible)))
        if self._pnp_ns:
            values["frame_time_ms_mean"] = float(np.mean(self._pnp_ns)) * 1e-6
        self._visible, self._pnp_ns = [], []
        self._window = (now, self._published, s.dropped, s.pnp_failures)
        if self.exit_code not in (None, 0):
            return ERROR, self.error_message, values
        if not s.frames:
            return OK, "waiting for poses", values
        if s.pnp_failures > failures:
            return WARN, f"PnP failed on {s.pnp_failures - failures} frames lately", values
        return OK, "publishing", values


def warm_up(settings: VisionSettings, seed: int, frames: int = WARMUP_FRAMES) -> float:
    """Dry frames of the hoop at the paper's start on a spare sensor (its own random
    numbers and PnP start: the run's frames are untouched), their messages built, before
    the node starts: the first runs of the projection, PnP and message code off the clock
    (issue #16: in a real-time run of the ideal pole the first frame took 49 ms and the
    camera was 0.24-0.44 s behind over its first seconds, 5 ms per frame later). Returns
    the wall time taken [s]."""
    model = HoopPoleModel(settings.params, "xy_rxry")
    q, _ = initial_state(model)
    poses = (*model.hoop_pose_world(q), *model.pole_pose_world(q))
    sensor = settings.camera.sensor(settings.params, seed)
    started = time.perf_counter()
    for i in range(frames):
        exposure_ns = i * settings.frame_ns
        frame = sensor.frame(*poses, exposure_ns * 1e-9)
        if frame.ok:
            pose_with_covariance(exposure_ns, frame.R_wh, frame.o_h, frame.covariance)
        else:
            no_estimate(exposure_ns, frame.status)
    return time.perf_counter() - started


def main(argv: Sequence[str] | None = None) -> int:
    """``ros2 run hoop_vision_emu hoop_vision_emu [--ros-args ...]``; returns the exit code."""
    return run_node(VisionNode, "hoop_vision_emu", argv)


if __name__ == "__main__":
    sys.exit(main())
