"""Failures: bad parameters stop hoop-launch before anything starts, naming the parameter;
a node killed mid-run (SIGKILL of hoop_control) ends the run within a bounded time with
an error naming it, and the bag is readable afterwards."""

from __future__ import annotations

import os
import signal
import time

import numpy as np
import pytest

from hoop_bringup.bag.reader import bag_info

pytestmark = pytest.mark.slow


def test_negative_control_period_is_refused_naming_it(tmp_path, launch, config_file):
    config = config_file(tmp_path / "bad.yaml", {"/**": {"control_period": -0.005}})
    result = launch(tmp_path / "run", "--config", str(config), timeout=120)
    assert result.returncode == 2
    assert "parameter 'control_period'" in result.stderr
    assert "-0.005 is out of range; allowed: [0.0001, 1] s" in result.stderr
    assert not (tmp_path / "run").exists()


def test_arm_plant_refuses_the_contact_world(tmp_path, launch):
    result = launch(tmp_path / "run", "--plant", "talos_arm", "--physics", "mujoco",
                    timeout=120)
    assert result.returncode == 2
    assert "parameter 'physics'" in result.stderr and "talos_arm" in result.stderr


@pytest.mark.wallclock
def test_killed_controller_ends_the_run_with_an_error(tmp_path, start_launch,
                                                     child_pid, wait_running):
    out = tmp_path / "run"
    proc = start_launch(out, "--duration", "60")
    try:
        controller = child_pid(proc.pid, "hoop_control.control_node")
        wait_running(out)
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

    config = config_file(tmp_path / "paper.yaml", {"hoop_control": {
        "controller": "paper", "estimator": "truth_samples"}})  # the offline loop's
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
