"""The stick's bulk messages read straight from their CDR bytes by numpy, without rclpy.

A 1,000-pose PoseArray decoded field by field (mcap-ros2's decoder, rclpy's conversion) costs
milliseconds a message; a recording of a 1,000-jumper drop at 50 Hz holds 9,000 of them and as
many MultiDOFJointTrajectory twists. Their doubles sit at one stride after a short header, so
numpy reads them in one view each. CDR (OMG XCDR1, as rmw_fastrtps writes it): a 4-byte
encapsulation (0x00 0x01 little-endian, 0x00 0x00 big-endian), then every field aligned to its
own size counted from after the encapsulation; a string is a uint32 length (with its NUL) and
its bytes, a sequence a uint32 count and its elements. Raises ValueError for a buffer that is
cut short, foreign or has bytes left over, so a damaged message is refused, never half-read.
"""

from __future__ import annotations

import struct
from collections.abc import Callable

import numpy as np

#: diagnostic_msgs/DiagnosticStatus WARN, the level byte as diagnostic_array gives it (an int).
WARN = 1
#: ... and ERROR (the paper's criterion failed: the monitor's airdrop/critical/<pair>).
ERROR = 2
#: Doubles per geometry_msgs/Pose (position x, y, z; orientation x, y, z, w) and per Twist (linear, angular).
POSE_DOUBLES, TWIST_DOUBLES = 7, 6


def align(offset: int, n: int) -> int:
    """Offset rounded up to a multiple of n (CDR alignment, counted from after the encapsulation)."""
    return (offset + n - 1) // n * n


class _Cursor:
    """A read position in a CDR body, with its byte order (scalars by struct, arrays by numpy)."""

    def __init__(self, data: bytes, what: str) -> None:
        if len(data) < 4 or data[0] != 0x00 or data[1] not in (0x00, 0x01):
            raise ValueError(f"not a CDR {what}")
        self.order = "<" if data[1] == 0x01 else ">"
        self.uint32 = struct.Struct(self.order + "I")
        self.body = bytes(data[4:])
        self.size = len(self.body)
        self.at = 0
        self.what = what

    def take(self, size: int, alignment: int) -> int:
        """The offset of the next `size` bytes at `alignment`; the cursor moves past them."""
        start = align(self.at, alignment)
        if start + size > self.size:
            raise ValueError(f"a {self.what} cut short")
        self.at = start + size
        return start

    def u32(self) -> int:
        value: int = self.uint32.unpack_from(self.body, self.take(4, 4))[0]
        return value

    def stamp(self) -> float:
        """A builtin_interfaces/Time (int32 sec, uint32 nanosec) in s."""
        sec, nanosec = struct.unpack_from(self.order + "iI", self.body, self.take(8, 4))
        return int(sec) + int(nanosec) * 1e-9

    def string(self) -> str:
        text, self.at = _text(self.body, self.at, self.uint32.unpack_from, self.what)
        return text

    def doubles(self, n: int) -> np.ndarray:
        """N float64 as a fresh native array."""
        offset = self.take(8 * n, 8) if n else self.at
        return np.frombuffer(self.body, f"{self.order}f8", count=n, offset=offset).astype(float)

    def end(self, slack: int = 0) -> None:
        """Nothing but CDR's final padding (to 4 bytes, and `slack` bytes more) may follow the last field."""
        if self.size - self.at > 3 + slack:
            raise ValueError(f"a {self.what} with {self.size - self.at} bytes left over")


def pose_array(data: bytes) -> tuple[float, np.ndarray]:
    """A geometry_msgs/msg/PoseArray: (stamp s, poses n × 7: position x, y, z m, orientation x, y, z, w)."""
    c = _Cursor(data, "PoseArray")
    t = c.stamp()
    c.string()  # frame_id
    n = c.u32()
    rows = c.doubles(POSE_DOUBLES * n).reshape(n, POSE_DOUBLES)
    c.end()
    return t, rows


def deployment_names(ids: list[str] | tuple[str, ...]) -> list[str]:
    """airdrop/deployment's joints: `<id>/trailing` for every jumper, then `<id>/canopy` (its writer's and readers')."""
    return [f"{i}/trailing" for i in ids] + [f"{i}/canopy" for i in ids]


class _Names:
    """A stick message's joint names, the same strings tick after tick: read once, then known by their bytes.

    The bytes of the last message's names block are kept (from the end of frame_id, its padding
    included, with where it began mod 4 and the byte order: the same bytes mean the same names
    there); a message whose names block is those bytes again takes the same list.
    """

    def __init__(self) -> None:
        self.block = b""
        self.phase = (0, "<")
        self.names: list[str] = []

    def read(self, c: _Cursor) -> list[str]:
        """The names at the cursor (a uint32 count and the strings); the cursor moves past them."""
        start = c.at
        if self.block and (start % 4, c.order) == self.phase and c.body[start:start + len(self.block)] == self.block:
            c.at = start + len(self.block)
            return self.names
        names = [c.string() for _ in range(c.u32())]
        self.block, self.phase, self.names = c.body[start:c.at], (start % 4, c.order), names
        return names


