"""The stick's messages serialised without rclpy's element-by-element conversion.

rclpy converts a message to CDR field by field in Python: a 1,000-pose PoseArray took 58 ms to
serialise, a 1,000-jumper marker array 10 ms, a 400-status warning array 19.6 ms, more than a
tick leaves. The simulator's and the monitor's big messages are made here instead: the stick's
arrays spliced by numpy into a message rclpy serialised once per shape, the transforms and the
warnings laid out by hand. test_messages deserialises every kind and compares it with rclpy's.
(messages.py makes the rclpy message objects; recording/cdr.py reads the bytes back.)
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence

import numpy as np
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Point, Pose, PoseArray, Quaternion, Twist, Vector3
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA, Header
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint
from visualization_msgs.msg import Marker, MarkerArray

from para_sim_ros.recording.cdr import align, deployment_names
from para_sim_ros.ros.messages import FRAME, HARDWARE_ID, header, path_quaternions, stamp, value_text

#: One DiagnosticStatus as StatusesCdr writes it: level, name, message, [(key, value)].
Status = tuple[bytes, str, str, list[tuple[str, object]]]


def pair_status(level: bytes, kind: str, pair: tuple[str, str], text: str, **values: object) -> Status:
    """The monitor's status of a pair: `airdrop/<kind>/<leader>-<follower>`, its text after the pair's name.

    The key-values are leader, follower, then `values` in order (as messages.status would make them).
    """
    a, b = pair
    return level, f"airdrop/{kind}/{a}-{b}", f"{a}-{b} {text}", [("leader", a), ("follower", b), *values.items()]


class StatusesCdr:
    """A diagnostic_msgs/DiagnosticArray written straight to little-endian CDR, as rclpy would serialise it.

    The monitor's warnings at 1,000 jumpers hold hundreds of statuses of ten key-values each:
    made as messages and serialised by rclpy they cost ~20 ms a tick (400 statuses, measured),
    a tick's whole budget at 50 Hz. Here each string is its length, bytes and NUL at its CDR
    alignment (4 for the length, counted from after the encapsulation, which is itself 4 bytes,
    so the buffer's own length gives it); the constant strings (keys, hardware id) are made once
    per alignment. test_messages checks the bytes against rclpy's own.
    """

    def __init__(self) -> None:
        self.buf = bytearray()
        self.cached: dict[tuple[str, int], bytes] = {}

    def _constant(self, text: str) -> None:
        key = (text, len(self.buf) % 4)
        data = self.cached.get(key)
        if data is None:
            start = len(self.buf)
            _put_string(self.buf, text)
            data = self.cached[key] = bytes(self.buf[start:])
            return
        self.buf += data

    def message(self, t: float, statuses: Sequence[Status]) -> bytes:
        """The array at sim time t of (level, name, message, [(key, value)]) statuses (values as key_values)."""
        self.buf = bytearray(b"\x00\x01\x00\x00")
        self.buf += _stamp_bytes(t)
        self._constant(FRAME)
        self.buf += _PADS[-len(self.buf) % 4] + _U32.pack(len(statuses))
        for level, name, text, values in statuses:
            self.buf += level
            _put_string(self.buf, name)
            _put_string(self.buf, text)
            self._constant(HARDWARE_ID)
            self.buf += _PADS[-len(self.buf) % 4] + _U32.pack(len(values))
            for key, value in values:
                self._constant(key)
                _put_string(self.buf, value_text(value))
        return bytes(self.buf)


#: Zero padding of 0 to 3 bytes, by how many are needed; a little-endian uint32.
_PADS = (b"", b"\x00", b"\x00\x00", b"\x00\x00\x00")


_U32 = struct.Struct("<I")


def _put_string(buf: bytearray, text: str) -> None:
    """A CDR string onto a little-endian message buffer: its length aligned to 4, the bytes, a NUL.

    Alignment counts from after the 4-byte encapsulation, which the buffer holds, so the
    buffer's own length gives it.
    """
    raw = text.encode()
    buf += _PADS[-len(buf) % 4]
    buf += _U32.pack(len(raw) + 1)
    buf += raw
    buf += b"\x00"


#: Distinct, improbable doubles marking the sentinel element of sequence k.
_MARK = 1.2345678901234567e-299


def _sentinel(k: int, width: int) -> np.ndarray:
    """The sentinel element (width doubles) of the k-th spliced sequence in one message."""
    return _MARK * (1.0 + k + np.arange(width) / 64.0)


def splice(one: bytes, two: bytes, elements: list[np.ndarray]) -> bytes:
    """`one` with sentinel sequence k (count 1) replaced by the rows of elements[k] (float64, n × width).

    `two` is the same message serialised with two sentinel elements in every spliced sequence:
    the count is the word, 4 or 8 bytes before the first sentinel (CDR pads a double to 8), that
    reads 1 in `one` and 2 in `two`. Never found by its content alone: rclpy leaves padding
    bytes uninitialised, and a padding word that happened to read 1 was taken for the count.
    """
    if one[1] != 0x01 or two[1] != 0x01:
        raise ValueError("expected little-endian CDR (this machine's rclpy writes it)")
    out = bytearray(one)
    shift, at_two = 0, 0
    for k, rows in enumerate(elements):
        rows = np.ascontiguousarray(rows, dtype="<f8")
        mark = _sentinel(k, rows.shape[1]).astype("<f8").tobytes()
        i, j = out.index(mark, shift), two.index(mark, at_two)
        back = [d for d in (4, 8) if out[i - d:i - d + 4] == b"\x01\x00\x00\x00"
                and two[j - d:j - d + 4] == b"\x02\x00\x00\x00"]
        if len(back) != 1:
            raise ValueError("cannot locate the count of a spliced sequence")
        out[i - back[0]:i - back[0] + 4] = len(rows).to_bytes(4, "little")
        out[i:i + len(mark)] = rows.tobytes()
        shift, at_two = i + rows.nbytes, j + 2 * len(mark)
    return bytes(out)


#: The stamp the cached templates are serialised with (2033, an improbable nanosecond); its 8 CDR
#: bytes are found and overwritten with each tick's stamp.
_MARKED = Time(sec=2_000_000_001, nanosec=987_654_321)


_STAMP_MARK = _MARKED.sec.to_bytes(4, "little") + _MARKED.nanosec.to_bytes(4, "little")


#: Shapes of stick messages kept serialised (a marker array's canopy groups change as canopies fill).
_TEMPLATES_KEPT = 256


_templates: dict[tuple[object, ...], tuple[bytes, bytes, list[int]]] = {}


def _stamp_bytes(t: float) -> bytes:
    """The CDR bytes (int32 sec, uint32 nanosec, little-endian) of sim time t."""
    st = stamp(t)
    return int(st.sec).to_bytes(4, "little", signed=True) + int(st.nanosec).to_bytes(4, "little")


def _twice(t: float, key: tuple[object, ...], build: Callable[[Header, int], object], headers: int
           ) -> tuple[bytes, bytes]:
    """A stick message at t serialised with one and with two sentinel elements in each spliced sequence.

    build(header, m) makes the message with m sentinel elements, every header the one given.
    rclpy builds and converts it element by element (a 1,000-jumper marker array with its
    canopy groups took 10 ms a tick), so it is serialised once per shape `key`, with a marked
    stamp, and each tick writes its stamp over the `headers` marks. A shape whose marks do not
    come out `headers` times in each (never seen) is serialised afresh every time.
    """
    from rclpy.serialization import serialize_message

    cached = _templates.get(key)
    if cached is None:
        mark = Header(stamp=_MARKED, frame_id=FRAME)
        one, two = serialize_message(build(mark, 1)), serialize_message(build(mark, 2))
        at_one, at_two = _marks(one), _marks(two)
        if len(at_one) != headers or len(at_two) != headers:
            return serialize_message(build(header(t), 1)), serialize_message(build(header(t), 2))
        if len(_templates) >= _TEMPLATES_KEPT:
            _templates.pop(next(iter(_templates)))
        cached = _templates[key] = (one, two, at_one)
    one, two, at_one = cached
    words = _stamp_bytes(t)
    out = bytearray(one)
    for at in at_one:
        out[at:at + 8] = words
    return bytes(out), two  # `two` only locates the sequence counts for splice: its stamps never reach a message


def _marks(data: bytes) -> list[int]:
    """Offsets of the marked stamp in a serialised template."""
    out, at = [], data.find(_STAMP_MARK)
    while at >= 0:
        out.append(at)
        at = data.find(_STAMP_MARK, at + 8)
    return out


def pose_array_cdr(t: float, position: np.ndarray, direction: np.ndarray, yaw: np.ndarray) -> bytes:
    """geometry_msgs/PoseArray of every jumper in exit order (position 3 × n m, path direction 3 × n), as CDR."""
    mark = _sentinel(0, 7)
    sentinel = Pose(position=Point(x=mark[0], y=mark[1], z=mark[2]),
                    orientation=Quaternion(x=mark[3], y=mark[4], z=mark[5], w=mark[6]))
    rows = np.hstack([np.asarray(position, float).T, path_quaternions(np.asarray(direction, float), yaw)])
    return splice(*_twice(t, ("poses",), lambda h, m: PoseArray(header=h, poses=[sentinel] * m), 1), [rows])


def twists_cdr(t: float, ids: Sequence[str], velocity: np.ndarray) -> bytes:
    """trajectory_msgs/MultiDOFJointTrajectory: joint_names = ids, one point whose velocities are the jumpers' (m/s)."""
    mark = _sentinel(0, 6)
    twist = Twist(linear=Vector3(x=mark[0], y=mark[1], z=mark[2]), angular=Vector3(x=mark[3], y=mark[4], z=mark[5]))
    rows = np.hstack([np.asarray(velocity, float).T, np.zeros((np.shape(velocity)[1], 3))])
    names = list(ids)
    return splice(*_twice(t, ("twists", tuple(names)), lambda h, m: MultiDOFJointTrajectory(
        header=h, joint_names=names, points=[MultiDOFJointTrajectoryPoint(velocities=[twist] * m)]), 1), [rows])


def deployment_cdr(t: float, ids: Sequence[str], segment: np.ndarray, radius: np.ndarray) -> bytes:
    """sensor_msgs/JointState of the systems' deployment: what the clearance needs beyond a pose.

    Two prismatic "joints" a jumper (deployment_names): `<id>/trailing`, the length of the
    system trailing behind the jumper along its path (the paid-out lines and bag while
    deploying; the lines and the canopy's unopened part once stretched), m; `<id>/canopy`, the
    canopy disc's projected radius (0 before line stretch), m. Engine.parts()'s segment and
    radius as they are; the disc sits the lines' L0 behind the jumper once stretched.
    """
    mark = _sentinel(0, 1)[0]
    key = tuple(ids)
    shape = _deployment_shapes.get(key)
    if shape is None:  # the names, and the bytes rclpy leaves past the last field, once per stick
        names = deployment_names(key)
        probe = splice(*_twice(0.0, ("deployment", key), lambda h, m: JointState(
            header=h, name=names, position=[mark] * m), 1), [np.zeros((2 * len(key), 1))])
        if len(_deployment_shapes) >= _TEMPLATES_KEPT:
            _deployment_shapes.pop(next(iter(_deployment_shapes)))
        shape = _deployment_shapes[key] = (names, len(probe) - _joint_state_end(probe))
    names, extra = shape
    rows = np.concatenate([np.asarray(segment, float), np.asarray(radius, float)])[:, None]
    data = splice(*_twice(t, ("deployment", key), lambda h, m: JointState(
        header=h, name=names, position=[mark] * m), 1), [rows])
    # rclpy's serialize_message leaves 8 bytes past a JointState's last field (cdr.JOINT_STATE_SLACK):
    # cut, so a strict reader (rosbags) finds the message exactly as long as its fields
    return data[:len(data) - extra]


#: Per stick (its ids): airdrop/deployment's joint names and the bytes past its last field.
_deployment_shapes: dict[tuple[str, ...], tuple[list[str], int]] = {}


def _joint_state_end(data: bytes) -> int:
    """The offset just past a little-endian JointState's effort count (empty velocity and effort), CDR-padded to 4."""
    at = 4 + 8  # encapsulation, stamp
    at = _skip_string(data, at)  # frame_id
    count = int.from_bytes(data[at:at + 4], "little")
    at += 4
    for _ in range(count):
        at = _skip_string(data, at)
    at = align(at - 4, 4) + 4
    n = int.from_bytes(data[at:at + 4], "little")
    at += 4
    at = align(at - 4, 8) + 4 if n else at
    at += 8 * n
    at = align(at - 4, 4) + 4 + 8  # the velocity and effort counts (0 each)
    return at


def _skip_string(data: bytes, at: int) -> int:
    """The offset past the CDR string at `at` (its length aligned to 4 from after the encapsulation)."""
    at = align(at - 4, 4) + 4
    return at + 4 + int.from_bytes(data[at:at + 4], "little")


def _marker(h: Header, ns: str, mid: int, kind: int, color: tuple[float, float, float, float]) -> Marker:
    """A marker with the common fields set (lifetime 1 s so stale ones vanish)."""
    m = Marker(header=h, ns=ns, id=mid, type=kind, action=Marker.ADD)
    m.color = ColorRGBA(r=color[0], g=color[1], b=color[2], a=color[3])
    m.lifetime = Duration(sec=1, nanosec=0)
    m.pose.orientation.w = 1.0
    return m


def _list_marker(h: Header, ns: str, mid: int, kind: int, color: tuple[float, float, float, float],
                 scale: tuple[float, float, float], k: int, m: int) -> Marker:
    """A SPHERE_LIST/LINE_LIST marker whose points are m copies of sentinel k (spliced by stick_markers_cdr)."""
    marker = _marker(h, ns, mid, kind, color)
    marker.scale = Vector3(x=scale[0], y=scale[1], z=scale[2])
    mark = _sentinel(k, 3)
    marker.points = [Point(x=mark[0], y=mark[1], z=mark[2])] * m
    return marker


def stick_markers_cdr(t: float, jumper: np.ndarray, canopy: np.ndarray, diameter: np.ndarray) -> bytes:
    """visualization_msgs/MarkerArray of the stick: jumpers, lines, and canopies grouped by size.

    A DELETEALL first (so a group that emptied vanishes), one SPHERE_LIST of jumpers, one
    LINE_LIST of lines (jumper to canopy) and per canopy diameter (rounded to 0.1 m) one
    SPHERE_LIST of flattened spheres sized by it: a handful of markers whatever the stick's size.
    """
    jumper, canopy = np.asarray(jumper, float).T, np.asarray(canopy, float).T
    sizes = np.round(np.maximum(np.asarray(diameter, float), 0.3), 1)
    groups = np.unique(sizes)
    lines = np.empty((2 * len(jumper), 3))
    lines[0::2], lines[1::2] = jumper, canopy
    rows = [jumper, lines, *(canopy[sizes == d] for d in groups)]

    def build(h: Header, m: int) -> MarkerArray:
        markers = [Marker(header=h, action=Marker.DELETEALL),
                   _list_marker(h, "jumpers", 0, Marker.SPHERE_LIST, (0.2, 0.3, 0.9, 1.0), (0.6, 0.6, 1.8), 0, m),
                   _list_marker(h, "lines", 0, Marker.LINE_LIST, (0.8, 0.8, 0.8, 1.0), (0.05, 0.0, 0.0), 1, m)]
        markers += [_list_marker(h, "canopies", g, Marker.SPHERE_LIST, (1.0, 0.6, 0.1, 0.8),
                                 (float(d), float(d), max(0.15 * float(d), 0.2)), 2 + g, m)
                    for g, d in enumerate(groups)]
        return MarkerArray(markers=markers)

    return splice(*_twice(t, ("markers", tuple(groups.tolist())), build, 3 + len(groups)), rows)


class TransformsCdr:
    """tf2_msgs/TFMessage of `parent` → each of `children` (frames fixed), serialised by numpy each tick.

    A TransformStamped holds strings (frame ids), so its doubles do not sit at one stride and
    the splice above does not apply; the frames never change during a drop, though, so the whole
    message is laid out once (CDR: every field aligned to its size from after the encapsulation
    header) and each tick writes only the stamp words and the seven doubles (translation,
    rotation) of every transform into a copy. test_messages checks it against rclpy's own.
    """

    def __init__(self, parent: str, children: Sequence[str]) -> None:
        buf = bytearray(b"\x00\x01\x00\x00")  # little-endian CDR

        def put(data: bytes, alignment: int) -> int:
            body = len(buf) - 4  # alignment counts from after the encapsulation
            buf.extend(b"\x00" * (align(body, alignment) - body))
            at = len(buf)
            buf.extend(data)
            return at

        put(len(children).to_bytes(4, "little"), 4)
        stamps, doubles = [], []
        for child in children:
            stamps.append(put(b"\x00" * 8, 4))  # int32 sec, uint32 nanosec
            _put_string(buf, parent)
            _put_string(buf, child)
            doubles.append(put(b"\x00" * 56, 8))  # translation x, y, z; rotation x, y, z, w
        self.template = np.frombuffer(bytes(buf), dtype=np.uint8)
        self.stamp_at = np.asarray(stamps, dtype=np.int64)[:, None] + np.arange(8)
        self.double_at = np.asarray(doubles, dtype=np.int64)[:, None] + np.arange(56)

    def message(self, t: float, position: np.ndarray, rotation: np.ndarray) -> bytes:
        """The TFMessage at sim time t: position 3 × n m, rotation n × 4 (x, y, z, w), in children's order."""
        out = self.template.copy()
        out[self.stamp_at] = np.frombuffer(_stamp_bytes(t), dtype=np.uint8)
        rows = np.hstack([np.asarray(position, float).T, np.asarray(rotation, float)]).astype("<f8")
        out[self.double_at] = rows.view(np.uint8).reshape(len(rows), 56)
        return out.tobytes()

