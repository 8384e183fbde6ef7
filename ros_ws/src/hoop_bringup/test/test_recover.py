"""Recovery of cut-off bags, and the hoop-bag command line."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from rclpy.serialization import serialize_message
from rosbags.rosbag2 import Reader

from hoop_bringup.bag.cli import main
from hoop_bringup.bag.errors import BagError
from hoop_bringup.bag.reader import bag_info, iter_raw
from hoop_bringup.bag.recover import recover
from hoop_bringup.bag.writer import BagWriter


def _cut_copy(bag: Path, dest: Path, size: int) -> Path:
    """A bag directory holding only the first `size` bytes of bag's MCAP file."""
    dest.mkdir()
    data = (bag / f"{bag.name}_0.mcap").read_bytes()
    (dest / f"{dest.name}_0.mcap").write_bytes(data[:size])
    return dest


def _sample_numbers(bag: Path, period_ns: int) -> dict[str, list[int]]:
    """Per topic, the numbers i of the sample messages in a bag (log time = i * period)."""
    found: dict[str, list[int]] = {}
    for message in iter_raw(bag):
        found.setdefault(message.topic, []).append(message.log_time_ns // period_ns)
    return found


def test_recover_complete_bag_keeps_everything(written_bag: Path, tmp_path: Path, samples) -> None:
    result = recover(written_bag, tmp_path / "copy")
    assert result.complete and result.stop_reason == ""
    assert result.message_count == samples.STEPS * len(samples.TYPES)
    assert bag_info(tmp_path / "copy")["message_count"] == result.message_count


@pytest.mark.parametrize("fraction", [0.5, 0.999])
def test_recover_cut_bag(written_bag: Path, tmp_path: Path, fraction: float, samples) -> None:
    size = (written_bag / f"{written_bag.name}_0.mcap").stat().st_size
    cut = _cut_copy(written_bag, tmp_path / "cut", int(size * fraction))
    with pytest.raises(BagError, match="hoop-bag recover"):
        bag_info(cut)
    result = recover(cut)
    assert result.bag_dir == tmp_path / "cut_recovered"
    assert not result.complete and result.stop_reason
    with Reader(result.bag_dir) as reader:
        assert reader.message_count == result.message_count > 0
    for numbers in _sample_numbers(result.bag_dir, samples.PERIOD_NS).values():
        assert numbers == list(range(len(numbers)))  # a gap-free prefix of the stream


def test_recover_after_flush_without_close(tmp_path: Path, samples) -> None:
    writer = BagWriter(tmp_path / "live", chunk_size=1 << 30)
    for i in range(50):
        data = serialize_message(samples.message("/pole/joint_states", i))
        writer.write("/pole/joint_states", "sensor_msgs/msg/JointState", data, i)
    writer.flush()  # what the 1 s timer does; the file is now as a SIGKILL would leave it
    snapshot = tmp_path / "snapshot"
    shutil.copytree(tmp_path / "live", snapshot)
    writer.close()
    result = recover(snapshot / "live_0.mcap", tmp_path / "out")
    assert result.message_counts == {"/pole/joint_states": 50}


def test_recover_errors(tmp_path: Path) -> None:
    (tmp_path / "junk.mcap").write_bytes(b"not an mcap file at all")
    with pytest.raises(BagError, match="not an MCAP file"):
        recover(tmp_path / "junk.mcap")
    with pytest.raises(BagError, match="no such bag"):
        recover(tmp_path / "missing")


def test_cli_info_recover_and_errors(written_bag: Path, tmp_path: Path, capsys) -> None:
    assert main(["info", str(written_bag)]) == 0
    out = capsys.readouterr().out
    assert "Storage id:        mcap" in out and "Messages:          1500" in out
    assert "Topic: /pole/joint_states | Type: sensor_msgs/msg/JointState | Count: 300" in out
    assert "Rate: 200.0 Hz" in out

    size = (written_bag / f"{written_bag.name}_0.mcap").stat().st_size
    cut = _cut_copy(written_bag, tmp_path / "cut", size // 2)
    assert main(["info", str(cut)]) == 2
    assert "hoop-bag recover" in capsys.readouterr().err
    assert main(["recover", str(cut), "--out", str(tmp_path / "fixed")]) == 0
    assert "Recovered" in capsys.readouterr().out
    assert main(["info", str(tmp_path / "fixed")]) == 0
    capsys.readouterr()

    assert main(["info", str(tmp_path / "missing")]) == 2
    assert "no such bag directory" in capsys.readouterr().err
    with pytest.raises(SystemExit) as usage:
        main(["frobnicate"])
    assert usage.value.code == 2
