"""Failures: bad parameters stop hoop-launch before anything starts, naming the parameter;
a node killed mid-run (SIGKILL of hoop_control) ends the run within a bounded time with
an error naming it, and the bag is readable afterwards."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from hoop_bringup.bag.reader import bag_info
from hoop_control.testing import fresh_domain_id, graph_env

pytestmark = pytest.mark.slow


def test_negative_control_period_is_refused_naming_it(tmp_path, launch, config_file):
    config = config_file(tmp_path / "bad.yaml", {"/**": {"control_period": -0.005}})
    result = launch(tmp_path / "run", "--config", str(config), timeout=120)
    assert result.returncode == 2
    assert "parameter 'control_period'" in result.stderr
    assert "-0.005 is out of range; allowed: [0.0001, 1] s" in result.stderr
    assert not (tmp_path / "run").exists()


def test_arm_plant_is_not_implemented_yet(tmp_path, launch):
    result = launch(tmp_path / "run", "--plant", "talos_arm", timeout=120)
    assert result.returncode == 2
    assert "talos_arm is not implemented yet" in result.stderr


def _child_of(parent: int, module: str, deadline: float) -> int:
    """The pid of the launcher's child process running `python -m module`."""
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


def test_killed_controller_ends_the_run_with_an_error(tmp_path, launch_command):
    out = tmp_path / "run"
    proc = subprocess.Popen(launch_command(out, "--duration", "60"),
                            env=graph_env(fresh_domain_id()), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        controller = _child_of(proc.pid, "hoop_control.control_node", time.monotonic() + 30)
        sim_log = out / "logs" / "hoop_sim.log"
        deadline = time.monotonic() + 120
        while "lockstep:" not in (sim_log.read_text() if sim_log.exists() else ""):
            assert time.monotonic() < deadline, "the run did not start"
            time.sleep(0.1)
        time.sleep(1.0)  # mid-run
        os.kill(controller, signal.SIGKILL)
        killed = time.monotonic()
        stdout, stderr = proc.communicate(timeout=60)
        assert time.monotonic() - killed < 30.0
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 1, stdout + stderr
    assert "hoop_control ended unexpectedly (killed by SIGKILL)" in stderr
    info = bag_info(out / "bag")  # finished by the recorder: readable as is
    counts = {t["name"]: t["count"] for t in info["topics"]}
    assert 0 < counts["/pole/effort_cmd"] <= counts["/pole/joint_states"] < 12001
    summary = (out / "summary.json").read_text()
    assert "hoop_control ended unexpectedly" in summary and "interrupted at t =" in summary


def test_controller_stop_ends_the_run_as_offline(tmp_path, launch, config_file,
                                                paper_reference):
    """The printed law (controller: paper) leaves its domain at t = 0.085 s (SPEC §7.1):
    hoop_control reports it, hoop_sim ends the run with that stop_reason, and the bag
    holds the offline loop's rows."""
    from hoop_bringup.run_data import GraphRun
    from hoop_core.closed_loop import LoopTiming, run_closed_loop
    from hoop_core.control.controller import ControllerConfig, HoopController, paper_gamma_dot_d
    from hoop_core.scenario import initial_state

    config = config_file(tmp_path / "paper.yaml", {"hoop_control": {"controller": "paper"}})
    result = launch(tmp_path / "run", "--duration", "1.0", "--config", str(config))
    assert result.returncode == 0, result.stdout + result.stderr
    model = paper_reference[0]
    gamma_dot_d = paper_gamma_dot_d(model.params.r_p, model.params.l_h)
    controller = HoopController(model, ControllerConfig.preset("paper", gamma_dot_d, 0.3))
    offline = run_closed_loop(model, controller, *initial_state(model), 1.0, LoopTiming(),
                              record_contact=False)
    assert offline.stop_reason.startswith("controller: backstepping law left its domain")
    assert result.summary["stop_reason"] == offline.stop_reason
    run = GraphRun.read(result.bag, model, 0.005, with_contact=False).trajectory
    assert np.array_equal(run.q, offline.q) and np.array_equal(run.u, offline.u)
