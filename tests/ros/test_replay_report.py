"""hoop-report, hoop-regression and hoop-replay on a bag made by the graph (one 3 s lockstep
run shared by the tests): the report's figures and its metrics, recomputed here from the
raw messages; hoop-bag info's counts against the recorder's; the regression replay
(identical, and a changed parameter detected); replay order and rate."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
import time
from collections import Counter

import numpy as np
import pytest
import yaml
from hoop_graph.contract import (
    CLOCK,
    GRAPH_QOS,
    HOOP_CONTACT_STATE,
    HOOP_CONTACT_STATE_TRUTH,
    POLE_EFFORT_CMD,
    POLE_JOINT_STATES,
)
from hoop_graph.msg_conv import NS_PER_S, stamp_ns
from hoop_graph.testing import GraphPeer, fresh_domain_id, graph_env
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from hoop_bringup import regression, report
from hoop_bringup.bag.cli import main as hoop_bag
from hoop_bringup.bag.reader import iter_raw
from hoop_core import HoopPoleModel, Params
from hoop_core.integrate import Trajectory
from hoop_core.params import CONTACT_COORDS
from hoop_core.report.metrics import summarize

DURATION = 3.0
T = 0.005
FIGURES = ("fig2_contact_coordinates.png", "fig3_psi_phi.png", "fig4_theta_dot.png",
           "fig5_pole_xyz.png", "fig6_pole_angles.png", "fig7_inputs.png")
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def run(tmp_path_factory, launch):
    """The shared 3 s lockstep run."""
    result = launch(tmp_path_factory.mktemp("replay_report") / "run", "--duration",
                    str(DURATION), "--mode", "lockstep",
                    "--estimator", "truth_samples")  # (camera, arm: test_regression.py)
    assert result.returncode == 0, result.stdout + result.stderr
    return result


@pytest.fixture(scope="module")
def raw(run) -> dict[str, list[JointState]]:
    """The JointState topics of the bag, deserialized here (not by the tools under test)."""
    topics = (POLE_JOINT_STATES, HOOP_CONTACT_STATE_TRUTH, HOOP_CONTACT_STATE, POLE_EFFORT_CMD)
    messages: dict[str, list[JointState]] = {t: [] for t in topics}
    for item in iter_raw(run.bag, topics):
        messages[item.topic].append(deserialize_message(item.data, JointState))
    return messages


@pytest.fixture(scope="module")
def reported(run, tmp_path_factory):
    """hoop-report on the run (with the 3D picture) and compared with itself."""
    out = tmp_path_factory.mktemp("report")
    assert report.main([str(run.out), "--out", str(out / "one"), "--render-3d"]) == 0
    assert report.main([str(run.bag), "--compare", str(run.out), "--out", str(out / "two")]) == 0
    return out


def _by_stamp(messages: list[JointState]) -> dict[int, JointState]:
    return {stamp_ns(m.header.stamp): m for m in messages}


def test_report_figures_and_outputs(reported):
    for name in (*FIGURES, "capture.png", "run_3d.png"):
        assert (reported / "one" / name).stat().st_size > 10_000, name
    data = json.loads((reported / "one" / "report.json").read_text())
    assert data["figures"] == [*FIGURES, "capture.png"]  # SPEC §8's transient
    table = (reported / "one" / "report.md").read_text()
    assert "| metric | run |" in table and "| estimation / psi_rms |" in table
    # the paper's start in 3 s is not captured (the verdict says why)
    assert "| capture / captured | False |" in table
    assert "## Capture (SPEC §8)\n\n- run: not captured: tail_z_o_err_max" in table
    two = json.loads((reported / "two" / "report.json").read_text())
    assert [r["label"] for r in two["runs"]] == ["run", "run (compare)"]
    assert two["figures"][-2:] == ["capture.png", "capture_2.png"]
    assert "| metric | run | run (compare) |" in (reported / "two" / "report.md").read_text()
    assert two["runs"][0]["convergence"] == two["runs"][1]["convergence"]


def test_report_metrics_equal_raw_messages(reported, raw, run):
    """Convergence metrics: summarize on a trajectory assembled here from the raw messages,
    and the launcher's summary.json; estimation errors: paired by stamp here."""
    rep = json.loads((reported / "one" / "report.json").read_text())["runs"][0]
    pole, truth, est, cmd = (_by_stamp(raw[t]) for t in (
        POLE_JOINT_STATES, HOOP_CONTACT_STATE_TRUTH, HOOP_CONTACT_STATE, POLE_EFFORT_CMD))
    stamps = sorted(set(pole) & set(truth) & set(cmd))
    assert rep["ticks"] == len(stamps) == len(raw[POLE_EFFORT_CMD])
    q = np.array([[*truth[s].position, *pole[s].position] for s in stamps])
    nu = np.array([[*truth[s].velocity[:2], *pole[s].velocity] for s in stamps])
    u = np.array([list(cmd[s].effort) for s in stamps])
    t = np.array([s // round(T * NS_PER_S) * T for s in stamps])
    model = HoopPoleModel(Params.paper(), "xy_rxry")
    expected = summarize(Trajectory(t=t, q=q, nu=nu, u=u, extra={}), model.params,
                         model.pole_dofs, 4 * np.pi * model.params.r_p / model.params.l_h,
                         0.3, float("nan"))
    launcher = run.summary
    for key in ("gamma_dot_err_max", "z_o_err_max", "psi_abs_max", "phi_abs_max",
                "pole_xy_abs_max", "pole_alpha_abs_max", "pole_drift_rate"):
        assert rep["convergence"][key] == expected[key] == launcher[key], key
    assert rep["convergence"]["u_abs_max"] == expected["u_abs_max"]
    assert rep["contact_margin"]["theta_dot_min"] == expected["theta_dot_min"]
    assert rep["contact_margin"]["contact_normal_min"] == launcher["contact_normal_min"]

    paired = sorted(set(est) & set(truth))
    assert rep["estimation"]["pairs"] == len(paired) == len(est)
    for field, suffix in (("position", ""), ("velocity", "_rate")):
        diff = np.array([np.array(getattr(est[s], field)) - getattr(truth[s], field)
                         for s in paired])
        if field == "position":  # angles wrapped (the camera's theta may be 2 pi off)
            diff[:, [0, 1, 3, 4]] = (diff[:, [0, 1, 3, 4]] + np.pi) % (2 * np.pi) - np.pi
        for i, name in enumerate(CONTACT_COORDS):
            value = float(np.sqrt(np.mean(diff[:, i] ** 2)))
            assert rep["estimation"][f"{name}{suffix}_rms"] == pytest.approx(value, rel=1e-12)
    assert rep["estimation"]["psi_rms"] > 0.0  # the estimate is propagated between samples
    assert rep["arm"] is None  # ideal plant: no arm figures


def test_report_errors(run, tmp_path, capsys):
    assert report.main([str(tmp_path / "missing")]) == 2
    assert "no such run folder" in capsys.readouterr().err
    bag = tmp_path / "cut"
    shutil.copytree(run.bag, bag)
    mcap = next(bag.glob("*.mcap"))
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    assert report.main([str(bag), "--out", str(tmp_path / "out")]) == 2
    assert "hoop-bag recover" in capsys.readouterr().err


def test_bag_info_counts_match_recorder(run, capsys):
    """hoop-bag info's counts = the recorder's metadata.yaml = the messages in the file."""
    assert hoop_bag(["info", str(run.bag)]) == 0
    text = capsys.readouterr().out
    meta = yaml.safe_load((run.bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    recorded = {t["topic_metadata"]["name"]: t["message_count"]
                for t in meta["topics_with_message_count"]}
    in_file = Counter(m.topic for m in iter_raw(run.bag))
    for topic, count in recorded.items():
        assert f"Topic: {topic} |" in text and f"| Count: {count} |" in text
        assert in_file[topic] == count == run.summary["message_counts"][topic], topic
    assert f"Messages:          {meta['message_count']}" in text
    assert recorded[POLE_EFFORT_CMD] == round(DURATION / T) + 1


def test_regression_identical(run, tmp_path):
    out = tmp_path / "regression.json"
    code = regression.main([str(run.out), "--domain-id", str(fresh_domain_id()),
                            "--json", str(out)])
    result = json.loads(out.read_text())
    assert code == 0 and result["identical"], result
    assert result["inputs"] == [POLE_JOINT_STATES, HOOP_CONTACT_STATE_TRUTH]
    assert list(result["commands"]) == [POLE_EFFORT_CMD]
    pole = result["commands"][POLE_EFFORT_CMD]
    assert pole["max_abs_diff"] == 0.0
    assert pole["compared"] == pole["recorded"] == round(DURATION / T) + 1


def test_regression_detects_changed_parameter(run, tmp_path):
    out = tmp_path / "regression.json"
    code = regression.main([str(run.out), "--set", "z_od=0.25", "--domain-id",
                            str(fresh_domain_id()), "--json", str(out)])
    result = json.loads(out.read_text())
    assert code == 1 and not result["identical"]
    pole = result["commands"][POLE_EFFORT_CMD]
    assert pole["max_abs_diff"] > 0.0
    assert pole["first_difference_ns"] is not None


def _replay(run, domain: int, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "hoop_bringup.replay", str(run.bag),
                           "--domain-id", str(domain), *args], env=graph_env(domain),
                          capture_output=True, text=True, timeout=60)


def _recorded(run, topic: str, start: float, stop: float) -> list[int]:
    """Stamps [ns] of a topic's messages in the bag's order, within [start, stop] s."""
    stamps = [stamp_ns(deserialize_message(m.data, JointState).header.stamp)
              for m in iter_raw(run.bag, [topic])]
    return [s for s in stamps if start * NS_PER_S <= s <= stop * NS_PER_S]


class _Subscriber:
    """A peer recording (arrival wall time, stamp) of a JointState topic and the /clock
    times it receives."""

    def __init__(self, domain: int, topic: str) -> None:
        self.domain = domain
        self.peer = GraphPeer(domain, {}, {})
        self.arrivals: list[tuple[float, int]] = []
        self.clocks: list[int] = []
        self.peer.node.create_subscription(
            JointState, topic,
            lambda m: self.arrivals.append((time.monotonic(), stamp_ns(m.header.stamp))),
            GRAPH_QOS)
        self.peer.node.create_subscription(
            Clock, CLOCK, lambda m: self.clocks.append(stamp_ns(m.clock)), GRAPH_QOS)

    def stamps(self, count: int) -> list[int]:
        """The stamps received, once there are count of them (or after 5 s)."""
        self.peer.wait_for(lambda: len(self.arrivals) >= count, 5.0)
        return [s for _, s in self.arrivals]

    def wall_span(self) -> float:
        """Wall time [s] from the first message to the last."""
        return self.arrivals[-1][0] - self.arrivals[0][0]


def test_replay_order_and_rate(run):
    """--rate 1 over 1 s of the bag: the recorded messages, in the recorded order, at the
    recorded rate (stamps; within 10 %), with /clock made from the stamps."""
    sub = _Subscriber(fresh_domain_id(), POLE_JOINT_STATES)
    try:
        proc = _replay(run, sub.domain, "--rate", "1", "--topics", POLE_JOINT_STATES,
                       "--start", "0.5", "--stop", "1.5", "--wait-for", POLE_JOINT_STATES, CLOCK)
        assert proc.returncode == 0, proc.stderr
        expected = _recorded(run, POLE_JOINT_STATES, 0.5, 1.5)
        assert sub.stamps(len(expected)) == expected
        recorded_span = (expected[-1] - expected[0]) / NS_PER_S
        wall_span = sub.wall_span()
        assert wall_span == pytest.approx(recorded_span, rel=0.1)
        assert sub.clocks == sorted(sub.clocks) and sub.clocks[-1] == expected[-1]
    finally:
        sub.peer.close()
    print(f"replay --rate 1: {recorded_span:.3f} s recorded in {wall_span:.3f} s wall")


def test_replay_fast_loop(run):
    """--fast --loop 2 over 1 s of the bag: every message twice, in order, published at
    least 5 times faster than recorded (the replay's own publishing time: the delivery
    may take longer, when the reliable transport recovers samples at its heartbeat
    period, about 3 s, as on a loaded machine)."""
    sub = _Subscriber(fresh_domain_id(), POLE_EFFORT_CMD)
    try:
        proc = _replay(run, sub.domain, "--fast", "--loop", "2", "--topics", POLE_EFFORT_CMD,
                       "--stop", "1", "--wait-for", POLE_EFFORT_CMD)
        assert proc.returncode == 0, proc.stderr
        expected = _recorded(run, POLE_EFFORT_CMD, 0.0, 1.0)
        assert sub.stamps(2 * len(expected)) == expected * 2
        done = re.search(r"replayed (\d+) messages in ([0-9.]+) s", proc.stdout)
        assert done is not None, proc.stdout
        assert int(done[1]) == 2 * len(expected)
        assert float(done[2]) < 2 * 1.0 / 5
    finally:
        sub.peer.close()
