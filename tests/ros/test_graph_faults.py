"""Faults injected into a running graph (issue #8; docs/reliability.md lists them):

- lost contact: with on_contact_loss = stop the run ends cleanly at the first instant the
  model's contact force pulls or needs more friction than friction_coefficient (the same
  instant as the offline loop), with the reason in the summary;
- bad messages from a foreign publisher (NaN, wrong names, stamps from the future) are
  dropped and counted by the nodes, and the run is bit for bit the one without them;
- Ctrl-C (SIGINT to hoop-launch) while starting or while running: every process exits
  within a few seconds, exit code 130, and the bag is complete;
- a node killed (SIGKILL): the launcher ends the run within a bounded time naming it.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from hoop_graph.contract import (
    CLOCK,
    HOOP_CONTACT_STATE_TRUTH,
    HOOP_POSE_ESTIMATE,
    POLE_EFFORT_CMD,
    POLE_JOINT_STATES,
)
from hoop_graph.msg_conv import joint_state, stamp_ns
from hoop_graph.params import parse_subscriber_counts
from hoop_graph.testing import GraphPeer, fresh_domain_id, graph_env
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from hoop_bringup.bag.reader import bag_info, iter_raw
from hoop_bringup.launch import merged_parameters
from hoop_bringup.run_data import GraphRun
from hoop_core.closed_loop import run_closed_loop
from hoop_core.contact_monitor import ContactMonitor
from hoop_core.params import CONTACT_COORDS
from hoop_core.scenario import initial_state

pytestmark = pytest.mark.slow
TRUTH_ESTIMATOR = {"hoop_control": {"estimator": "truth_samples"}}
EXIT_TIMEOUT_S = 15.0  # "within a few seconds" (measured 5-7 s on the loaded 2-core machine)


def _first_contact_loss(model, make_controller, friction: float, duration: float):
    """(time [s], event) of the offline loop's first contact loss."""
    run = run_closed_loop(model, make_controller(), *initial_state(model), duration,
                          record_contact=False)
    monitor = ContactMonitor(model, friction)
    for t, q, nu, u in zip(run.t, run.q, run.nu, run.u, strict=True):
        event = monitor.check(float(t), q, nu, model.forward_dynamics(q, nu, u))
        if event is not None:
            return float(t), event
    raise AssertionError("no contact loss offline")


@pytest.mark.parametrize("friction", [1.0, 1e6])
def test_contact_loss_stops_the_run_cleanly(tmp_path, launch, config_file, paper_reference,
                                            friction):
    model, make_controller = paper_reference
    t_loss, event = _first_contact_loss(model, make_controller, friction, 1.0)
    config = config_file(tmp_path / "c.yaml", {**TRUTH_ESTIMATOR, "hoop_sim": {
        "on_contact_loss": "stop", "friction_coefficient": friction}})
    result = launch(tmp_path / "run", "--duration", "1.0", "--config", str(config))
    assert result.returncode == 0, result.stdout + result.stderr
    summary = result.summary
    assert summary["stop_reason"] == f"plant: {event.describe()}"
    # friction 1: the spin-up needs |F_t| / F_n > 1 at 0.240 s; with unlimited friction the
    # normal force turns negative at 0.250 s (docs/reproduction.md: 45 ms of pulling).
    assert (event.cause, t_loss) == (("friction", 0.24) if friction == 1.0
                                     else ("normal force", 0.25))
    assert summary["contact_loss"]["contact_loss_events"] == "1"
    counts = {t["name"]: t["count"] for t in bag_info(result.bag)["topics"]}
    assert counts[POLE_JOINT_STATES] == round(t_loss / 0.005) + 1


def _inject(peer: GraphPeer, names: tuple[str, ...], stop: threading.Event) -> None:
    """Publish bad messages at about 100 Hz (wall) until stop: NaN commands and hoop
    samples at the graph's current time, pole states with wrong joint names, and valid
    commands and pole states stamped 10 s ahead of /clock. The current time is the last
    /clock received, 0 before the first: the peer's reader may match hoop_sim's writer
    only after the run has begun (its samples then come at the reliable transport's
    heartbeat, about 3 s later, on a loaded machine), and the injection must not wait."""
    nan4 = np.full(len(names), math.nan)
    while not stop.is_set():
        clocks = peer.received(CLOCK)
        now = stamp_ns(clocks[-1].clock) if clocks else 0
        ahead = now + 10_000_000_000
        peer.publish(POLE_EFFORT_CMD, joint_state(now, names, effort=nan4))
        peer.publish(HOOP_CONTACT_STATE_TRUTH, joint_state(
            now, CONTACT_COORDS, np.full(5, math.nan), np.zeros(5)))
        peer.publish(POLE_JOINT_STATES, joint_state(now, ["a", "b", "c", "d"],
                                                    np.zeros(4), np.zeros(4)))
        peer.publish(POLE_EFFORT_CMD, joint_state(ahead, names, effort=np.zeros(4)))
        peer.publish(POLE_JOINT_STATES, joint_state(ahead, names, np.zeros(4),
                                                    np.zeros(4)))
        time.sleep(0.01)


