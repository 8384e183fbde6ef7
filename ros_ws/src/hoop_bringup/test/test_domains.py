"""DDS domains of their own (hoop_graph.domains and hoop-launch's use of them, issue
#16; here with the launcher, since hoop_graph does not depend on hoop_bringup): a claimed
or given id is locked, no claim takes a locked one, and the tests' ids are disjoint from
the ids users give (ROS 2's portable 0..101) and from the ones hoop-launch claims
(200..232)."""

from __future__ import annotations

import subprocess
import sys

import pytest
from hoop_graph import domains
from hoop_graph.testing import DOMAIN_IDS


@pytest.fixture
def lock_dir(tmp_path, monkeypatch: pytest.MonkeyPatch):
    monkeypatch.setattr(domains, "LOCK_DIR", tmp_path)
    return tmp_path


def _held_elsewhere(lock_dir, domain: int) -> bool:
    """Another process cannot lock domain's file (flock, non-blocking)."""
    probe = subprocess.run([sys.executable, "-c", (
        "import fcntl, os, sys\n"
        f"fd = os.open({str(lock_dir / f'{domain}.lock')!r}, os.O_CREAT | os.O_RDWR)\n"
        "try:\n    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)\n"
        "except OSError:\n    sys.exit(3)\n")], timeout=30)
    return probe.returncode == 3


def test_a_held_id_is_skipped_and_a_given_one_is_locked(lock_dir) -> None:
    assert domains.hold_domain(150)
    assert _held_elsewhere(lock_dir, 150)
    assert not domains.hold_domain(150)  # one holder: a second lock of it fails
    assert domains.claim_domain([150, 151]) == 151
    with pytest.raises(RuntimeError, match="give one with --domain-id"):
        domains.claim_domain([150, 151], fallback=False)


def test_given_ids_are_locked_by_the_launcher(lock_dir, monkeypatch) -> None:
    from hoop_bringup import launch

    monkeypatch.setenv("ROS_DOMAIN_ID", "13")
    assert launch.graph_domain(None) == (13, "ROS_DOMAIN_ID")
    assert _held_elsewhere(lock_dir, 13)  # a test's claim skips it while the run goes
    assert launch.graph_domain(13) == (13, "--domain-id; held by another process")


def test_the_tests_range_is_disjoint_from_users_and_claims() -> None:
    from hoop_bringup.launch import LAUNCH_DOMAIN_IDS

    assert min(DOMAIN_IDS) > 101 and max(DOMAIN_IDS) < min(LAUNCH_DOMAIN_IDS)
    assert max(LAUNCH_DOMAIN_IDS) == domains.DOMAIN_ID_MAX
