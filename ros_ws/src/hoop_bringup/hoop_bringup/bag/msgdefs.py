"""Message definitions for MCAP schemas, assembled the way rosbag2 does.

rosbag2 (``LocalMessageDefinitionSource``) stores, for each type, the root ``.msg`` file
verbatim followed by every dependency, depth first, dependencies of one file in sorted
order, each one once, each preceded by::

    <newline>
    ================================================================================
    MSG: pkg/Name

Dependency names are written as the ``.msg`` files name them (``std_msgs/Header``);
a bare name is a type of the same package. The ``.msg`` and type-description ``.json``
files are those installed by the interface packages under ``<prefix>/share/<pkg>/msg/``,
searched in the prefixes of ``AMENT_PREFIX_PATH`` and then in ``sys.prefix``.
"""

from __future__ import annotations

import json
import os
import sys
from functools import cache
from pathlib import Path

from hoop_bringup.bag.errors import BagError

SEPARATOR = "=" * 80
PRIMITIVE_TYPES = frozenset(
    "bool byte char float32 float64 int8 uint8 int16 uint16 int32 uint32 int64 uint64 "
    "string wstring".split()
)


def normalize_type(type_name: str) -> str:
    """``pkg/Name`` or ``pkg/msg/Name`` -> ``pkg/msg/Name``; raises BagError otherwise."""
    parts = type_name.split("/")
    if len(parts) == 2 and all(parts):
        return f"{parts[0]}/msg/{parts[1]}"
    if len(parts) == 3 and all(parts):
        return type_name
    raise BagError(f"not a ROS 2 message type name: {type_name!r} (expected pkg/msg/Name)")


def _prefixes() -> list[Path]:
    """Install prefixes to search, AMENT_PREFIX_PATH first, without duplicates."""
    entries = os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) + [sys.prefix]
    return list(dict.fromkeys(Path(entry) for entry in entries if entry))


def _interface_file(type_name: str, suffix: str) -> Path | None:
    """The installed ``<Name><suffix>`` file of a ``pkg/msg/Name`` type, if any."""
    pkg, namespace, name = normalize_type(type_name).split("/")
    for prefix in _prefixes():
        path = prefix / "share" / pkg / namespace / f"{name}{suffix}"
        if path.is_file():
            return path
    return None


def _field_type_dependency(type_token: str, package: str) -> str | None:
    """Dependency named by a field's type token (``pkg/Name``), or None for a primitive."""
    base = type_token.split("[", 1)[0].split("<=", 1)[0]
    if base in PRIMITIVE_TYPES:
        return None
    if "/" in base:
        parts = base.split("/")
        return f"{parts[0]}/{parts[-1]}"
    if base == "Header" and _interface_file(f"{package}/msg/Header", ".msg") is None:
        return "std_msgs/Header"
    return f"{package}/{base}"


def _dependencies(text: str, package: str) -> list[str]:
    """Sorted names of the message types that the fields of a ``.msg`` text use."""
    found: set[str] = set()
    for line in text.splitlines():
        tokens = line.split()
        if len(tokens) < 2 or tokens[0].startswith("#"):
            continue
        dependency = _field_type_dependency(tokens[0], package)
        if dependency is not None:
            found.add(dependency)
    return sorted(found)


@cache
def _msg_text(type_name: str) -> str:
    path = _interface_file(type_name, ".msg")
    if path is None:
        raise BagError(
            f"no .msg definition installed for {type_name} (searched share/ of "
            f"{', '.join(str(p) for p in _prefixes())})"
        )
    return path.read_text(encoding="utf-8")


@cache
def message_definition(type_name: str) -> str:
    """Full ``ros2msg`` schema text of a type, with its dependencies, as rosbag2 writes it."""
    seen: set[str] = set()

    def append_recursive(name: str) -> str:
        text = _msg_text(normalize_type(name))
        result = text
        for dependency in _dependencies(text, name.split("/", 1)[0]):
            if dependency not in seen:
                seen.add(dependency)
                result += f"\n{SEPARATOR}\nMSG: {dependency}\n" + append_recursive(dependency)
        return result

    return append_recursive(normalize_type(type_name))


@cache
def type_hash(type_name: str) -> str:
    """RIHS01 type hash of a type from its installed type description, or '' if unknown."""
    full_name = normalize_type(type_name)
    path = _interface_file(full_name, ".json")
    if path is None:
        return ""
    hashes = json.loads(path.read_text(encoding="utf-8")).get("type_hashes", [])
    return next((h["hash_string"] for h in hashes if h["type_name"] == full_name), "")