class JointVelocities:
    """Reads trajectory_msgs/msg/MultiDOFJointTrajectory: (stamp s, joint names, first point's velocities n × 6).

    The stick's twists carry one point whose velocities are the jumpers' (linear, angular); a
    message without points has none (0 × 6). Every point's fields are read through, so a
    damaged later point is refused too. The joint names are the same 1,000 strings tick after
    tick: the bytes of the last message's names are kept, and a message whose names block is
    those bytes again takes the same list without reading each string.
    """

    def __init__(self) -> None:
        self.names = _Names()

    def __call__(self, data: bytes) -> tuple[float, list[str], np.ndarray]:
        """One message's stamp, names and velocities."""
        c = _Cursor(data, "MultiDOFJointTrajectory")
        t = c.stamp()
        c.string()  # frame_id
        names = self.names.read(c)
        velocities = np.zeros((0, TWIST_DOUBLES))
        for k in range(c.u32()):
            c.doubles(POSE_DOUBLES * c.u32())  # transforms: translation, rotation
            v = c.doubles(TWIST_DOUBLES * c.u32()).reshape(-1, TWIST_DOUBLES)
            c.doubles(TWIST_DOUBLES * c.u32())  # accelerations
            c.take(8, 4)  # time_from_start
            if k == 0:
                velocities = v
        c.end()
        return t, names, velocities


#: Bytes past a JointState's last field that rclpy's own serialize_message leaves (8, uninitialised:
#: seen for every JointState, the empty one too); the simulator's messages are made from such a template.
JOINT_STATE_SLACK = 8


class JointPositions:
    """Reads sensor_msgs/msg/JointState: (stamp s, joint names, positions); velocity and effort read through.

    airdrop/deployment's names are the same strings tick after tick: kept as JointVelocities
    keeps the twists' (the same bytes at the same alignment are the same names).
    """

    def __init__(self) -> None:
        self.names = _Names()

    def __call__(self, data: bytes) -> tuple[float, list[str], np.ndarray]:
        """One message's stamp, names and positions."""
        c = _Cursor(data, "JointState")
        t = c.stamp()
        c.string()  # frame_id
        names = self.names.read(c)
        position = c.doubles(c.u32())
        c.doubles(c.u32())  # velocity
        c.doubles(c.u32())  # effort
        c.end(slack=JOINT_STATE_SLACK)
        return t, names, position


def _text(body: bytes, at: int, unpack: Callable[[bytes, int], tuple[int]], what: str) -> tuple[str, int]:
    """The CDR string at `at` (its length aligned to 4) and the offset after it: the statuses' inner loop."""
    at = (at + 3) & ~3
    if at + 4 > len(body):
        raise ValueError(f"a {what} cut short")
    end = at + 4 + unpack(body, at)[0]
    if end > len(body) or end == at + 4 or body[end - 1] != 0:
        raise ValueError(f"a {what} cut short or a string without its terminating NUL")
    return body[at + 4:end - 1].decode(), end


def diagnostic_array(data: bytes) -> tuple[float, list[tuple[int, str, dict[str, str]]]]:
    """A diagnostic_msgs/msg/DiagnosticArray: (stamp s, [(level, name, {key: value})] per status).

    The message and hardware_id of each status are read past, not kept. A key given twice keeps
    its last value (as a dict made from the decoded message would). The statuses' strings are
    read by one plain function on the bytes, the cursor's own string reader (a 400-status array,
    8,000 strings, 7.4 ms).
    """
    c = _Cursor(data, "DiagnosticArray")
    t = c.stamp()
    c.string()  # frame_id
    count = c.u32()
    body, at, unpack, what = c.body, c.at, c.uint32.unpack_from, c.what
    statuses = []
    for _ in range(count):
        if at >= len(body):
            raise ValueError(f"a {what} cut short")
        level = body[at]
        name, at = _text(body, at + 1, unpack, what)
        _, at = _text(body, at, unpack, what)  # message
        _, at = _text(body, at, unpack, what)  # hardware_id
        at = (at + 3) & ~3
        if at + 4 > len(body):
            raise ValueError(f"a {what} cut short")
        pairs = unpack(body, at)[0]
        at += 4
        values = {}
        for _ in range(pairs):
            key, at = _text(body, at, unpack, what)
            values[key], at = _text(body, at, unpack, what)
        statuses.append((level, name, values))
    c.at = at
    c.end()
    return t, statuses
