"""The links of TALOS's left arm as boxes, for drawing (RViz / Foxglove markers, figures).

From Pinocchio's geometry model of the URDF (`pin.buildGeomFromUrdf`, the collision or
the visual geometries of example-robot-data's talos_reduced.urdf, reduced to the arm's 7
joints as `TalosArm` reduces its model): every geometry object that moves with an arm
joint (the 7 arm links, the wrist F/T sensor, the gripper's links) becomes the box
bounding its geometry in the geometry's own frame (the axis-aligned bounding box of the
mesh's vertices there, `coal`'s local AABB: tight on each of its six faces).

Why boxes, not the meshes: a viewer loads a MESH_RESOURCE marker from a file:// or
package:// URI on its own machine, so a remote Foxglove app shows nothing; boxes are
plain CUBE markers that every viewer draws, cost nothing to send, and, bounding the
collision geometry, never make a link look thinner than it is. They are coarse (a box
around a rounded link); the joint origins (the markers' arm LINE_STRIP) stay exact.

Frames: a box's `placement` is its centre frame (axes along its edges) relative to its
parent joint's frame; world placement = oMi[joint] * placement, with oMi from the
forward kinematics of any model with the arm's joints (TalosArm.model, or the coupled
hoop model of hoop_core.arm.plant.ArmCarrier, whose base sits at -o_ref). Sizes [m].
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from hoop_core.arm.talos import ARM_JOINTS, find_talos_urdf

GEOMETRY_TYPES = {"collision": pin.GeometryType.COLLISION, "visual": pin.GeometryType.VISUAL}


@dataclass(frozen=True)
class LinkBox:
    """One geometry object as a box: its name (the URDF link's, Pinocchio's `_0` suffix),
    the arm joint it moves with, its centre frame relative to that joint's frame, and
    its edge lengths (3,) [m] along that frame's x, y, z."""

    name: str
    joint: str
    placement: pin.SE3
    size: np.ndarray


def arm_geometry(urdf: Path | None = None, kind: str = "collision",
                 ) -> tuple[pin.Model, pin.GeometryModel]:
    """TALOS reduced to the arm's 7 joints (every other joint locked at neutral, as in
    TalosArm) and its geometry model (`kind`: collision or visual); raises ValueError
    for another kind. Meshes are looked up under every ancestor folder of the URDF
    (package://example-robot-data/... resolves under its share folder)."""
    if kind not in GEOMETRY_TYPES:
        raise ValueError(f"geometry kind must be one of {sorted(GEOMETRY_TYPES)}, got {kind!r}")
    urdf = Path(urdf or find_talos_urdf())
    full = pin.buildModelFromUrdf(str(urdf))
    geometry = pin.buildGeomFromUrdf(full, str(urdf), GEOMETRY_TYPES[kind],
                                     package_dirs=[str(p) for p in urdf.parents])
    keep = {full.getJointId(name) for name in ARM_JOINTS}
    locked = [j for j in range(1, full.njoints) if j not in keep]
    return pin.buildReducedModel(full, geometry, locked, pin.neutral(full))


def link_boxes(model: pin.Model, geometry: pin.GeometryModel) -> tuple[LinkBox, ...]:
    """The boxes of the geometry objects attached to a moving joint of `model`, in the
    geometry model's order."""
    boxes = []
    for obj in geometry.geometryObjects:
        if obj.parentJoint == 0:  # the torso and the rest of TALOS: fixed, not drawn
            continue
        shape = obj.geometry
        shape.computeLocalAABB()
        low = np.asarray(shape.aabb_local.min_)  # a mesh is scaled when loaded
        high = np.asarray(shape.aabb_local.max_)
        centre = pin.SE3(np.eye(3), 0.5 * (low + high))
        boxes.append(LinkBox(obj.name, model.names[obj.parentJoint], obj.placement * centre,
                             high - low))
    return tuple(boxes)


def arm_link_boxes(urdf: Path | None = None, kind: str = "collision") -> tuple[LinkBox, ...]:
    """The boxes of TALOS's left arm (module docstring): 17 with the collision geometry."""
    return link_boxes(*arm_geometry(urdf, kind))


def box_placements(boxes: tuple[LinkBox, ...], model: pin.Model,
                   data: pin.Data) -> list[pin.SE3]:
    """World placements of the boxes' centre frames from `data.oMi` (forward kinematics
    already run) of a `model` with the arm's joints (names looked up)."""
    return [data.oMi[model.getJointId(box.joint)] * box.placement for box in boxes]
