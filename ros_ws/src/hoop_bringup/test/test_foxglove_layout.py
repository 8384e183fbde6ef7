"""docs/foxglove_layout.json: the file shipped is the one hoop_bringup.foxglove_layout builds,
its panels read topics of the graph contract, the right fields, and the URDF's limits."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from hoop_graph.contract import TOPICS

from hoop_bringup.foxglove_layout import LAYOUT_FILE, default_layout, layout
from hoop_core.arm.talos import TalosArm

REPO = Path(__file__).resolve().parents[4]


def leaves(tree) -> list[str]:
    """The panel ids of a mosaic tree."""
    if isinstance(tree, str):
        return [tree]
    return leaves(tree["first"]) + leaves(tree["second"])


def test_shipped_layout_is_the_generated_one():
    shipped = json.loads((REPO / LAYOUT_FILE).read_text())
    assert shipped == default_layout(), (
        "regenerate: .venv/bin/python -m hoop_bringup.foxglove_layout docs/foxglove_layout.json")


def test_layout_panels_topics_fields_and_limits():
    data = default_layout()
    assert sorted(leaves(data["layout"])) == sorted(data["configById"])
    scene = data["configById"]["3D!scene"]
    assert scene["followTf"] == "world" and scene["topics"]["/hoop/markers"]["visible"]
    paths = {panel: [p["value"] for p in config["paths"]]
             for panel, config in data["configById"].items() if panel.startswith("Plot!")}
    for values in paths.values():
        for value in values:
            assert value.split(".")[0] in TOPICS, value
    # q_c = (gamma, psi, z_o, theta, phi): z_o and psi positions, gamma's rate.
    assert paths["Plot!z_o_position"] == ["/hoop/contact_state_truth.position[2]"]
    assert paths["Plot!psi_position"] == ["/hoop/contact_state_truth.position[1]"]
    assert paths["Plot!gamma_velocity"] == ["/hoop/contact_state_truth.velocity[0]"]
    arm = TalosArm()
    for i, limit in enumerate(arm.effort_limit):
        config = data["configById"][f"Plot!tau_{i + 1}"]
        assert config["paths"][0]["value"] == f"/arm/effort_cmd.effort[{i}]"
        assert (config["minYValue"], config["maxYValue"]) == (-limit, limit)
        assert re.search(arm.joint_names[i], config["paths"][0]["label"])


def test_layout_rejects_mismatched_limits():
    with pytest.raises(ValueError, match="effort limits"):
        layout(("a", "b"), (1.0,))
