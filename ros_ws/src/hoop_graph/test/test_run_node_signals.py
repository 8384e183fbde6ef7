"""`run_node`: a stop signal while the node is still being built ends the process at once
(exit 0), instead of after the build (a model or a controller design takes seconds)."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest
from hoop_graph.testing import fresh_domain_id, graph_env

BUILD_S = 120.0  # how long the child's make_node would take

CHILD = f"""
import sys, time
from hoop_graph.node import run_node

def make_node():
    print("building", flush=True)
    time.sleep({BUILD_S})
    raise AssertionError("the build was not interrupted")

sys.exit(run_node(make_node, "hoop_sim", ["child"]))
"""


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_stop_signal_during_the_build_ends_the_process(signum: signal.Signals) -> None:
    proc = subprocess.Popen([sys.executable, "-c", CHILD], env=graph_env(fresh_domain_id()),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "building", proc.stderr.read()
        proc.send_signal(signum)
        sent = time.monotonic()
        stdout, stderr = proc.communicate(timeout=BUILD_S / 2)
        took = time.monotonic() - sent
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, stdout + stderr
    assert "not interrupted" not in stderr
    assert took < BUILD_S / 2
