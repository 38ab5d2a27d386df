"""A node's status file: what it tells `para-sim live` (or any launcher) on purpose, not in its log.

A node started with the parameter `status_file:=PATH` keeps one small JSON document there,
replaced atomically at each change of state, so a reader never sees half of one:

- the recorder: "recording" with the topics it records (live starts the drop once the
  monitor's are among them), then "finished" with the messages it wrote per topic;
- the viewer: "serving" with its WebSocket address;
- the simulator: "waiting", "running", then "finished" with the messages it published per
  topic and the rate it held;
- the monitor: "finished" with the messages it published, its coverage and its latency.

Every document carries the node's name, its state and the wall time (s since the epoch) at
which it entered each state so far (`since`). The log lines stay for people to read; nothing
parses them.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node

from para_sim_ros.errors import ConfigError
from para_sim_ros.fileio import atomic_write_text

#: The node parameter that names its status file ("" : none is written).
PARAMETER = "status_file"


class StatusFile:
    """One node's status file (a no-op without the parameter)."""

    def __init__(self, node: Node) -> None:
        try:  # read once at start: the file is where the node's launcher looks, not to be moved
            value = node.declare_parameter(PARAMETER, "", ParameterDescriptor(read_only=True)).value
        except (InvalidParameterTypeException, InvalidParameterValueException):
            raise ConfigError(PARAMETER, "expected a file path (a string)") from None
        self.path = Path(value) if value else None
        self.name = node.get_name()
        if self.path is not None:
            check_status_path(self.path, node=self.name)
        self.since: dict[str, float] = {}
        self.fields: dict[str, Any] = {}

    def write(self, state: str, **fields: Any) -> None:
        """Enter (or stay in) `state`, with these fields added to the ones written before."""
        if self.path is None:
            return
        self.since.setdefault(state, time.time())
        self.fields.update(fields)
        doc = {"node": self.name, "state": state, "since": self.since, **self.fields}
        atomic_write_text(self.path, json.dumps(_finite(doc), indent=1, sort_keys=True, allow_nan=False) + "\n")


#: The most of an existing file read to see whether it is this node's own status document, bytes.
STATUS_MAX_BYTES = 1 << 20


def check_status_path(path: Path, *, node: str) -> None:
    """Refuse (ConfigError, exit 2) a status file the node would replace but does not own.

    A status file is created new, or replaces the node's own previous status document (a
    regular file holding {"node": <this node's name>, "state": ...}); anything else — a file
    of the user's, the node's own parameter file, a directory, a FIFO, a device, a symbolic
    link — is left untouched and the node does not start. Its folder (or the nearest one that
    exists: the rest is made with the first document) must take a new file: the document is
    written beside it, then renamed over it. Nothing of a foreign file is quoted.
    """
    import os
    import stat
    import tempfile

    where = f"{PARAMETER}: {path}"
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise ConfigError(PARAMETER, f"{path} cannot be looked at ({exc.strerror})") from None
    if st is not None:
        if not stat.S_ISREG(st.st_mode):
            raise ConfigError(PARAMETER, f"{path} exists and is not a regular file: refusing to replace it")
        if not _own_status(path, node=node, size=st.st_size):
            raise ConfigError(PARAMETER, f"{path} exists and is not this node's status document: refusing to "
                                         "replace it (name a new file)")
    folder = path.parent
    while not folder.exists() and folder != folder.parent:  # made with the first document
        folder = folder.parent
    if not folder.is_dir():
        raise ConfigError(PARAMETER, f"{where}: {folder} is not a directory")
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=f".{path.name}.", suffix=".probe"):
            pass
    except OSError as exc:
        raise ConfigError(PARAMETER, f"{where}: cannot write in {folder} ({exc.strerror})") from None


def _own_status(path: Path, *, node: str, size: int) -> bool:
    """Whether a regular file is a status document this node wrote (never read past STATUS_MAX_BYTES)."""
    if size > STATUS_MAX_BYTES:
        return False
    try:
        doc = json.loads(path.read_bytes())
    except (OSError, ValueError):
        return False
    return isinstance(doc, dict) and doc.get("node") == node and isinstance(doc.get("state"), str)


def _finite(value: Any) -> Any:
    """The document with NaN and infinities as null (a latency before any tick): strict JSON."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    return value


def read_status(path: Path) -> dict[str, Any]:
    """A node's latest status document; {} if it has written none yet (the file is replaced whole)."""
    try:
        doc = json.loads(path.read_text())
    except FileNotFoundError:
        return {}
    return doc if isinstance(doc, dict) else {}
