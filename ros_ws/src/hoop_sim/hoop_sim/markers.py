"""/hoop/markers: the scene as a visualization_msgs/MarkerArray in `world` (RViz, Foxglove).

Pole: a CYLINDER at the pole pose (l_p long, radius r_p); hoop: a LINE_STRIP ring of
radius l_h in the hoop's plane, its points fixed in the hoop frame and the marker at the
hoop pose (width 2 r_h); contact point: a SPHERE. The markers are built once and only
their stamps and poses change (message construction dominates the cost in Python).
"""

from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from hoop_control.msg_conv import WORLD_FRAME, fill_pose, stamp
from hoop_core.kinematics import contact_frame
from hoop_core.model import HoopPoleModel

NAMESPACE = "hoop"
POLE_ID, HOOP_ID, CONTACT_ID = range(3)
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

    def update(self, q: np.ndarray, time_ns: int) -> MarkerArray:
        """The markers of the state q (SPEC §1 order) at sim time time_ns [ns]."""
        model = self._model
        R_p, o_p = model.pole_pose_world(q)
        fill_pose(self._pole.pose, R_p, o_p)
        fill_pose(self._hoop.pose, *model.hoop_pose_world(q))
        c = R_p @ contact_frame(q[:5], model.params).c + o_p
        position = self._contact.pose.position
        position.x, position.y, position.z = (float(v) for v in c)
        time = stamp(time_ns)
        for marker in self.array.markers:
            marker.header.stamp = time
        return self.array
