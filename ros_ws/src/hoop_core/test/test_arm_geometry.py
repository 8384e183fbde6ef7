"""hoop_core.arm.geometry: the boxes of TALOS's arm links against Pinocchio's own geometry
placements (pin.updateGeometryPlacements) and against the meshes' vertices."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from hoop_core.arm.geometry import arm_geometry, arm_link_boxes, box_placements, link_boxes
from hoop_core.arm.talos import ARM_JOINTS, TalosArm


@pytest.fixture(scope="module")
def geometry():
    return arm_geometry()


def test_every_arm_link_has_a_box(geometry):
    boxes = link_boxes(*geometry)
    names = {box.name.rsplit("_", 1)[0] for box in boxes}
    assert {f"arm_left_{i}_link" for i in range(1, 8)} <= names
    assert "gripper_left_base_link" in names
    assert {box.joint for box in boxes} == set(ARM_JOINTS)
    assert all((box.size > 0.0).all() and (box.size < 0.5).all() for box in boxes)
    assert len(arm_link_boxes(kind="visual")) == len(boxes)
    with pytest.raises(ValueError, match="geometry kind"):
        arm_geometry(kind="mesh")


def test_boxes_sit_at_the_forward_kinematics_frames_and_bound_the_meshes(geometry):
    """At random postures: each box's world frame = Pinocchio's geometry placement oMg
    times the box centre (axes those of the geometry); every vertex of the mesh lies in
    its box, touching each of the six faces (the bounding box is tight)."""
    model, geom = geometry
    data, geom_data = model.createData(), geom.createData()
    boxes = link_boxes(model, geom)
    moving = [obj for obj in geom.geometryObjects if obj.parentJoint != 0]
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(model.lowerPositionLimit, model.upperPositionLimit)
        pin.forwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, geom, geom_data)
        placements = box_placements(boxes, model, data)
        for box, obj, placement in zip(boxes, moving, placements, strict=True):
            oMg = geom_data.oMg[geom.getGeometryId(obj.name)]
            np.testing.assert_allclose(placement.rotation, oMg.rotation, atol=1e-12)
            if hasattr(obj.geometry, "vertices"):  # a mesh: its vertices in the world
                vertices = np.asarray(obj.geometry.vertices()) @ oMg.rotation.T \
                    + oMg.translation
                local = (vertices - placement.translation) @ placement.rotation
                half = 0.5 * box.size
                assert (np.abs(local) <= half + 1e-9).all(), box.name
                np.testing.assert_allclose(local.max(axis=0), half, atol=1e-9)
                np.testing.assert_allclose(local.min(axis=0), -half, atol=1e-9)


def test_boxes_follow_the_arm_models_joints(geometry):
    """The boxes' joints are TalosArm's (same reduction): its forward kinematics places
    them as the geometry model's does."""
    model, geom = geometry
    arm = TalosArm()
    assert tuple(model.names[1:]) == arm.joint_names
    boxes = link_boxes(model, geom)
    data = model.createData()
    pin.forwardKinematics(model, data, arm.q_nominal)
    pin.forwardKinematics(arm.model, arm.data, arm.q_nominal)
    for ours, theirs in zip(box_placements(boxes, model, data),
                            box_placements(boxes, arm.model, arm.data), strict=True):
        assert ours.isApprox(theirs, 1e-12)
