"""/hoop/markers: the scene as a visualization_msgs/MarkerArray in `world` (RViz, Foxglove).

Pole: a CYLINDER at the pole pose (l_p long, radius r_p); hoop: a LINE_STRIP ring of
radius l_h in the hoop's plane, its points fixed in the hoop frame and the marker at the
hoop pose (width 2 r_h); contact point: a SPHERE. On TALOS's arm (the coupled model of
hoop_core.arm.plant.ArmCarrier) also the arm: a LINE_STRIP from the base (base_link's
origin) through the 7 joint origins to the grasp point, a SPHERE_LIST at the joints, and
its links as CUBE markers (ids ARM_LINKS_ID on: the boxes bounding their collision
geometry, hoop_core.arm.geometry, at the forward kinematics' placements).
The markers are built once and only their stamps and poses / points change (message
construction dominates the cost in Python); the orientations of all the posed markers
come from one batched conversion (scipy's Rotation), the fields are set from lists.
"""

from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import Point, Pose
from hoop_graph.contract import WORLD_FRAME
from hoop_graph.msg_conv import fill_pose, stamp
from scipy.spatial.transform import Rotation
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from hoop_core.arm.geometry import arm_link_boxes, box_placements
from hoop_core.arm.plant import ArmCarrier
from hoop_core.kinematics import contact_frame
from hoop_core.model import HoopPoleModel

NAMESPACE = "hoop"
POLE_ID, HOOP_ID, CONTACT_ID, ARM_ID, ARM_JOINTS_ID, ARM_LINKS_ID = range(6)
ARM_LINK_RGBA = (0.55, 0.6, 0.75, 0.85)
ARM_LINK_WIDTH = 0.03  # m
ARM_JOINT_DIAMETER = 0.05  # m
RING_POINTS = 48
CONTACT_DIAMETER = 0.02  # m
_IDENTITY = np.eye(3)


def _marker(marker_id: int, kind: int, rgba: tuple[float, ...]) -> Marker:
    marker = Marker(ns=NAMESPACE, id=marker_id, type=kind, action=Marker.ADD)
    marker.header.frame_id = WORLD_FRAME
    marker.color = ColorRGBA(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])
    return marker


class SceneMarkers:
    """The MarkerArray of a model's scene, updated in place per state."""

    def __init__(self, model: HoopPoleModel) -> None:
        self._model = model
        params = model.params
        self._pole = _marker(POLE_ID, Marker.CYLINDER, (0.6, 0.6, 0.65, 1.0))
        self._pole.scale.x = self._pole.scale.y = 2.0 * params.r_p
        self._pole.scale.z = params.l_p
        self._hoop = _marker(HOOP_ID, Marker.LINE_STRIP, (1.0, 0.45, 0.0, 1.0))
        self._hoop.scale.x = 2.0 * params.r_h
        angles = np.linspace(0.0, 2.0 * np.pi, RING_POINTS + 1)  # closed ring
        self._hoop.points = [Point(x=params.l_h * math.cos(a), y=params.l_h * math.sin(a))
                             for a in angles]
        self._contact = _marker(CONTACT_ID, Marker.SPHERE, (0.1, 0.8, 0.2, 1.0))
        self._contact.scale.x = self._contact.scale.y = self._contact.scale.z = CONTACT_DIAMETER
        fill_pose(self._contact.pose, _IDENTITY, np.zeros(3))
        self.array = MarkerArray(markers=[self._pole, self._hoop, self._contact])
        self._arm = model.carrier if isinstance(model.carrier, ArmCarrier) else None
        if self._arm is not None:
            self._arm_joints = [model.pin_model.getJointId(n) for n in model.pole_names]
            self._links = _marker(ARM_ID, Marker.LINE_STRIP, (0.25, 0.35, 0.8, 1.0))
            self._links.scale.x = ARM_LINK_WIDTH
            self._links.points = [Point() for _ in range(len(self._arm_joints) + 2)]
            self._joints = _marker(ARM_JOINTS_ID, Marker.SPHERE_LIST, (0.1, 0.1, 0.3, 1.0))
            self._joints.scale.x = self._joints.scale.y = self._joints.scale.z = (
                ARM_JOINT_DIAMETER)
            self._joints.points = self._links.points[1:-1]
            for marker in (self._links, self._joints):
                fill_pose(marker.pose, _IDENTITY, np.zeros(3))
            self._boxes = arm_link_boxes()
            self._box_markers = [_marker(ARM_LINKS_ID + i, Marker.CUBE, ARM_LINK_RGBA)
                                 for i in range(len(self._boxes))]
            for marker, box in zip(self._box_markers, self._boxes, strict=True):
                marker.scale.x, marker.scale.y, marker.scale.z = (float(v) for v in box.size)
            self.array.markers += [self._links, self._joints, *self._box_markers]

    def update(self, q: np.ndarray, time_ns: int) -> MarkerArray:
        """The markers of the state q (SPEC §1 order) at sim time time_ns [ns]."""
        model = self._model
        R_p, o_p = model.pole_pose_world(q)
        R_h, o_h = model.hoop_pose_world(q)
        rotations, positions = [R_p, R_h], [o_p, o_h]
        poses = [self._pole.pose, self._hoop.pose]
        c = R_p @ contact_frame(q[:5], model.params).c + o_p
        position = self._contact.pose.position
        position.x, position.y, position.z = c.tolist()
        if self._arm is not None:  # oMi: the joints' placements of pole_pose_world's pass
            data = model.pin_data
            base = -self._arm.arm.reference.translation
            grasp = o_p - self._arm.arm.mount.com_above_grasp * R_p[:, 2]
            origins = [base, *(data.oMi[j].translation for j in self._arm_joints), grasp]
            for point, origin in zip(self._links.points, origins, strict=True):
                point.x, point.y, point.z = origin.tolist()
            for placement in box_placements(self._boxes, model.pin_model, data):
                rotations.append(placement.rotation)
                positions.append(placement.translation)
            poses += [marker.pose for marker in self._box_markers]
        quaternions = Rotation.from_matrix(np.array(rotations)).as_quat(canonical=True)
        for pose, quaternion, origin in zip(poses, quaternions.tolist(), positions,
                                            strict=True):
            _set_pose(pose, quaternion, origin.tolist())
        time = stamp(time_ns)
        for marker in self.array.markers:
            marker.header.stamp = time
        return self.array


def _set_pose(pose: Pose, quaternion: list[float], position: list[float]) -> None:
    """Set a geometry_msgs/Pose from a quaternion (x, y, z, w) and a position [m]."""
    pose.position.x, pose.position.y, pose.position.z = position
    o = pose.orientation
    o.x, o.y, o.z, o.w = quaternion
