"""A 3D picture of a run from its recorded /hoop/markers (hoop_sim.markers): the pole
cylinder, the hoop ring and the contact point at one instant (the last one by default),
and the trail of the hoop centre over the whole run, with matplotlib 3D.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from hoop_graph.contract import HOOP_MARKERS  # noqa: E402
from hoop_graph.msg_conv import NS_PER_S, pose_arrays, stamp_ns

from hoop_bringup.bag.errors import BagError  # noqa: E402
from hoop_bringup.bag.reader import iter_messages  # noqa: E402
from hoop_sim.markers import CONTACT_ID, HOOP_ID, POLE_ID  # noqa: E402

_CYLINDER_FACETS = 24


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

    extent = np.vstack([world, points, path])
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
