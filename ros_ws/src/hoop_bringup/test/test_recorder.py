"""The hoop_recorder node in a real process: nothing dropped, clean stop, SIGKILL recovery."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import rclpy
from hoop_graph.contract import GRAPH_QOS as PUBLISHER_QOS
from mcap.reader import make_reader
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rosbags.rosbag2 import Reader
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from hoop_bringup import dds
from hoop_bringup.bag import cli
from hoop_bringup.bag.reader import bag_info, iter_messages

TOPICS = {"/clock": Clock, "/pole/joint_states": JointState}
STARTUP_TIMEOUT_S = 20.0
# Paced publishing (messages per wall second) and the shm files of a killed recorder (which
# a parallel test's clean-up could remove first): run alone.
pytestmark = pytest.mark.wallclock


class Publishers:
    """A node in this process publishing TOPICS with the graph's PUBLISHER_QOS."""

    def __init__(self) -> None:
        self.context = Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node("test_publisher", context=self.context)
        self.open = True
        self.by_topic = {
            t: self.node.create_publisher(cls, t, PUBLISHER_QOS) for t, cls in TOPICS.items()
        }

    def close(self) -> None:
        """Destroy node and context: only then does Fast DDS release this process's shm."""
        if self.open:
            self.open = False
            self.node.destroy_node()
            rclpy.shutdown(context=self.context)
            self.context.destroy()


@pytest.fixture()
def publishers() -> Iterator[Publishers]:
    graph = Publishers()
    yield graph
    graph.close()


def start_recorder(bag_dir: Path, log: Path, publishers: Publishers) -> subprocess.Popen:
    """The recorder in a subprocess, once it has subscribed to every topic."""
    with log.open("w") as out:  # the child keeps its own copy of the descriptor
        process = subprocess.Popen(
            [sys.executable, "-m", "hoop_bringup.recorder", "--ros-args"]
            + ["-p", f"output:={bag_dir}", "-p", f"topics:={list(TOPICS)!r}"],
            stdout=out,
            stderr=subprocess.STDOUT,
        )
    deadline = time.monotonic() + STARTUP_TIMEOUT_S
    while any(p.get_subscription_count() == 0 for p in publishers.by_topic.values()):
        assert process.poll() is None, log.read_text()
        assert time.monotonic() < deadline, "the recorder did not subscribe in time"
        time.sleep(0.05)
    return process


def publish(publishers: Publishers, i: int) -> None:
    """Sample i on every topic: sim time i ms, joint position i."""
    clock = Clock()
    clock.clock.sec, clock.clock.nanosec = divmod(i * 1_000_000, 1_000_000_000)
    publishers.by_topic["/clock"].publish(clock)
    state = JointState(name=["x"], position=[float(i)], velocity=[0.0], effort=[0.0])
    state.header.stamp = clock.clock
    publishers.by_topic["/pole/joint_states"].publish(state)


def publish_paced(publishers: Publishers, rate_hz: float, count: int, max_s: float) -> int:
    """Publish samples 0, 1, ... at rate_hz, until count of them or max_s; returns how many.

    Paced by sleeping every 10 ms (not busy-waiting), to leave the CPU to the recorder.
    """
    start = time.perf_counter()
    sent = 0
    while sent < count and time.perf_counter() - start < max_s:
        due = min(count, int((time.perf_counter() - start) * rate_hz) + 1)
        while sent < due:
            publish(publishers, sent)
            sent += 1
        time.sleep(0.01)
    return sent


def joint_positions(bag: Path) -> list[int]:
    """The sample numbers recorded on /pole/joint_states, in order."""
    return [int(m.message.position[0]) for m in iter_messages(bag, ["/pole/joint_states"])]


