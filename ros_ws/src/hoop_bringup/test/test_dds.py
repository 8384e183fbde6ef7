"""clean_shm removes Fast DDS shm file groups that no live process uses, and only those."""

from __future__ import annotations

from pathlib import Path

from hoop_bringup import dds


def test_clean_shm_keeps_groups_in_use(tmp_path: Path) -> None:
    names = [
        "fastrtps_dead01",
        "fastrtps_dead01_el",
        "fastrtps_port7413",
        "fastrtps_port7413_el",
        "sem.fastrtps_port7413_mutex",
        "fastdds_live02",
        "fastdds_live02_el",
        "sem.fastdds_port9_mutex",  # its port segment is held open below
        "fastdds_port9",
        "unrelated_file",
    ]
    for name in names:
        (tmp_path / name).write_bytes(b"\0" * 16)
    with (tmp_path / "fastdds_live02_el").open("rb"), (tmp_path / "fastdds_port9").open("rb"):
        removed = {p.name for p in dds.clean_shm(tmp_path)}
    assert removed == {
        "fastrtps_dead01",
        "fastrtps_dead01_el",
        "fastrtps_port7413",
        "fastrtps_port7413_el",
        "sem.fastrtps_port7413_mutex",
    }
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(set(names) - removed)
