"""The Foxglove layout of the hoop graph (docs/foxglove_layout.json), built from the graph's
names and TALOS's limits so that it cannot drift from them.

    python -m hoop_bringup.foxglove_layout [OUT.json]     (default: stdout)

Panels: a 3D panel on /hoop/markers in the frame `world` (pole, hoop, contact, the arm's
links); plots of z_o, gamma_dot and psi from /hoop/contact_state_truth (x axis: the
header stamp, i.e. sim time); one plot per arm joint of its torque command
/arm/effort_cmd, its y axis fixed to +- the joint's effort limit (URDF): a Plot panel
draws no constant line, so the frame is the limit, and a curve touching it is a torque
at its limit.

The file is in the format of the Foxglove app's "Import layout" (configById, the mosaic
`layout` tree, globalVariables, userNodes, playbackConfig); the panels' configs are
built with the SDK's typed panel configs (foxglove.layouts), which spell the app's keys.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from pathlib import Path

import foxglove.layouts as fl
from hoop_graph.contract import ARM_EFFORT_CMD, HOOP_CONTACT_STATE_TRUTH, HOOP_MARKERS, WORLD_FRAME

from hoop_core.params import CONTACT_COORDS

LAYOUT_FILE = Path("docs") / "foxglove_layout.json"
CONTACT_PLOTS = (("z_o", "position", "z_o [m]"), ("gamma", "velocity", "gamma_dot [rad/s]"),
                 ("psi", "position", "psi [rad]"))


def _config(model: fl._BaseModel) -> dict:
    """A typed panel config as the app's JSON."""
    return json.loads(model.to_json())


def _plot(paths: list[fl.PlotSeries], **options: float) -> dict:
    return _config(fl.PlotConfig(paths=paths, x_axis_val="timestamp", show_legend=True,
                                 legend_display="floating", **options))


def _split(direction: str, items: list, proportions: Sequence[float] | None = None):
    """A mosaic tree of items (panel ids or trees) along direction, split in proportion."""
    weights = list(proportions or [1.0] * len(items))
    if len(items) == 1:
        return items[0]
    first = weights[0] / sum(weights)
    return {"direction": direction, "first": items[0],
            "second": _split(direction, items[1:], weights[1:]),
            "splitPercentage": round(100.0 * first, 3)}


def layout(joint_names: Sequence[str], effort_limits: Sequence[float]) -> dict:
    """The layout (module docstring) for the arm's joints and their effort limits [N m]."""
    if len(joint_names) != len(effort_limits):
        raise ValueError(f"{len(joint_names)} joints but {len(effort_limits)} effort limits")
    configs: dict[str, dict] = {"3D!scene": _config(fl.ThreeDeeConfig(
        follow_tf=WORLD_FRAME, follow_mode="follow-pose",
        topics={HOOP_MARKERS: fl.BaseRendererRosMarkerTopicSettings(visible=True)},
        camera_state=fl.ThreeDeeCameraState(distance=2.5, phi=60.0, theta_offset=-60.0,
                                            target=(0.0, 0.0, 0.0), perspective=True)))}
    contact = []
    for name, field, label in CONTACT_PLOTS:
        panel = f"Plot!{name}_{field}"
        path = f"{HOOP_CONTACT_STATE_TRUTH}.{field}[{CONTACT_COORDS.index(name)}]"
        configs[panel] = _plot([fl.PlotSeries(value=path, label=label, enabled=True,
                                              timestamp_method="headerStamp")])
        contact.append(panel)
    torques = []
    for i, (joint, limit) in enumerate(zip(joint_names, effort_limits, strict=True)):
        panel = f"Plot!tau_{i + 1}"
        configs[panel] = _plot(
            [fl.PlotSeries(value=f"{ARM_EFFORT_CMD}.effort[{i}]", enabled=True,
                           label=f"{joint} tau [N m] (limit +-{limit:g})",
                           timestamp_method="headerStamp")],
            min_y_value=-float(limit), max_y_value=float(limit))
        torques.append(panel)
    top = _split("row", ["3D!scene", _split("column", contact)], [55, 45])
    tree = _split("column", [top, _split("row", torques)], [62, 38])
    return {"configById": configs, "globalVariables": {}, "userNodes": {},
            "playbackConfig": {"speed": 1.0}, "layout": tree}


def default_layout() -> dict:
    """The layout for TALOS's left arm (hoop_core.arm.talos.TalosArm's limits)."""
    from hoop_core.arm.talos import TalosArm

    arm = TalosArm()
    return layout(arm.joint_names, arm.effort_limit.tolist())


def main(argv: Sequence[str] | None = None) -> int:
    """Write the layout to the file given (default: stdout)."""
    args = list(sys.argv[1:] if argv is None else argv)
    text = json.dumps(default_layout(), indent=2) + "\n"
    if args:
        Path(args[0]).write_text(text)
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
