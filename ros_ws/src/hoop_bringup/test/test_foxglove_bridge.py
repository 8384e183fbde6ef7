"""hoop_foxglove without a graph: its errors (a bad port, a port in use: exit 2 naming it).
Its log times are the recorder's (hoop_bringup.recorder.stamp_ns_of:
test_recorder_stamps.py)."""

from __future__ import annotations

import socket
import subprocess
import sys

import pytest
from hoop_graph.node import OBSERVER_NODES
from hoop_graph.testing import fresh_domain_id, graph_env

from hoop_bringup.foxglove_bridge import NODE_NAME
from hoop_bringup.launch import Launch, LaunchError, build_parser


def test_the_bridge_is_an_observer_of_the_handshake():
    assert NODE_NAME in OBSERVER_NODES


def bridge(*params: str) -> subprocess.CompletedProcess:
    args = [sys.executable, "-m", "hoop_bringup.foxglove_bridge", "--ros-args"]
    for param in params:
        args += ["-p", param]
    return subprocess.run(args, env=graph_env(fresh_domain_id()), capture_output=True,
                          text=True, timeout=120)


def test_a_bad_port_is_refused():
    result = bridge("port:=70000")
    assert result.returncode == 2 and "port must lie in [0, 65535]" in result.stderr
    with pytest.raises(LaunchError, match="--foxglove: port"):
        Launch(build_parser().parse_args(["--foxglove", "-1"]))


def test_a_port_in_use_is_named():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        result = bridge(f"port:={port}")
    assert result.returncode == 2
    assert f"cannot serve on 127.0.0.1:{port}" in result.stderr