def test_bad_messages_are_dropped_and_the_run_is_unchanged(tmp_path, launch_command,
                                                           config_file, paper_reference):
    model, make_controller = paper_reference
    domain = fresh_domain_id()
    peer = GraphPeer(domain, subscribe={CLOCK: Clock},
                     publish={POLE_EFFORT_CMD: JointState, POLE_JOINT_STATES: JointState,
                              HOOP_CONTACT_STATE_TRUTH: JointState})
    stop = threading.Event()
    injector = threading.Thread(target=_inject, args=(peer, model.pole_names, stop))
    injector.start()
    out = tmp_path / "run"
    # 6 s of sim time, about 4 s of wall time: the nodes' readers may match the peer's
    # writers only seconds after the run has begun (discovery recovering lost
    # announcements at its 3 s period, on a loaded machine), and the bad messages must
    # reach them while the run lasts.
    duration = 6.0
    # hoop_sim starts ticking once the peer's /clock subscription is matched too (on its
    # side: the peer may still get the first clocks late, see _inject).
    wanted = parse_subscriber_counts(
        merged_parameters(None)["hoop_sim"]["wait_for_subscribers"])
    wanted[CLOCK] += 1
    # The peer injects from outside the graph's namespace: named as a deliberate one.
    config = config_file(tmp_path / "c.yaml", {**TRUTH_ESTIMATOR, "hoop_sim": {
        "wait_for_subscribers": " ".join(f"{t}:{n}" for t, n in wanted.items())},
        "/**": {"allowed_publishers": "test_peer"}})
    try:
        proc = subprocess.run(launch_command(out, "--duration", str(duration), "--config",
                                             str(config)),
                              env=graph_env(domain), capture_output=True, text=True,
                              timeout=240)
    finally:
        stop.set()
        injector.join()
        peer.close()
    assert proc.returncode == 0, proc.stdout + proc.stderr
    run = GraphRun.read(out / "bag", model, 0.005, with_contact=False)
    offline = run_closed_loop(model, make_controller(), *initial_state(model), duration,
                              record_contact=False)
    assert np.array_equal(run.trajectory.q, offline.q)
    assert np.array_equal(run.trajectory.u, offline.u)
    skipped = {topic: run.skipped.get(topic, 0) for topic in (POLE_EFFORT_CMD,
                                                                POLE_JOINT_STATES)}
    assert min(skipped.values()) > 10, (skipped, len(peer.received(CLOCK)))
    dropped = run.status
    for node in ("hoop_sim", "hoop_control"):
        assert dropped[node].number("dropped_messages") > 10, dropped[node].values
    assert dropped["hoop_sim"].number(f"dropped {POLE_EFFORT_CMD} non_finite") > 0
    assert dropped["hoop_sim"].number(f"dropped {POLE_EFFORT_CMD} future") > 0
    assert dropped["hoop_control"].number(f"dropped {POLE_JOINT_STATES} names") > 0
    assert dropped["hoop_control"].number(f"dropped {POLE_JOINT_STATES} future") > 0


def _run_processes(out: Path) -> list[int]:
    """Pids of the processes started for the run in `out` (its params file on their
    command line)."""
    pids = []
    for proc in Path("/proc").iterdir():
        if proc.name.isdigit():
            try:
                if str(out).encode() in (proc / "cmdline").read_bytes():
                    pids.append(int(proc.name))
            except OSError:
                continue
    return pids


