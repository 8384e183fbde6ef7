"""Graph tests: hoop-launch runs (each on a DDS domain of its own; the test modules share
them per module) and the offline reference they are compared with. Helpers are fixtures
(the test modules are imported with --import-mode=importlib, without a package)."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml

from hoop_control.testing import fresh_domain_id, graph_env

LAUNCH_TIMEOUT_S = 240.0


@dataclass
class LaunchResult:
    """A finished hoop-launch: exit code, output, run folder and its summary.json."""

    returncode: int
    stdout: str
    stderr: str
    out: Path

    @property
    def summary(self) -> dict:
        """summary.json of the run."""
        return json.loads((self.out / "summary.json").read_text())

    @property
    def bag(self) -> Path:
        """The bag folder."""
        return self.out / "bag"


def _command(out: Path, *args: str) -> list[str]:
    """The hoop-launch command line (the module of the venv running the tests)."""
    return [sys.executable, "-m", "hoop_bringup.launch", "--out", str(out), "--quiet", *args]


def _run(out: Path, *args: str, timeout: float = LAUNCH_TIMEOUT_S) -> LaunchResult:
    """Run hoop-launch to its end on a fresh domain."""
    proc = subprocess.run(_command(out, *args), env=graph_env(fresh_domain_id()),
                          capture_output=True, text=True, timeout=timeout)
    return LaunchResult(proc.returncode, proc.stdout, proc.stderr, out)


def _write_config(path: Path, blocks: dict) -> Path:
    """A ROS params file: {node or '/**': {parameter: value}}."""
    path.write_text(yaml.safe_dump({k: {"ros__parameters": v} for k, v in blocks.items()}))
    return path


@pytest.fixture(scope="session")
def launch():
    """launch(out, *args, timeout=...): run hoop-launch to its end on a fresh domain."""
    return _run


@pytest.fixture(scope="session")
def launch_command():
    """launch_command(out, *args): the hoop-launch command line."""
    return _command


@pytest.fixture(scope="session")
def config_file():
    """config_file(path, blocks): write a ROS params file."""
    return _write_config


@pytest.fixture(scope="session")
def paper_reference():
    """(model, make_controller) of the paper's scenario with the default controller."""
    from hoop_core import HoopPoleModel, Params
    from hoop_core.control.controller import ControllerConfig, HoopController, paper_gamma_dot_d

    model = HoopPoleModel(Params.paper(), "xy_rxry")
    p = model.params
    config = ControllerConfig.preset("default", paper_gamma_dot_d(p.r_p, p.l_h), 0.3)
    return model, lambda: HoopController(model, config)
