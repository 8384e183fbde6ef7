"""Two lockstep runs with the same seed record the same message payloads, topic by topic
(the default graph: the camera with its pixel noise, and the camera estimator).
/diagnostics is left out: it is sent at wall-clock instants and carries wall-clock
figures (rates, real-time factor); so are the bag's log and publish times, which depend
on delivery order and the wall clock."""

from __future__ import annotations

from collections import defaultdict

import pytest
from hoop_graph.msg_conv import pose_arrays, stamp_ns

from hoop_bringup.bag.reader import iter_messages, iter_raw

pytestmark = pytest.mark.slow


def payloads(bag) -> dict[str, list[bytes]]:
    """The CDR payloads of each topic (but /diagnostics), in the order they were received
    (one publisher per topic: its order)."""
    data: dict[str, list[bytes]] = defaultdict(list)
    for raw in iter_raw(bag):
        if raw.topic != "/diagnostics":
            data[raw.topic].append(raw.data)
    return dict(data)


def test_same_seed_same_payloads(tmp_path, launch):
    runs = [launch(tmp_path / f"run{i}", "--duration", "2.0", "--seed", "7") for i in range(2)]
    for run in runs:
        assert run.returncode == 0, run.stdout + run.stderr
    first, second = (payloads(run.bag) for run in runs)
    assert sorted(first) == sorted(second)
    assert len(first["/pole/joint_states"]) == 401
    for topic in first:
        assert first[topic] == second[topic], topic

    # The seed matters: the estimates are noisy (PnP) versions of the truth.
    truth = {stamp_ns(m.message.header.stamp): pose_arrays(m.message.pose)[1]
             for m in iter_messages(runs[0].bag, ["/hoop/pose_truth"])}
    for m in iter_messages(runs[0].bag, ["/hoop/pose_estimate"]):
        error = pose_arrays(m.message.pose.pose)[1] - truth[stamp_ns(m.message.header.stamp)]
        assert 0.0 < abs(error).max() < 0.01