@pytest.mark.wallclock
@pytest.mark.parametrize("moment", ["starting", "running"])
def test_ctrl_c_ends_everything_quickly_with_a_complete_bag(tmp_path, start_launch,
                                                           child_pid, wait_running, moment):
    out = tmp_path / "run"
    proc = start_launch(out, "--duration", "60")
    try:
        child_pid(proc.pid, "hoop_sim.sim_node")
        if moment == "running":
            wait_running(out)
            time.sleep(1.0)
        proc.send_signal(signal.SIGINT)
        interrupted = time.monotonic()
        stdout, stderr = proc.communicate(timeout=60)
        took = time.monotonic() - interrupted
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, stdout + stderr
    assert took < EXIT_TIMEOUT_S, f"hoop-launch took {took:.1f} s to exit"
    assert _run_processes(out) == [], "processes of the run are left"
    if moment == "starting" and not (out / "bag" / "metadata.yaml").exists():
        return  # interrupted before the recorder opened its bag
    info = bag_info(out / "bag")  # complete: no recovery needed
    counts = {t["name"]: t["count"] for t in info["topics"]}
    if moment == "running":
        from hoop_core import HoopPoleModel, Params

        run = GraphRun.read(out / "bag", HoopPoleModel(Params.paper(), "xy_rxry"), 0.005,
                            with_contact=False)
        ticks = run.status["hoop_sim"].number("tick")
        assert ticks > 10 and counts[POLE_JOINT_STATES] == ticks + 1
        assert "interrupted at t =" in (out / "summary.json").read_text()


@pytest.mark.wallclock
@pytest.mark.parametrize("node", ["hoop_sim.sim_node", "hoop_vision_emu.vision_node"])
def test_killed_node_ends_the_run_naming_it(tmp_path, start_launch, child_pid,
                                            wait_running, node):
    out = tmp_path / "run"
    proc = start_launch(out, "--duration", "60")
    try:
        pid = child_pid(proc.pid, node)
        wait_running(out)
        time.sleep(1.0)
        os.kill(pid, signal.SIGKILL)
        killed = time.monotonic()
        stdout, stderr = proc.communicate(timeout=60)
        took = time.monotonic() - killed
    finally:
        if proc.poll() is None:
            proc.kill()
    name = node.split(".")[0]
    assert proc.returncode == 1, stdout + stderr
    assert f"{name} ended unexpectedly (killed by SIGKILL)" in stderr
    assert took < 30.0
    assert _run_processes(out) == []
    bag = out / "bag" if (out / "bag" / "metadata.yaml").exists() else out / "bag_recovered"
    counts = {t["name"]: t["count"] for t in bag_info(bag)["topics"]}
    assert counts[POLE_JOINT_STATES] > 10


@pytest.mark.wallclock
def test_vision_silent_in_realtime_goes_to_safe_hold(tmp_path, start_launch, child_pid,
                                                     wait_running):
    """The camera stops (SIGSTOP of hoop_vision_emu) for 4 s in a real-time run: the
    estimate goes stale, and past the camera's stale bound (`tick_policy`: the degraded
    reaction's 3 s, issue #18) the controller holds the pole still and says so; the run
    goes on to its end (the hoop released) and the bag is complete."""
    out = tmp_path / "run"
    proc = start_launch(out, "--duration", "9", "--mode", "realtime")
    vision = None
    try:
        vision = child_pid(proc.pid, "hoop_vision_emu.vision_node")
        wait_running(out)
        time.sleep(2.0)
        os.kill(vision, signal.SIGSTOP)
        time.sleep(4.0)
        os.kill(vision, signal.SIGCONT)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            if vision is not None:
                os.kill(vision, signal.SIGCONT)
            proc.kill()
    assert proc.returncode == 0, stdout + stderr
    log = (out / "logs" / "hoop_control.log").read_text()
    assert "safe hold from t =" in log and "hoop estimate stale" in log
    from hoop_core import HoopPoleModel, Params

    run = GraphRun.read(out / "bag", HoopPoleModel(Params.paper(), "xy_rxry"), 0.005,
                        with_contact=False)
    control = run.status["hoop_control"]
    assert control.message.startswith("safe hold: hoop estimate stale")
    since = control.number("safe_hold_since")
    traj = run.trajectory
    # When the camera stopped, in sim time: the exposure of the last frame before the
    # outage (the longest wall-clock gap between frames). Not 2 s: sim time lags the wall
    # clock by the ticks the sim missed (a stall of 0.3 s at start-up was seen).
    frames = [(raw.publish_time_ns, raw.log_time_ns * 1e-9)
              for raw in iter_raw(out / "bag", [HOOP_POSE_ESTIMATE])]
    gap = max(range(1, len(frames)), key=lambda i: frames[i][0] - frames[i - 1][0])
    assert frames[gap][0] - frames[gap - 1][0] > 3.5e9  # the 4 s outage
    stopped = frames[gap - 1][1]
    assert stopped > 1.0  # the camera ran, and no safe hold came before it stopped:
    assert stopped + 2.9 < since < stopped + 3.5  # the outage's, past the camera's 3 s
    assert since < traj.t[-1] - 0.5
    held = traj.t > since + 0.5  # the pole comes to rest under the hold
    assert np.abs(traj.nu[held, 2:]).max() < 0.1
