"""Message conversion for the airdrop topics (geometry only; the physics lives in physics/)."""

from __future__ import annotations

import math
from collections.abc import Sequence

from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion, TwistStamped, Vector3
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker

from para_sim_ros.physics.systems import x_axis

FRAME = "map"


def stamp(t: float) -> Time:
    """Sim time t (s) as a builtin_interfaces/Time."""
    sec = math.floor(t)
    nanosec = int(round((t - sec) * 1e9))
    if nanosec >= 1_000_000_000:
        sec, nanosec = sec + 1, nanosec - 1_000_000_000
    return Time(sec=int(sec), nanosec=nanosec)


def seconds(time: Time) -> float:
    """A builtin_interfaces/Time as seconds."""
    return time.sec + time.nanosec * 1e-9


def header(t: float) -> Header:
    """A map-frame header at sim time t."""
    return Header(stamp=stamp(t), frame_id=FRAME)


def path_orientation(direction: Sequence[float], yaw: float = 0.0) -> Quaternion:
    """Orientation whose x axis points along the unit direction: yaw ψ about z, then pitch -θ about y (REP 103).

    On a (numerically) vertical path the yaw is undefined; it is then `yaw` (rad), the track's.
    """
    dx, dy, dz = (float(c) for c in direction)
    if math.hypot(dx, dy) > 1e-9:
        yaw = math.atan2(dy, dx)
    yaw *= 0.5
    pitch = -0.5 * math.asin(max(-1.0, min(1.0, dz)))
    sz, cz, sy, cy = math.sin(yaw), math.cos(yaw), math.sin(pitch), math.cos(pitch)
    return Quaternion(x=-sz * sy, y=cz * sy, z=sz * cy, w=cz * cy)


def direction_of(q: Quaternion) -> tuple[float, float, float]:
    """The unit x axis of an orientation: the flight-path direction a pose carries (path_orientation's inverse)."""
    return x_axis(q.x, q.y, q.z, q.w)


def pose(position: Sequence[float], direction: Sequence[float], yaw: float = 0.0) -> Pose:
    """A Pose at position (m) oriented along the flight-path direction (unit vector; `yaw` if vertical)."""
    return Pose(position=Point(x=float(position[0]), y=float(position[1]), z=float(position[2])),
                orientation=path_orientation(direction, yaw))


def pose_stamped(t: float, position: Sequence[float], direction: Sequence[float], yaw: float = 0.0) -> PoseStamped:
    """A PoseStamped in `map` at sim time t."""
    return PoseStamped(header=header(t), pose=pose(position, direction, yaw))


def twist_stamped(t: float, velocity: Sequence[float]) -> TwistStamped:
    """The map-frame velocity (m/s) as a TwistStamped."""
    msg = TwistStamped(header=header(t))
    msg.twist.linear = Vector3(x=float(velocity[0]), y=float(velocity[1]), z=float(velocity[2]))
    return msg


def _marker(t: float, ns: str, mid: int, kind: int, color: tuple[float, float, float, float]) -> Marker:
    """A marker with the common fields set (lifetime 1 s so stale ones vanish)."""
    m = Marker(header=header(t), ns=ns, id=mid, type=kind, action=Marker.ADD)
    m.color = ColorRGBA(r=color[0], g=color[1], b=color[2], a=color[3])
    m.lifetime = Duration(sec=1, nanosec=0)
    m.pose.orientation.w = 1.0
    return m


def system_markers(t: float, index: int, jumper: Sequence[float], canopy: Sequence[float],
                   canopy_diameter: float, warn: bool = False) -> list[Marker]:
    """Jumper (sphere), canopy (flat cylinder sized by its drag area) and lines (line list)."""
    body = _marker(t, "jumper", index, Marker.SPHERE, (0.9, 0.2, 0.2, 1.0) if warn else (0.2, 0.3, 0.9, 1.0))
    body.pose.position = Point(x=float(jumper[0]), y=float(jumper[1]), z=float(jumper[2]))
    body.scale = Vector3(x=0.6, y=0.6, z=1.8)
    chute = _marker(t, "canopy", index, Marker.CYLINDER, (1.0, 0.6, 0.1, 0.8))
    chute.pose.position = Point(x=float(canopy[0]), y=float(canopy[1]), z=float(canopy[2]))
    d = max(float(canopy_diameter), 0.3)
    chute.scale = Vector3(x=d, y=d, z=max(0.15 * d, 0.2))
    lines = _marker(t, "lines", index, Marker.LINE_LIST, (0.8, 0.8, 0.8, 1.0))
    lines.scale.x = 0.05
    lines.points = [Point(x=float(jumper[0]), y=float(jumper[1]), z=float(jumper[2])),
                    Point(x=float(canopy[0]), y=float(canopy[1]), z=float(canopy[2]))]
    return [body, chute, lines]


def key_values(**items: object) -> list[KeyValue]:
    """DiagnosticStatus key-values, floats with 3 decimals."""
    return [KeyValue(key=k, value=f"{v:.3f}" if isinstance(v, float) else str(v)) for k, v in items.items()]


def status(level: bytes, name: str, message: str, **items: object) -> DiagnosticStatus:
    """A DiagnosticStatus with key-values."""
    return DiagnosticStatus(level=level, name=name, message=message, hardware_id="para_sim_ros",
                            values=key_values(**items))
