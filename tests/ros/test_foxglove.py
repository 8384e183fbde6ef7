"""The Foxglove bridge (hoop_bringup.foxglove_bridge) seen by a real WebSocket client that
speaks the Foxglove protocol (hoop_bringup.foxglove_client, subprotocol foxglove.sdk.v1:
websockets, not the SDK): on a running lockstep graph
(hoop-launch --foxglove) and on a replay of its bag (hoop-replay --foxglove).

The client reads the serverInfo and the advertised channels (ros2msg schemas, cdr), then
subscribes to /hoop/markers and /pole/joint_states; the binary message-data frames
(opcode 1, uint32 subscription id, uint64 log time, payload) are decoded with
rclpy.serialization and compared with the bag the recorder wrote, byte for byte.

The bridge subscribes only when the client does, and its subscriptions do not count in
the graph's start-up handshake (node_support.OBSERVER_NODES: the bridge must not stand
in for the recorder); so that the client sees the whole run,
hoop_sim also waits for a reliable subscription on /hoop/markers of this test's, made
once the bridge's subscriptions are on the graph.
"""

from __future__ import annotations

import re
import subprocess
import sys
import time
from collections.abc import Iterable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from hoop_graph.contract import HOOP_MARKERS, POLE_JOINT_STATES, TOPICS
from hoop_graph.msg_conv import stamp_ns
from hoop_graph.testing import GraphPeer, fresh_domain_id, graph_env
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker, MarkerArray

from hoop_bringup.bag.msgdefs import message_definition
from hoop_bringup.bag.reader import iter_raw
from hoop_bringup.foxglove_bridge import NODE_NAME
from hoop_bringup.foxglove_client import Session, watch

DURATION = 3.0
T = 0.005  # s, the control period
SUBSCRIBED = (HOOP_MARKERS, POLE_JOINT_STATES)
TYPES = {HOOP_MARKERS: MarkerArray, POLE_JOINT_STATES: JointState}
CONNECT_TIMEOUT_S = 120.0  # generous: the machine may be loaded
LAUNCH_TIMEOUT_S = 400.0
# hoop_sim's handshake (config/default.yaml) with one more subscriber on /hoop/markers: the
# test's gate.
SIM_HANDSHAKE = ("/pole/joint_states:2 /hoop/contact_state_truth:2 /hoop/pose_truth:2 "
                 "/pole/pose_truth:2 /hoop/markers:2 /clock:4")
URL = re.compile(r"foxglove: (ws://\S+)")
pytestmark = pytest.mark.slow


