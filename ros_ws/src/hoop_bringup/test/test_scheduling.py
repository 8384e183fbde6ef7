"""hoop-launch's real-time scheduling (hoop_bringup.scheduling): the plan per node and
mode, the child setup applying SCHED_FIFO and the pinning when the OS allows it and
warning (normal scheduling) when it refuses, and a real child process checked."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from hoop_bringup import scheduling
from hoop_bringup.scheduling import Scheduling


@pytest.fixture
def two_cores(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1})


def test_plan_by_mode_and_options(two_cores: None) -> None:
    assert scheduling.plan("hoop_sim", 0, realtime=False) == Scheduling()
    assert scheduling.plan("hoop_recorder", 10, realtime=False) == Scheduling(nice=10)
    sim = scheduling.plan("hoop_sim", 0, realtime=True)
    assert sim == Scheduling(80, frozenset({1}))
    assert scheduling.plan("hoop_control", 0, realtime=True) == Scheduling(70, frozenset({0}))
    # The camera on the plant's core, below it: the controller's core is full.
    assert scheduling.plan("hoop_vision_emu", 0, realtime=True) == Scheduling(
        60, frozenset({1}))
    # The recorder real-time too, below the loop, on any core.
    assert scheduling.plan("hoop_recorder", 10, realtime=True) == Scheduling(10, None)
    assert scheduling.plan("hoop_foxglove", 10, realtime=True) == Scheduling(nice=10)
    assert scheduling.plan("hoop_sim", 0, True, rt=False) == Scheduling(0, frozenset({1}))
    assert scheduling.plan("hoop_sim", 0, True, pin=False) == Scheduling(80, None)
    assert sim.describe() == "SCHED_FIFO 80 on cpus [1]"
    assert Scheduling(nice=10).describe() == "SCHED_OTHER nice 10"


def test_one_core_is_not_pinned(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0})
    assert scheduling.plan("hoop_sim", 0, realtime=True) == Scheduling(80, None)


def test_child_setup_applies_fifo_and_affinity(monkeypatch: pytest.MonkeyPatch) -> None:
    calls = []
    monkeypatch.setattr(os, "sched_setaffinity", lambda pid, cpus: calls.append(("cpus", cpus)))
    monkeypatch.setattr(os, "sched_setscheduler",
                        lambda pid, policy, param: calls.append(
                            ("policy", policy, param.sched_priority)))
    monkeypatch.setattr(os, "nice", lambda n: calls.append(("nice", n)))
    warnings: list[str] = []
    scheduling.child_setup(Scheduling(80, frozenset({1})), warnings.append)
    assert calls == [("cpus", frozenset({1})), ("policy", os.SCHED_FIFO, 80)]
    assert warnings == []
    calls.clear()
    scheduling.child_setup(Scheduling(0, frozenset({0}), 10), warnings.append)
    assert calls == [("nice", 10), ("cpus", frozenset({0}))]  # time-shared: no policy call


def test_child_setup_refused_warns_and_goes_on(monkeypatch: pytest.MonkeyPatch) -> None:
    def refuse(*_args: object) -> None:
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(os, "sched_setscheduler", refuse)
    monkeypatch.setattr(os, "sched_setaffinity", refuse)
    warnings: list[str] = []
    scheduling.child_setup(Scheduling(70, frozenset({1})), warnings.append)
    assert len(warnings) == 2
    assert "cannot pin to cpus [1]" in warnings[0]
    assert "cannot run at SCHED_FIFO 70" in warnings[1] and "normal scheduling" in warnings[1]


def test_applied_names_what_differs(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(os, "sched_getscheduler", lambda pid: os.SCHED_OTHER)
    monkeypatch.setattr(os, "sched_getparam", lambda pid: os.sched_param(0))
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1})
    got = scheduling.applied(123, Scheduling(80, frozenset({1})))
    assert "not SCHED_FIFO 80" in got and "cpus [0, 1], not [1]" in got
    assert scheduling.applied(123, Scheduling(0, None, 10)) is None


def _may_run_fifo() -> bool:
    try:
        probe = subprocess.run([sys.executable, "-c", "import os; os.sched_setscheduler("
                                "0, os.SCHED_FIFO, os.sched_param(1))"], timeout=30,
                               capture_output=True)
    except subprocess.TimeoutExpired:
        return False
    return probe.returncode == 0


def test_a_real_child_gets_its_plan_or_a_warning() -> None:
    """A short child (it sleeps: it blocks) started as the launcher starts a node: where
    the OS allows SCHED_FIFO it runs so, else it warns; `applied` agrees either way."""
    plan = Scheduling(1, None)
    warnings: list[str] = []
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(2)"],
                             preexec_fn=lambda: scheduling.child_setup(plan, warnings.append))
    try:
        got = scheduling.applied(child.pid, plan)
        if _may_run_fifo():
            assert got is None
            assert os.sched_getscheduler(child.pid) == os.SCHED_FIFO
        else:
            assert got is not None and "not SCHED_FIFO 1" in got
    finally:
        child.wait(timeout=30)


_THREADS = """
import os, time, rclpy
rclpy.init()
node = rclpy.create_node("hoop_thread_probe")
time.sleep(0.5)
for tid in os.listdir("/proc/self/task"):
    with open(f"/proc/self/task/{tid}/comm") as comm:
        name = comm.read().strip()
    if name.startswith("dds."):
        print(name, os.sched_getscheduler(int(tid)))
