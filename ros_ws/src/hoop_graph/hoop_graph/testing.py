"""Test support for the hoop graph: a node under test as a process, and a peer node in the
test process that publishes its inputs and records its outputs, on a DDS domain of their
own (used by the node packages' tests and tests/ros).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import yaml

from hoop_graph.contract import GRAPH_QOS
from hoop_graph.domains import claim_domain
from hoop_graph.node import BackgroundNode

# Above ROS 2's portable ids (0..101, what a user gives in ROS_DOMAIN_ID or --domain-id),
# below the ones hoop-launch claims (200..232): a test never takes a user's id, nor a
# claimed one (and hoop-launch locks a given id too: `launch.graph_domain`).
DOMAIN_IDS = range(102, 200)


def fresh_domain_id() -> int:
    """A DDS domain id of DOMAIN_IDS that no other process holds (`domains.claim_domain`):
    test runs of several processes at once never share a domain."""
    return claim_domain(DOMAIN_IDS)


def graph_env(domain_id: int) -> dict[str, str]:
    """Environment of a graph process: its domain, discovery on this host only."""
    return dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                PYTHONUNBUFFERED="1")


def write_params(path: Path, params: Mapping[str, Any]) -> Path:
    """A params file setting params on every node (`/**`)."""
    path.write_text(yaml.safe_dump({"/**": {"ros__parameters": dict(params)}}))
    return path


def start_node(module: str, params_file: Path | None, domain_id: int) -> subprocess.Popen:
    """`python -m module --ros-args --params-file params_file`; output (text) on stdout."""
    args = [sys.executable, "-m", module]
    if params_file is not None:
        args += ["--ros-args", "--params-file", str(params_file)]
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=graph_env(domain_id))


def stop_node(proc: subprocess.Popen, timeout: float = 10.0,
              interrupt: bool = True) -> tuple[int, str]:
    """Wait for the process to end (after a SIGINT if `interrupt`), killing it after
    timeout [s]; (exit code, its output)."""
    if interrupt and proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        output, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        output, _ = proc.communicate()
    return proc.returncode, output


class GraphPeer(BackgroundNode):
    """A node in the test process: records every message of `subscribe` ({topic: type}),
    publishes on `publish` ({topic: type}); graph QoS; spins in a thread."""

    def __init__(self, domain_id: int, subscribe: Mapping[str, type],
                 publish: Mapping[str, type]) -> None:
        super().__init__("test_peer", domain_id)
        self.messages: dict[str, list] = {topic: [] for topic in subscribe}
        self._lock = threading.Lock()
        self._subscriptions = [
            self.node.create_subscription(
                msg_type, topic, lambda msg, topic=topic: self._record(topic, msg), GRAPH_QOS)
            for topic, msg_type in subscribe.items()
        ]
        self.publishers = {topic: self.node.create_publisher(msg_type, topic, GRAPH_QOS)
                           for topic, msg_type in publish.items()}

    def _record(self, topic: str, msg: Any) -> None:
        with self._lock:
            self.messages[topic].append(msg)

    def received(self, topic: str) -> list:
        """A copy of the messages received on topic so far."""
        with self._lock:
            return list(self.messages[topic])

    def publish(self, topic: str, msg: Any) -> None:
        """Publish msg on topic."""
        self.publishers[topic].publish(msg)

    def wait_for(self, condition: Callable[[], bool], timeout: float) -> bool:
        """Poll condition until true or timeout [s]."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if condition():
                return True
            time.sleep(0.01)
        return condition()

    def wait_matched(self, timeout: float) -> bool:
        """Wait until every publisher and subscription of the peer is matched (by the node
        under test)."""
        return self.wait_for(
            lambda: all(p.get_subscription_count() for p in self.publishers.values())
            and all(s.get_publisher_count() for s in self._subscriptions), timeout)

