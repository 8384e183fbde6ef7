"""/hoop/markers on TALOS's arm: the link boxes (CUBE markers) sit at the arm's forward
kinematics, computed here by Pinocchio's geometry placements on the arm's own model (in
base_link), moved into the hoop model's world (base_link at -o_ref)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from hoop_graph.msg_conv import pose_arrays
from visualization_msgs.msg import Marker

from hoop_core import HoopPoleModel
from hoop_core.arm.feasibility import ARM_SCENARIOS, DEFAULT_ARM_SCENARIO
from hoop_core.arm.geometry import arm_geometry
from hoop_core.arm.plant import ArmCarrier, real_pole_params
from hoop_core.arm.talos import TalosArm
from hoop_sim.markers import ARM_LINKS_ID, SceneMarkers


def test_link_boxes_sit_at_the_forward_kinematics_frames():
    arm = TalosArm()
    model = HoopPoleModel(real_pole_params(ARM_SCENARIOS[DEFAULT_ARM_SCENARIO].params, arm),
                          ArmCarrier(arm))
    scene = SceneMarkers(model)
    reduced, geom = arm_geometry()
    data, geom_data = reduced.createData(), geom.createData()
    moving = [obj for obj in geom.geometryObjects if obj.parentJoint != 0]
    base = -arm.reference.translation
    rng = np.random.default_rng(7)
    for k in range(4):
        q = np.concatenate([[rng.uniform(-np.pi, np.pi), 0.1, 0.0, rng.uniform(-np.pi, np.pi),
                             0.0], arm.q_nominal + 0.2 * rng.standard_normal(7)])
        markers = scene.update(q, k * 20_000_000).markers
        cubes = [m for m in markers if m.id >= ARM_LINKS_ID]
        assert len(cubes) == len(moving) and all(m.type == Marker.CUBE for m in cubes)
        pin.forwardKinematics(reduced, data, q[5:])
        pin.updateGeometryPlacements(reduced, data, geom, geom_data)
        for marker, obj in zip(cubes, moving, strict=True):
            oMg = geom_data.oMg[geom.getGeometryId(obj.name)]
            obj.geometry.computeLocalAABB()
            low, high = np.asarray(obj.geometry.aabb_local.min_), \
                np.asarray(obj.geometry.aabb_local.max_)
            R, p = pose_arrays(marker.pose)
            np.testing.assert_allclose(R, oMg.rotation, atol=1e-9)
            np.testing.assert_allclose(p, oMg.act(0.5 * (low + high)) + base, atol=1e-9)
            np.testing.assert_allclose([marker.scale.x, marker.scale.y, marker.scale.z],
                                       high - low, atol=1e-12)
            assert marker.header.stamp.nanosec == k * 20_000_000
        # The boxes move with the joints the skeleton line goes through.
        skeleton = next(m for m in markers if m.type == Marker.LINE_STRIP and m.id != 1)
        first_joint = np.array([skeleton.points[1].x, skeleton.points[1].y,
                                skeleton.points[1].z])
        np.testing.assert_allclose(first_joint, data.oMi[1].translation + base, atol=1e-9)