@pytest.mark.parametrize("stop_signal", [signal.SIGINT, signal.SIGTERM], ids=["INT", "TERM"])
def test_recorder_drops_nothing_and_stops_cleanly(
    publishers: Publishers, tmp_path: Path, stop_signal: signal.Signals
) -> None:
    count = 3000
    bag = tmp_path / "bag"
    process = start_recorder(bag, tmp_path / "recorder.log", publishers)
    # 2 x 2000 messages/s: above the whole SPEC §6 traffic in real time
    assert publish_paced(publishers, 2000.0, count, max_s=30.0) == count
    for publisher in publishers.by_topic.values():
        assert publisher.wait_for_all_acked(Duration(seconds=10))
    process.send_signal(stop_signal)
    assert process.wait(timeout=20) == 0, (tmp_path / "recorder.log").read_text()

    info = bag_info(bag)
    assert {t["name"]: t["count"] for t in info["topics"]} == dict.fromkeys(TOPICS, count)
    for topic in info["topics"]:
        assert topic["offered_qos_profiles"][0]["reliability"] == "reliable"
    assert joint_positions(bag) == list(range(count))
    with Reader(bag) as reader:
        assert reader.message_count == 2 * count


def test_recorder_stops_while_a_publisher_goes_on(publishers: Publishers,
                                                 tmp_path: Path) -> None:
    """A publisher that does not stop (one outside the graph) cannot hold the recorder's
    stop: it drains for 2 s at most after SIGINT, then closes a complete bag."""
    bag = tmp_path / "bag"
    process = start_recorder(bag, tmp_path / "recorder.log", publishers)
    sent = publish_paced(publishers, 500.0, count=10**9, max_s=1.0)
    process.send_signal(signal.SIGINT)
    signalled = time.monotonic()
    while process.poll() is None and time.monotonic() - signalled < 15.0:
        sent += publish_paced(publishers, 500.0, count=10**9, max_s=0.1)
    assert process.wait(timeout=20) == 0, (tmp_path / "recorder.log").read_text()
    counts = {t["name"]: t["count"] for t in bag_info(bag)["topics"]}  # complete
    assert 0 < counts["/pole/joint_states"] <= sent


def test_recorder_sigkill_loses_at_most_about_a_second(
    publishers: Publishers, tmp_path: Path
) -> None:
    rate_hz, run_s = 1000.0, 3.0
    bag = tmp_path / "bag"
    process = start_recorder(bag, tmp_path / "recorder.log", publishers)
    sent = publish_paced(publishers, rate_hz, count=10**9, max_s=run_s)
    process.kill()
    process.wait(timeout=10)

    mcap_path = bag / f"{bag.name}_0.mcap"
    with mcap_path.open("rb") as stream:
        try:
            summary = make_reader(stream).get_summary()
        except Exception:  # a cut-off file fails in many ways when its footer is read
            summary = None
    assert summary is None

    assert cli.main(["recover", str(bag)]) == 0
    recovered = tmp_path / "bag_recovered"
    with Reader(recovered) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    positions = joint_positions(recovered)
    assert positions == list(range(len(positions)))  # a gap-free prefix of what was sent
    lost_s = (sent - len(positions)) / rate_hz
    print(f"SIGKILL after {sent} samples at {rate_hz:.0f} Hz: recovered {counts}, lost {lost_s} s")
    assert lost_s <= 1.5
    assert counts["/clock"] >= sent - 1.5 * rate_hz

    publishers.close()  # this process maps the killed recorder's shm segment until then
    assert dds.clean_shm(), "the killed recorder left no shm files to clean"
    assert dds.stale_shm_files() == []


def test_recorder_refuses_bad_parameters(tmp_path: Path) -> None:
    process = subprocess.run(
        [sys.executable, "-m", "hoop_bringup.recorder", "--ros-args"]
        + ["-p", "topics:=['/not/in/spec']", "-p", f"output:={tmp_path / 'bag'}"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert process.returncode == 2
    assert "/not/in/spec is not in SPEC" in process.stderr
    assert not (tmp_path / "bag").exists()
