"""Isolation and stopping (issue #16): two graphs on one machine never cross-talk, a
foreign publisher is named and refused, and SIGTERM or an inherited-ignored SIGINT end a
run in order with its summary."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from hoop_graph.testing import fresh_domain_id, graph_env

from hoop_bringup.run_data import GraphRun
from hoop_core.closed_loop import run_closed_loop
from hoop_core.scenario import initial_state

TRUTH = ("--estimator", "truth_samples")


def _env_without_domain() -> dict[str, str]:
    env = graph_env(0)
    env.pop("ROS_DOMAIN_ID")
    return env


def _popen(command: list[str], env: dict[str, str], ignore_sigint: bool = False
           ) -> subprocess.Popen:
    """The launcher as a process; ignore_sigint: started with SIGINT ignored, as a
    background job of a non-interactive shell is."""
    def preexec() -> None:
        if ignore_sigint:
            signal.signal(signal.SIGINT, signal.SIG_IGN)

    return subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, preexec_fn=preexec)


def _finish(proc: subprocess.Popen, timeout: float = 240.0) -> tuple[str, str]:
    try:
        return proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


def test_two_graphs_at_once_each_equal_their_offline_run(tmp_path, launch_command,
                                                        paper_reference):
    """Started together with no domain given: each claims a domain of its own (written
    to graph.json), both complete, and each bag equals the offline loop bit for bit."""
    model, make_controller = paper_reference
    duration = 2.0
    outs = [tmp_path / "a", tmp_path / "b"]
    procs = [_popen(launch_command(out, "--duration", str(duration), *TRUTH),
                    _env_without_domain()) for out in outs]
    results = [(proc, *_finish(proc)) for proc in procs]
    for proc, stdout, stderr in results:
        assert proc.returncode == 0, stdout + stderr
    graphs = [json.loads((out / "graph.json").read_text()) for out in outs]
    assert graphs[0]["domain_id"] != graphs[1]["domain_id"], graphs
    assert all(g["domain_from"] == "claimed" and 200 <= g["domain_id"] <= 232 for g in graphs)
    offline = run_closed_loop(model, make_controller(), *initial_state(model), duration,
                              record_contact=False)
    for out in outs:
        run = GraphRun.read(out / "bag", model, 0.005, with_contact=False)
        assert np.array_equal(run.trajectory.q, offline.q)
        assert np.array_equal(run.trajectory.u, offline.u)


def test_a_graph_on_a_taken_domain_is_refused_naming_the_foreign_publisher(
        tmp_path, launch_command, wait_running):
    """Two graphs forced onto one domain (--domain-id): the second sees the first's
    publishers on its input topics, from another namespace, and stops naming them; the
    first then sees the second's and stops too: no run completes on mixed messages."""
    domain = str(fresh_domain_id())
    first_out, second_out = tmp_path / "first", tmp_path / "second"
    env = _env_without_domain()
    first = _popen(launch_command(first_out, "--duration", "60", "--domain-id", domain, *TRUTH),
                   env)
    try:
        wait_running(first_out)
        second = _popen(launch_command(second_out, "--duration", "60", "--domain-id", domain,
                                       *TRUTH), env)
        second_stdout, second_stderr = _finish(second)
        first_stdout, first_stderr = _finish(first, 120.0)
    finally:
        if first.poll() is None:
            first.kill()
    first_ns = json.loads((first_out / "graph.json").read_text())["namespace"]
    second_ns = json.loads((second_out / "graph.json").read_text())["namespace"]
    assert second.returncode == 1, second_stdout + second_stderr
    assert "foreign publisher" in second_stderr and f"{first_ns}/" in second_stderr, \
        second_stderr
    assert first.returncode == 1, first_stdout + first_stderr
    assert "foreign publisher" in first_stderr and f"{second_ns}/" in first_stderr, first_stderr


@pytest.mark.parametrize(("signum", "ignore_sigint", "code"), [
    (signal.SIGTERM, False, 143),
    (signal.SIGINT, True, 130),
], ids=["sigterm", "sigint_inherited_ignored"])
def test_stop_signal_ends_the_run_in_order_with_its_summary(tmp_path, launch_command,
                                                            wait_running, signum,
                                                            ignore_sigint, code):
    out = tmp_path / "run"
    proc = _popen(launch_command(out, "--duration", "60"), graph_env(fresh_domain_id()),
                  ignore_sigint)
    try:
        wait_running(out)
        time.sleep(1.0)
        os.kill(proc.pid, signum)
        stdout, stderr = _finish(proc, 60.0)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == code, stdout + stderr
    summary = json.loads((out / "summary.json").read_text())
    assert "interrupted at t =" in summary["stop_reason"], summary["stop_reason"]
    assert all(c == 0 for c in summary["exit_codes"].values()), summary["exit_codes"]
    assert Path(summary["bag"]).name == "bag"  # finished by the recorder, not recovered
