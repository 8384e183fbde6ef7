"""Graph tests: hoop-launch runs (each on a DDS domain of its own; the test modules share
them per module) and the offline reference they are compared with. Helpers are fixtures
(the test modules are imported with --import-mode=importlib, without a package)."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml
from hoop_graph.testing import fresh_domain_id, graph_env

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


def _child_pid(parent: int, module: str, timeout: float = 120.0) -> int:
    """The pid of the launcher's child process running `python -m module` (waits up to
    timeout [s] for it: the launcher imports the nodes and checks their parameters first,
    slow on a loaded machine)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for proc in Path("/proc").iterdir():
            if not proc.name.isdigit():
                continue
            try:
                cmdline = (proc / "cmdline").read_bytes().split(b"\0")
                ppid = int((proc / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            if ppid == parent and module.encode() in cmdline:
                return int(proc.name)
        time.sleep(0.1)
    raise AssertionError(f"no child {module} of {parent}")


def _wait_running(out: Path, timeout: float = 120.0) -> None:
    """Wait until the run in folder `out` has started ticking (hoop_sim's log says so)."""
    sim_log = out / "logs" / "hoop_sim.log"
    deadline = time.monotonic() + timeout
    while not any(f"{mode}:" in (sim_log.read_text() if sim_log.exists() else "")
                  for mode in ("lockstep", "realtime")):
        assert time.monotonic() < deadline, "the run did not start"
        time.sleep(0.1)


@pytest.fixture(scope="session")
def wait_running():
    """wait_running(out): block until the run in `out` ticks."""
    return _wait_running


@pytest.fixture(scope="session")
def child_pid():
    """child_pid(parent, module): the pid of the launcher's child running module."""
    return _child_pid


@pytest.fixture(scope="session")
def launch():
    """launch(out, *args, timeout=...): run hoop-launch to its end on a fresh domain."""
    return _run


def _start_launch(out: Path, *args: str) -> subprocess.Popen:
    """hoop-launch started (not waited for) on a fresh domain, output captured."""
    return subprocess.Popen(_command(out, *args), env=graph_env(fresh_domain_id()),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.fixture(scope="session")
def start_launch():
    """start_launch(out, *args): a running hoop-launch process (Popen, text output)."""
    return _start_launch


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
