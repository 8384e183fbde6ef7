"""A pinhole camera watching fiducial points on the hoop, with occlusion by the pole.

Frames: w the world (z up); c the camera's optical frame (OpenCV convention: z_c along
the optical axis, x_c to the right in the image, y_c down), placed by (R_wc, t_wc): R_wc
maps camera-frame vectors to the world and t_wc is the optical centre in the world [m];
h the hoop body frame of `hoop_core.model.HoopPoleModel.hoop_pose_world` (z_h its axis);
p the pole frame. Pixel coordinates (u, v) [px]: u = fx X/Z + cx, v = fy Y/Z + cy with
(X, Y, Z) in the camera frame, the image spanning 0 <= u < width, 0 <= v < height.

Randomness (pixel noise, frame drops) comes only from the numpy Generator passed in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hoop_core.params import Params

_SEGMENT_EPS = 1e-9  # fraction of the line of sight treated as the point itself


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics: focal lengths fx, fy and principal point cx, cy [px]; image size
    width x height [px]."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    def __post_init__(self) -> None:
        for name in ("fx", "fy", "cx", "cy"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"camera intrinsic {name} must be finite")
        if self.fx <= 0.0 or self.fy <= 0.0:
            raise ValueError(f"focal lengths must be positive, got fx={self.fx}, fy={self.fy}")
        if self.width <= 0 or self.height <= 0:
            raise ValueError(f"image size must be positive, got {self.width} x {self.height}")

    @classmethod
    def from_fov(
        cls, width: int = 1280, height: int = 960, hfov: float = math.radians(60.0)
    ) -> CameraIntrinsics:
        """Square pixels, principal point at the image centre, horizontal field of view hfov
        [rad]."""
        if not 0.0 < hfov < math.pi:
            raise ValueError(f"hfov must lie in (0, pi), got {hfov}")
        f = 0.5 * width / math.tan(0.5 * hfov)
        return cls(f, f, 0.5 * width, 0.5 * height, width, height)


def look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray | None = None) -> np.ndarray:
    """R_wc of a camera at `eye` looking at `target` (world [m]), image 'up' towards `up`
    (default world z)."""
    up = np.array([0.0, 0.0, 1.0]) if up is None else np.asarray(up, dtype=float)
    z = np.asarray(target, dtype=float) - np.asarray(eye, dtype=float)
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    norm = np.linalg.norm(x)
    if norm < 1e-9:
        raise ValueError("look_at: the viewing direction is parallel to `up`")
    x /= norm
    return np.column_stack([x, np.cross(z, x), z])


@dataclass(frozen=True)
class Cylinder:
    """A solid cylinder (the pole): axis z of the frame (R_wo, o) [m], centred at o, of
    radius and length [m]."""

    R_wo: np.ndarray
    o: np.ndarray
    radius: float
    length: float

    def blocks(self, start: np.ndarray, ends: np.ndarray) -> np.ndarray:
        """Mask (n,): the segment from `start` (3,) to each of `ends` (n, 3) (world) passes
        through the cylinder before reaching its end point."""
        a = (np.asarray(start, dtype=float) - self.o) @ self.R_wo  # in the cylinder frame
        d = (np.asarray(ends, dtype=float) - self.o) @ self.R_wo - a
        # |(a + s d)_xy|^2 <= r^2: A s^2 + B s + C <= 0.
        A = d[:, 0] ** 2 + d[:, 1] ** 2
        B = 2.0 * (a[0] * d[:, 0] + a[1] * d[:, 1])
        C = a[0] ** 2 + a[1] ** 2 - self.radius**2
        disc = B**2 - 4.0 * A * C
        hit = (disc > 0.0) & (A > 0.0)
        root = np.sqrt(np.where(hit, disc, 0.0))
        safe_A = np.where(hit, A, 1.0)
        # A segment parallel to the axis is inside the radius for all s or for none.
        along_axis = (A == 0.0) & (C <= 0.0)
        lo = np.where(hit, (-B - root) / (2.0 * safe_A), np.where(along_axis, -np.inf, np.inf))
        hi = np.where(hit, (-B + root) / (2.0 * safe_A), np.where(along_axis, np.inf, -np.inf))
        # |a_z + s d_z| <= length / 2.
        half = 0.5 * self.length
        dz = d[:, 2]
        moving = np.abs(dz) > 0.0
        safe_dz = np.where(moving, dz, 1.0)
        s1, s2 = (-half - a[2]) / safe_dz, (half - a[2]) / safe_dz
        inside_slab = abs(a[2]) <= half
        z_lo = np.where(moving, np.minimum(s1, s2), np.where(inside_slab, -np.inf, np.inf))
        z_hi = np.where(moving, np.maximum(s1, s2), np.where(inside_slab, np.inf, -np.inf))
        enter = np.maximum.reduce([lo, z_lo, np.zeros_like(lo)])
        leave = np.minimum.reduce([hi, z_hi, np.ones_like(hi)])
        return (enter < leave) & (enter < 1.0 - _SEGMENT_EPS)


@dataclass(frozen=True)
class PinholeCamera:
    """Intrinsics and world pose (R_wc, t_wc) of the camera (module docstring for frames)."""

    intrinsics: CameraIntrinsics
    R_wc: np.ndarray
    t_wc: np.ndarray

    @classmethod
    def default(cls) -> PinholeCamera:
        """1280 x 960 px, 60 degrees horizontal field of view, 1.5 m from the pole axis on
        the world +y side, 0.35 m above the default hoop height z_od = 0.3 m, looking at the
        pole axis at that height."""
        eye = np.array([0.0, 1.5, 0.65])
        return cls(CameraIntrinsics.from_fov(), look_at(eye, np.array([0.0, 0.0, 0.3])), eye)

    def to_camera(self, points_w: np.ndarray) -> np.ndarray:
        """World points (n, 3) [m] in the camera frame (n, 3)."""
        return (np.asarray(points_w, dtype=float) - self.t_wc) @ self.R_wc

    def pixels(self, points_c: np.ndarray) -> np.ndarray:
        """Camera-frame points (n, 3) with Z > 0 -> pixel coordinates (n, 2) [px]."""
        k = self.intrinsics
        z = points_c[:, 2]
        return np.column_stack([k.fx * points_c[:, 0] / z + k.cx, k.fy * points_c[:, 1] / z + k.cy])

    def project(
        self, points_w: np.ndarray, occluder: Cylinder | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """(pixels (n, 2) [px], visible (n,) bool) of world points (n, 3) [m].

        A point is invisible when it is behind the camera, outside the image, or hidden by
        the `occluder` (its line of sight crosses the cylinder); pixels of points behind
        the camera are NaN.
        """
        points_w = np.asarray(points_w, dtype=float)
        points_c = self.to_camera(points_w)
        in_front = points_c[:, 2] > 0.0
        pixels = np.full((len(points_w), 2), np.nan)
        pixels[in_front] = self.pixels(points_c[in_front])
        k = self.intrinsics
        with np.errstate(invalid="ignore"):
            in_image = (
                (pixels[:, 0] >= 0.0) & (pixels[:, 0] < k.width)
                & (pixels[:, 1] >= 0.0) & (pixels[:, 1] < k.height)
            )
        visible = in_front & in_image
        if occluder is not None and visible.any():
            visible[visible] &= ~occluder.blocks(self.t_wc, points_w[visible])
        return pixels, visible


@dataclass(frozen=True)
class FiducialLayout:
    """Fiducial points on the hoop: positions (n, 3) [m] in the hoop body frame and their
    ids (n,); `planar` marks the points in the ring plane z_h = 0."""

    points_h: np.ndarray
    ids: np.ndarray

    @classmethod
    def ring(cls, l_h: float, n_ring: int = 16, marker_offset: float = -0.03) -> FiducialLayout:
        """n_ring points on the ring (radius l_h, angles 2 pi k / n_ring, ids k) and one
        distinguishable marker (id n_ring) at the angle 0, marker_offset [m] out of the ring
        plane along z_h (the default -3 cm is above the ring when the hoop is level, where
        z_h points down).

        The ring points alone are symmetric under gamma -> gamma + 2 pi / n_ring; the marker
        breaks that symmetry (it labels the ring points, which the detector numbers from
        it) and, being out of the plane, also the two-fold ambiguity of a planar target.
        """
        if n_ring < 4:
            raise ValueError(f"need at least 4 ring points, got {n_ring}")
        if marker_offset == 0.0:
            raise ValueError("marker_offset must be non-zero: the marker leaves the ring plane")
        angles = 2.0 * np.pi * np.arange(n_ring) / n_ring
        ring = np.column_stack([l_h * np.cos(angles), l_h * np.sin(angles), np.zeros(n_ring)])
        points = np.vstack([ring, [l_h, 0.0, marker_offset]])
        return cls(points, np.arange(n_ring + 1))

    @property
    def planar(self) -> np.ndarray:
        """Mask (n,) of the points in the ring plane."""
        return self.points_h[:, 2] == 0.0

    def world_points(self, R_wh: np.ndarray, o_h: np.ndarray) -> np.ndarray:
        """Fiducial positions (n, 3) in the world for the hoop pose (R_wh, o_h) [m]."""
        return self.points_h @ np.asarray(R_wh).T + np.asarray(o_h)

    def index_of(self, ids: np.ndarray) -> np.ndarray:
        """Row indices of `ids` in the layout; ValueError for an unknown or repeated id."""
        ids = np.asarray(ids)
        lookup = {int(i): k for k, i in enumerate(self.ids)}
        unknown = [int(i) for i in ids if int(i) not in lookup]
        if unknown:
            raise ValueError(f"unknown fiducial ids {unknown}; the layout has {self.ids.tolist()}")
        if len(set(ids.tolist())) != len(ids):
            raise ValueError(f"repeated fiducial ids in {ids.tolist()}")
        return np.array([lookup[int(i)] for i in ids], dtype=int)


@dataclass(frozen=True)
class Observation:
    """One camera frame: pixels (k, 2) [px] of the visible fiducials with their ids (k,);
    t_exposure [s] the exposure stamp (what the pose estimate is stamped with) and
    t_arrival = t_exposure + latency [s] when it becomes available."""

    pixels: np.ndarray
    ids: np.ndarray
    t_exposure: float
    t_arrival: float


class HoopCameraEmulator:
    """Emulated vision: the fiducials of `layout` on the hoop seen by `camera`, hidden by
    the pole (radius r_p, length l_p of `params`), with Gaussian pixel noise (std
    pixel_noise [px] per axis), frames lost with drop_probability, and latency [s]."""

    def __init__(
        self,
        camera: PinholeCamera,
        layout: FiducialLayout,
        params: Params,
        pixel_noise: float = 0.5,
        drop_probability: float = 0.0,
        latency: float = 0.01,
    ) -> None:
        if not (math.isfinite(pixel_noise) and pixel_noise >= 0.0):
            raise ValueError(f"pixel_noise must be non-negative, got {pixel_noise}")
        if not 0.0 <= drop_probability <= 1.0:
            raise ValueError(f"drop_probability must lie in [0, 1], got {drop_probability}")
        if not (math.isfinite(latency) and latency >= 0.0):
            raise ValueError(f"latency must be non-negative, got {latency}")
        self.camera = camera
        self.layout = layout
        self.params = params
        self.pixel_noise = pixel_noise
        self.drop_probability = drop_probability
        self.latency = latency

    def pole(self, R_wp: np.ndarray, o_p: np.ndarray) -> Cylinder:
        """The pole as an occluding cylinder at the pose (R_wp, o_p)."""
        return Cylinder(np.asarray(R_wp, dtype=float), np.asarray(o_p, dtype=float),
                        self.params.r_p, self.params.l_p)

    def observe(
        self,
        R_wh: np.ndarray,
        o_h: np.ndarray,
        R_wp: np.ndarray,
        o_p: np.ndarray,
        rng: np.random.Generator,
        t_exposure: float = 0.0,
    ) -> Observation | None:
        """The frame exposed at t_exposure [s] for the hoop pose (R_wh, o_h) and the pole pose
        (R_wp, o_p) (world, [m]); None when the frame is dropped.

        Visibility is decided on the noise-free projection. The generator draws one uniform
        (the drop) and noise for every fiducial, visible or not, so that the random stream
        does not depend on the geometry.
        """
        dropped = rng.random() < self.drop_probability
        noise = rng.normal(scale=self.pixel_noise, size=(len(self.layout.ids), 2))
        if dropped:
            return None
        pixels, visible = self.camera.project(
            self.layout.world_points(R_wh, o_h), self.pole(R_wp, o_p)
        )
        return Observation(
            pixels=pixels[visible] + noise[visible],
            ids=self.layout.ids[visible].copy(),
            t_exposure=float(t_exposure),
            t_arrival=float(t_exposure) + self.latency,
        )
