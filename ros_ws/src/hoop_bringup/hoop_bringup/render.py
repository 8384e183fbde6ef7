"""A 3D picture of a run from its recorded /hoop/markers (hoop_sim.markers): the pole
cylinder, the hoop ring and the contact point at one instant (the last one by default),
on TALOS's arm also the arm (its links' boxes, the line through its joints), and the
trail of the hoop centre over the whole run, with matplotlib 3D.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from hoop_graph.contract import HOOP_MARKERS  # noqa: E402
from hoop_graph.msg_conv import NS_PER_S, pose_arrays, stamp_ns  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

from hoop_bringup.bag.errors import BagError  # noqa: E402
from hoop_bringup.bag.reader import iter_messages  # noqa: E402
from hoop_sim.markers import (  # noqa: E402
    ARM_ID,
    ARM_LINKS_ID,
    CONTACT_ID,
    HOOP_ID,
    POLE_ID,
)

_CYLINDER_FACETS = 24
# The 6 faces of a box by its corners' indices, corner i at (+-x, +-y, +-z) of bits 2 1 0.
_BOX_FACES = ((0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4),
              (1, 3, 7, 5))
_CORNERS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) / 2.0


def _rgb(marker: object) -> tuple[float, float, float]:
    return marker.color.r, marker.color.g, marker.color.b


def render_3d(bag: str | Path, out: Path, at: float | None = None) -> Path:
    """Draw the scene of /hoop/markers at sim time `at` [s] (default: the last message)
    with the hoop centre's trail up to then; writes the PNG `out` and returns it. Raises
    BagError if the bag has no markers."""
    trail, scene, scene_time = [], None, 0.0
    for item in iter_messages(bag, [HOOP_MARKERS]):
        markers = {m.id: m for m in item.message.markers}
        t = stamp_ns(markers[HOOP_ID].header.stamp) / NS_PER_S
        if at is not None and t > at:
            break
        trail.append(pose_arrays(markers[HOOP_ID].pose)[1])
        scene, scene_time = markers, t
    if scene is None:
        raise BagError(f"{bag}: no {HOOP_MARKERS} messages to render")
    fig = plt.figure(figsize=(7, 7))
    ax = fig.add_subplot(projection="3d")

    pole = scene[POLE_ID]
    R, p = pose_arrays(pole.pose)
    angles = np.linspace(0.0, 2.0 * np.pi, _CYLINDER_FACETS + 1)
    radius, half = pole.scale.x / 2.0, pole.scale.z / 2.0
    ring = np.stack([radius * np.cos(angles), radius * np.sin(angles)])
    local = np.stack([np.concatenate([ring[0], ring[0]]), np.concatenate([ring[1], ring[1]]),
                      np.repeat([-half, half], angles.size)])
    world = (R @ local).T + p
    n = angles.size
    ax.plot_surface(world[:, 0].reshape(2, n), world[:, 1].reshape(2, n),
                    world[:, 2].reshape(2, n), color=_rgb(pole), alpha=0.6, linewidth=0)

    hoop = scene[HOOP_ID]
    R, p = pose_arrays(hoop.pose)
    points = np.array([[q.x, q.y, q.z] for q in hoop.points]) @ R.T + p
    ax.plot(*points.T, color=_rgb(hoop), lw=3, label="hoop")
    path = np.array(trail)
    ax.plot(*path.T, color="tab:blue", lw=0.8, label="hoop centre trail")
    contact = scene[CONTACT_ID].pose.position
    ax.scatter([contact.x], [contact.y], [contact.z], color=_rgb(scene[CONTACT_ID]), s=40,
               label="contact point", depthshade=False)
    arm = _draw_arm(ax, scene)

    extent = np.vstack([world, points, path, arm])
    centre, span = extent.mean(axis=0), (extent.max(axis=0) - extent.min(axis=0)).max() / 2
    for axis, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre, strict=True):
        axis(c - span, c + span)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(f"{Path(bag).resolve().parent.name}: t = {scene_time:.2f} s (frame world)")
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return out


def _draw_arm(ax: plt.Axes, scene: dict) -> np.ndarray:
    """The arm's link boxes and joint line, if the scene has them; their points (n, 3)."""
    boxes = [m for i, m in sorted(scene.items()) if i >= ARM_LINKS_ID]
    drawn = [np.empty((0, 3))]
    faces = []
    for box in boxes:
        R, p = pose_arrays(box.pose)
        corners = (_CORNERS * [box.scale.x, box.scale.y, box.scale.z]) @ R.T + p
        faces += [corners[list(face)] for face in _BOX_FACES]
        drawn.append(corners)
    if faces:
        ax.add_collection3d(Poly3DCollection(faces, facecolor=_rgb(boxes[0]), alpha=0.35,
                                             edgecolor=(0.2, 0.25, 0.4), linewidth=0.3,
                                             label="arm links (collision boxes)"))
    if ARM_ID in scene:
        line = np.array([[q.x, q.y, q.z] for q in scene[ARM_ID].points])
        ax.plot(*line.T, color=_rgb(scene[ARM_ID]), lw=2, marker="o", ms=3,
                label="arm joints")
        drawn.append(line)
    return np.vstack(drawn)
