"""Recording onto a full disk (issue #16): the run ends with a clear error naming the
recorder and the full disk, and the bag is readable up to that point. The disk is a
2 MB tmpfs (root only: mount(8)); the run would write several MB."""

from __future__ import annotations

import os
import subprocess

import pytest

from hoop_bringup.bag.reader import iter_messages
from hoop_bringup.bag.recover import recover

pytestmark = pytest.mark.slow


@pytest.fixture
def small_disk(tmp_path):
    """A 2 MB tmpfs mounted at tmp_path/disk (skipped where mount is not allowed)."""
    disk = tmp_path / "disk"
    disk.mkdir()
    if os.geteuid() != 0:
        pytest.skip("mounting a small tmpfs needs root")
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(disk)],
                             capture_output=True, text=True, timeout=30)
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {mounted.stderr.strip()}")
    try:
        yield disk
    finally:
        subprocess.run(["umount", "-l", str(disk)], timeout=30, check=False)


def test_full_disk_ends_the_run_with_a_clear_error_and_a_readable_bag(small_disk, tmp_path,
                                                                     launch):
    out = small_disk / "run"
    result = launch(out, "--duration", "20", "--estimator", "truth_samples")
    assert result.returncode == 1, result.stdout + result.stderr
    assert "hoop_recorder ended unexpectedly (exit code 1)" in result.stderr
    assert "No space left on device" in result.stderr
    recovered = recover(out / "bag", tmp_path / "recovered")  # onto a disk with room
    assert recovered.message_count > 100
    stamps = [m.log_time_ns for m in iter_messages(recovered.bag_dir, ["/pole/joint_states"])]
    assert len(stamps) > 50 and stamps == sorted(stamps)
    assert stamps[-1] < 20 * 10**9  # the run did not record to its end
