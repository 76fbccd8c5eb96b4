"""Message definitions for MCAP schemas (``ros2msg`` encoding) and type hashes, read from the ament index.

The schema of a type is its ``.msg`` text followed, for each type it uses (recursively), by a line of 80
``=`` and ``MSG: package/Name`` and that type's text: the layout rosbag2 and the MCAP ros2 profile use.
"""
from __future__ import annotations

import json
import re
import sys
from functools import lru_cache
from pathlib import Path

PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32",
              "int64", "uint64", "string", "wstring"}
SEPARATOR = "=" * 80


def _share(package: str) -> Path:
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        return Path(get_package_share_directory(package))
    except PackageNotFoundError:
        fallback = Path(sys.prefix) / "share" / package  # the PyPI ROS wheels install their share/ here
        if fallback.is_dir():
            return fallback
        raise


@lru_cache(maxsize=None)
def message_text(type_name: str) -> str:
    package, _, name = type_name.split("/")
    return (_share(package) / "msg" / f"{name}.msg").read_text()


def _dependencies(type_name: str) -> list[str]:
    package = type_name.split("/")[0]
    found = []
    for line in message_text(type_name).splitlines():
        line = line.split("#", 1)[0].strip()
        if not line or "=" in line.split()[0]:
            continue
        field_type = re.sub(r"\[.*\]$", "", line.split()[0])
        field_type = re.sub(r"<=\d+$", "", field_type)
        if field_type in PRIMITIVES or (len(line.split()) > 2 and line.split()[2].startswith("=")):
            continue
        if "/" not in field_type:
            field_type = f"{package}/{field_type}"
        pkg, name = field_type.split("/")[0], field_type.split("/")[-1]
        found.append(f"{pkg}/msg/{name}")
    return found


@lru_cache(maxsize=None)
def schema_text(type_name: str) -> str:
    """The full ros2msg definition of ``type_name`` with its dependencies."""
    ordered, stack, seen = [], list(reversed(_dependencies(type_name))), set()
    while stack:
        dependency = stack.pop()
        if dependency in seen:
            continue
        seen.add(dependency)
        ordered.append(dependency)
        stack.extend(reversed(_dependencies(dependency)))
    parts = [message_text(type_name).rstrip("\n")]
    for dependency in ordered:
        package, _, name = dependency.split("/")
        parts.append(f"{SEPARATOR}\nMSG: {package}/{name}\n{message_text(dependency).rstrip(chr(10))}")
    return "\n".join(parts) + "\n"


@lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """The RIHS01 type-description hash of a type (from the generated ``.json``), or '' if not available."""
    package, _, name = type_name.split("/")
    try:
        description = json.loads((_share(package) / "msg" / f"{name}.json").read_text())
    except (OSError, ValueError):
        return ""
    for entry in description.get("type_hashes", []):
        if entry.get("type_name") == type_name:
            return entry.get("hash_string", "")
    return ""
