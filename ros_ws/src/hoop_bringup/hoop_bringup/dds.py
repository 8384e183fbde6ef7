"""Fast DDS housekeeping: shared-memory files left behind by killed processes.

Fast DDS's shared-memory transport keeps, per participant and per port, files in
/dev/shm: a segment (``fastrtps_<id>`` / ``fastrtps_port<N>``, ``fastdds_`` in Fast DDS 3),
its lock file (``<segment>_el``) and, for ports, a named semaphore
(``sem.<segment>_mutex``). A process that exits cleanly removes its own; a SIGKILLed one
leaves them. A live process keeps its segments mapped and its lock files open, so a group
(segment, lock file, semaphore) that no process maps or holds open is stale.
"""

from __future__ import annotations

import os
from pathlib import Path

SHM_DIR = Path("/dev/shm")
_PREFIXES = ("fastrtps_", "fastdds_")
_SEMAPHORE_PREFIX = "sem."
_SEMAPHORE_SUFFIX = "_mutex"
_LOCK_SUFFIX = "_el"


def _segment_of(name: str) -> str | None:
    """The segment a Fast DDS shm file belongs to (its group key), or None if not Fast DDS."""
    if name.startswith(_SEMAPHORE_PREFIX) and name.endswith(_SEMAPHORE_SUFFIX):
        name = name[len(_SEMAPHORE_PREFIX) : -len(_SEMAPHORE_SUFFIX)]
    elif name.endswith(_LOCK_SUFFIX):
        name = name[: -len(_LOCK_SUFFIX)]
    return name if name.startswith(_PREFIXES) else None


def _paths_in_use(shm_dir: Path) -> set[str]:
    """Names of files in shm_dir that some live process maps or holds open."""
    prefix = f"{shm_dir}/"
    in_use: set[str] = set()
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            for line in (proc / "maps").read_text().splitlines():
                fields = line.split(maxsplit=5)  # address perms offset dev inode [path]
                if len(fields) == 6 and fields[5].startswith(prefix):
                    in_use.add(fields[5][len(prefix) :].removesuffix(" (deleted)"))
            for fd in (proc / "fd").iterdir():
                target = os.readlink(fd)
                if target.startswith(prefix):
                    in_use.add(target[len(prefix) :])
        except (FileNotFoundError, ProcessLookupError, PermissionError):
            continue  # the process ended meanwhile, or is not ours to inspect
    return in_use


def stale_shm_files(shm_dir: Path = SHM_DIR) -> list[Path]:
    """This user's Fast DDS shm files whose whole group no live process uses."""
    uid = os.getuid()
    groups: dict[str, list[Path]] = {}
    for path in shm_dir.iterdir():
        segment = _segment_of(path.name)
        if segment is not None:
            groups.setdefault(segment, []).append(path)
    in_use = {_segment_of(name) for name in _paths_in_use(shm_dir)}
    stale: list[Path] = []
    for segment, paths in sorted(groups.items()):
        if segment in in_use:
            continue
        try:
            if all(p.stat().st_uid == uid for p in paths):
                stale.extend(paths)
        except FileNotFoundError:
            continue  # removed meanwhile by its owner
    return stale


def clean_shm(shm_dir: Path = SHM_DIR) -> list[Path]:
    """Remove stale Fast DDS shm files (see stale_shm_files); returns the removed paths."""
    removed = []
    for path in stale_shm_files(shm_dir):
        try:
            path.unlink()
        except FileNotFoundError:
            continue
        removed.append(path)
    return removed
