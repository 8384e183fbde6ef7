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
