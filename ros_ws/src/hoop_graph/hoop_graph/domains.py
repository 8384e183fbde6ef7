"""DDS domains of their own: graphs (and test runs) on one machine never share a domain
unless told to, so that they cannot cross-talk (issue #16).

A domain id is claimed with an exclusive lock (flock) on a file under the temp dir, held
until the claiming process exits (the lock goes with the process, even on SIGKILL).
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

LOCK_DIR = Path(tempfile.gettempdir()) / "hoop_ros_domains"
DOMAIN_ID_MAX = 232  # the largest id Fast DDS's port mapping allows (ROS 2: 0..232)
_held: list[int] = []  # lock files of the domains this process holds (kept to its exit)


def hold_domain(domain: int) -> bool:
    """Lock domain's file until this process exits; False if another process holds it (a
    given id is locked too, so that no claim takes the id of a run that was given it)."""
    LOCK_DIR.mkdir(exist_ok=True)
    fd = os.open(LOCK_DIR / f"{domain}.lock", os.O_CREAT | os.O_RDWR, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return False
    _held.append(fd)
    return True


def claim_domain(ids: Sequence[int], fallback: bool = True) -> int:
    """A domain id of `ids` that no other process holds, locked until this process exits
    (starting the search at a pid-dependent place). When every one is taken: that place's
    id if `fallback`, else RuntimeError."""
    start = os.getpid() % len(ids)
    for i in range(len(ids)):
        domain = ids[(start + i) % len(ids)]
        if hold_domain(domain):
            return domain
    if not fallback:
        raise RuntimeError(f"every DDS domain of {ids[0]}..{ids[-1]} is held by another "
                           f"process (lock files in {LOCK_DIR}): give one with --domain-id")
    return ids[start]


def check_domain_id(value: int) -> int:
    """value, if a valid ROS 2 domain id (0..232); ValueError otherwise."""
    if not 0 <= value <= DOMAIN_ID_MAX:
        raise ValueError(f"DDS domain id {value} out of range 0..{DOMAIN_ID_MAX}")
    return value