node.destroy_node()
rclpy.shutdown()
"""


@pytest.mark.slow
def test_fast_dds_async_thread_is_created_time_shared(tmp_path) -> None:
    """A node process at SCHED_FIFO, as the launcher starts one in real time: with the
    launcher's thread profile its Fast DDS `dds.asyn` thread is SCHED_OTHER from the
    start (no /proc scan), the receive threads keep the node's SCHED_FIFO; without it
    the asynchronous thread inherits SCHED_FIFO (what the profile is for)."""
    if not _may_run_fifo():
        pytest.skip("SCHED_FIFO not permitted here (no root, CAP_SYS_NICE or rtprio limit)")
    from hoop_graph.testing import fresh_domain_id, graph_env

    env = graph_env(fresh_domain_id())
    for name in scheduling.PROFILE_ENVS:
        env.pop(name, None)
    profile = scheduling.thread_profile_env(tmp_path, env)
    assert profile is not None and (tmp_path / scheduling.PROFILE_NAME).exists()
    policies = {}
    for label, extra in (("with", profile), ("without", {})):
        out = subprocess.run(
            [sys.executable, "-c", _THREADS], env=dict(env, **extra), timeout=60,
            capture_output=True, text=True,
            preexec_fn=lambda: scheduling.child_setup(Scheduling(1, None), print))
        assert out.returncode == 0, out.stderr
        threads = dict(line.rsplit(" ", 1) for line in out.stdout.splitlines())
        policies[label] = {name: int(policy) for name, policy in threads.items()}
    asyn = [name for name in policies["with"] if name.startswith("dds.asyn")]
    assert asyn, policies
    assert all(policies["with"][name] == os.SCHED_OTHER for name in asyn)
    assert all(p == os.SCHED_FIFO for name, p in policies["with"].items()
               if name.startswith(("dds.udp", "dds.shm.7", "dds.ev")))
    assert all(policies["without"][name] == os.SCHED_FIFO for name in policies["without"]
               if name.startswith("dds.asyn"))


def test_a_profile_of_the_users_own_is_left_alone(tmp_path) -> None:
    assert scheduling.thread_profile_env(tmp_path, {scheduling.PROFILE_ENV: "mine.xml"}) is None
    assert not (tmp_path / scheduling.PROFILE_NAME).exists()
