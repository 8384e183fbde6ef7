"""The graph on MuJoCo's contact world (`physics: mujoco`): the controller runs unchanged
and the contact world's own failures end the run with their reason."""

from __future__ import annotations

from pathlib import Path

import pytest

pytestmark = pytest.mark.slow


def test_graph_on_the_contact_world(launch, tmp_path: Path) -> None:
    near_orbit = launch(tmp_path / "orbit", "--physics", "mujoco", "--duration", "1.5",
                        "--init", "z_o=0.3", "psi=0", "phi=0", "gamma_dot=1.0472")
    assert near_orbit.returncode == 0, near_orbit.stderr
    s = near_orbit.summary
    assert s["physics"] == "mujoco"
    assert s["stop_reason"] == "completed"
    assert s["theta_dot_min"] > s["theta_dot_contact_min"]
    # From the paper's start the model needs a pulling contact in the transient: the
    # contact world separates there (docs/contact_world.md), the model plant does not.
    paper_start = launch(tmp_path / "paper", "--physics", "mujoco", "--duration", "1.0")
    assert paper_start.returncode == 0, paper_start.stderr
    reason = paper_start.summary["stop_reason"]
    assert reason.startswith("plant:") and "0.2" in reason.split("at t = ")[-1], reason