def wait_for_url(read_text, timeout: float = CONNECT_TIMEOUT_S) -> str:
    """The bridge's address, from the text that read_text() returns once it appears."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        match = URL.search(read_text())
        if match:
            return match.group(1)
        time.sleep(0.1)
    raise AssertionError("the Foxglove bridge did not print its address")


def bag_messages(bag: Path, topic: str) -> dict[int, bytes]:
    """The recorded payloads of a topic by sim time (header stamp; a MarkerArray: its
    first marker's), deserialized here, not by the bridge."""
    by_stamp = {}
    for raw in iter_raw(bag, [topic]):
        msg = deserialize_message(raw.data, TYPES[topic])
        header = msg.markers[0].header if topic == HOOP_MARKERS else msg.header
        by_stamp[stamp_ns(header.stamp)] = raw.data
    return by_stamp


def check_stream(session: Session, bag: Path) -> dict[str, int]:
    """Every frame: the right type, its log time its stamp, its payload the recorded one
    of that stamp; stamps increasing; at least 90 % of the bag delivered (best effort).
    Returns the counts received per topic."""
    assert session.info["op"] == "serverInfo"
    assert "time" in session.info["capabilities"]
    assert set(session.channels) == set(TOPICS)
    for topic, channel in session.channels.items():
        assert channel["encoding"] == "cdr", topic
        assert channel["schemaEncoding"] == "ros2msg", topic
        assert channel["schemaName"] == TOPICS[topic], topic
        assert channel["schema"] == message_definition(TOPICS[topic]), topic
    counts = {}
    for topic, frames in session.messages.items():
        recorded = bag_messages(bag, topic)
        stamps = []
        for log_time, payload in frames:
            msg = deserialize_message(payload, TYPES[topic])
            if topic == HOOP_MARKERS:
                assert {m.header.frame_id for m in msg.markers} == {"world"}
                assert msg.markers[0].type == Marker.CYLINDER  # the pole first
                header = msg.markers[0].header
            else:
                assert msg.name and len(msg.position) == len(msg.name)
                header = msg.header
            assert stamp_ns(header.stamp) == log_time, topic
            assert recorded.get(log_time) == payload, (topic, log_time)
            stamps.append(log_time)
        assert stamps == sorted(set(stamps)), topic
        assert len(frames) >= 0.9 * len(recorded) > 0, (topic, len(frames), len(recorded))
        counts[topic] = len(frames)
    assert session.times and session.times == sorted(session.times)
    return counts


def bridge_subscribed(peer: GraphPeer, topics: Iterable[str]) -> bool:
    """Whether the bridge's subscriptions on every topic are on the graph."""
    return all(any(info.node_name == NODE_NAME
                   for info in peer.node.get_subscriptions_info_by_topic(topic))
               for topic in topics)


@pytest.fixture(scope="module")
def live(tmp_path_factory, launch_command, config_file):
    """A 3 s lockstep run with --foxglove 0, watched by a client from its first tick:
    (session, run folder)."""
    base = tmp_path_factory.mktemp("foxglove")
    config = config_file(base / "handshake.yaml",
                         {"hoop_sim": {"wait_for_subscribers": SIM_HANDSHAKE}})
    out = base / "run"
    domain = fresh_domain_id()
    proc = subprocess.Popen(
        launch_command(out, "--duration", str(DURATION), "--mode", "lockstep", "--estimator",
                       "truth_samples", "--config", str(config), "--foxglove", "0"),
        env=graph_env(domain), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    observer = gate = None
    try:
        log = out / "logs" / "hoop_foxglove.log"
        url = wait_for_url(lambda: log.read_text() if log.exists() else "")
        assert url.startswith("ws://127.0.0.1:")  # localhost unless told otherwise
        with ThreadPoolExecutor(1) as pool:
            watching = pool.submit(watch, url, SUBSCRIBED)
            observer = GraphPeer(domain, {}, {})
            assert observer.wait_for(lambda: bridge_subscribed(observer, SUBSCRIBED),
                                     CONNECT_TIMEOUT_S), "the bridge did not subscribe"
            gate = GraphPeer(domain, {HOOP_MARKERS: MarkerArray}, {})  # hoop_sim starts
            session = watching.result(timeout=LAUNCH_TIMEOUT_S)
        stdout, stderr = proc.communicate(timeout=CONNECT_TIMEOUT_S)
    finally:
        for peer in (observer, gate):
            if peer is not None:
                peer.close()
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, stdout + stderr
    return session, out


def test_live_graph_served_to_a_foxglove_client(live):
    session, out = live
    counts = check_stream(session, out / "bag")
    # The client saw the run from its start: the first tick's joint state and markers;
    # the recorder too (the bridge, best effort, did not count in hoop_sim's handshake).
    assert min(t for t, _ in session.messages[POLE_JOINT_STATES]) == 0
    assert len(bag_messages(out / "bag", POLE_JOINT_STATES)) == round(DURATION / T) + 1
    assert counts[POLE_JOINT_STATES] > counts[HOOP_MARKERS] > 0
    assert max(session.times) >= round(0.9 * DURATION * 1e9)


def test_replay_served_to_a_foxglove_client(live):
    """hoop-replay --foxglove on the live run's bag, started when the client subscribes
    (--wait-for: the bridge subscribes then)."""
    _, out = live
    domain = fresh_domain_id()
    proc = subprocess.Popen(
        [sys.executable, "-m", "hoop_bringup.replay", str(out / "bag"), "--rate", "2",
         "--foxglove", "0", "--wait-for", *SUBSCRIBED, "--domain-id", str(domain)],
        env=graph_env(domain), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        first = proc.stdout.readline()
        session = watch(wait_for_url(lambda: first), SUBSCRIBED)
        stdout, stderr = proc.communicate(timeout=CONNECT_TIMEOUT_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, stdout + stderr
    check_stream(session, out / "bag")
