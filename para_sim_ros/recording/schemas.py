"""ros2msg schemas assembled from the installed .msg files, each dependency once (rosbag2's layout)."""

from __future__ import annotations

import os
import re
import sys
from functools import cache
from pathlib import Path

SEPARATOR = "=" * 80
PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
              "uint32", "int64", "uint64", "string", "wstring"}
#: Types whose CDR payload starts with a stamp (sec, nanosec) we can read as publish time.
_STAMP_FIRST = {"std_msgs/Header", "builtin_interfaces/Time"}


class SchemaError(LookupError):
    """A message type's .msg definition cannot be found."""


def _share_dirs() -> list[Path]:
    """Where installed packages keep share/<pkg>/msg: this interpreter's prefix, then AMENT_PREFIX_PATH."""
    dirs = [Path(sys.prefix) / "share"]
    dirs += [Path(p) / "share" for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    return dirs


def normalise(type_name: str) -> tuple[str, str]:
    """'geometry_msgs/msg/Pose' or 'geometry_msgs/Pose' -> ('geometry_msgs', 'Pose')."""
    parts = type_name.split("/")
    if len(parts) == 3 and parts[1] == "msg":
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise SchemaError(f"not a message type name: {type_name!r}")


@cache
def msg_text(pkg: str, name: str) -> str:
    """The .msg file text of pkg/msg/name."""
    for share in _share_dirs():
        path = share / pkg / "msg" / f"{name}.msg"
        if path.is_file():
            return path.read_text(encoding="utf-8")
    raise SchemaError(f"no {pkg}/msg/{name}.msg under {[str(d) for d in _share_dirs()]}")


def field_types(text: str, pkg: str) -> list[tuple[str, str]]:
    """(pkg, Type) of every non-primitive field of a .msg text, in order (constants skipped)."""
    out = []
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        words = line.split()
        if len(words) < 2 or "=" in words[1]:
            continue  # a constant, or malformed
        base = re.sub(r"\[.*\]$", "", words[0])
        base = re.sub(r"<=\d+$", "", base)
        if base in PRIMITIVES:
            continue
        if base == "Header":
            out.append(("std_msgs", "Header"))
        elif "/" in base:
            out.append(normalise(base))
        else:
            out.append((pkg, base))
    return out


@cache
def definition(type_name: str) -> str:
    """The ros2msg schema data: the type's text, then each dependency once after a separator."""
    pkg, name = normalise(type_name)
    seen: list[tuple[str, str]] = []

    def visit(p: str, n: str) -> None:
        for dep in field_types(msg_text(p, n), p):
            if dep not in seen and dep != (pkg, name):
                seen.append(dep)
                visit(*dep)

    visit(pkg, name)
    parts = [msg_text(pkg, name).rstrip("\n")]
    for p, n in seen:
        parts.append(f"{SEPARATOR}\nMSG: {p}/{n}\n{msg_text(p, n).rstrip()}")
    return "\n".join(parts) + "\n"


def stamped(type_name: str) -> bool:
    """Whether the type's first field is a Header or a Time, so its CDR starts with the stamp."""
    pkg, name = normalise(type_name)
    for raw in msg_text(pkg, name).splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        head = line.split()[0]
        if head == "Header":
            return True
        return ("/".join(normalise(head)) if "/" in head else f"{pkg}/{head}") in _STAMP_FIRST
    return False
