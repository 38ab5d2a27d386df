"""Message conversion for the airdrop topics (geometry only; the physics lives in physics/)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion, TwistStamped, Vector3
from std_msgs.msg import Float64MultiArray, Header, MultiArrayDimension, MultiArrayLayout

from para_sim_ros.physics.systems import System, x_axis
from para_sim_ros.ros.topics import AIRCRAFT_FRAME

#: A 3-vector as the physics hands it over: a row of an array, or a sequence.
Vector = Sequence[float] | np.ndarray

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


def path_orientation(direction: Vector, yaw: float = 0.0) -> Quaternion:
    """Orientation whose x axis points along the unit direction: yaw ψ about z, then pitch -θ about y (REP 103).

    On a (numerically) vertical path the yaw is undefined; it is then `yaw` (rad), the track's.
    """
    x, y, z, w = path_quaternions(np.asarray(direction, float).reshape(3, 1), np.array([float(yaw)]))[0]
    return Quaternion(x=float(x), y=float(y), z=float(z), w=float(w))


def pose(position: Vector, direction: Vector, yaw: float = 0.0) -> Pose:
    """A Pose at position (m) oriented along the flight-path direction (unit vector; `yaw` if vertical)."""
    return Pose(position=Point(x=float(position[0]), y=float(position[1]), z=float(position[2])),
                orientation=path_orientation(direction, yaw))


def pose_stamped(t: float, position: Vector, direction: Vector, yaw: float = 0.0) -> PoseStamped:
    """A PoseStamped in `map` at sim time t."""
    return PoseStamped(header=header(t), pose=pose(position, direction, yaw))


def twist_stamped(t: float, velocity: Vector) -> TwistStamped:
    """The map-frame velocity (m/s) as a TwistStamped."""
    msg = TwistStamped(header=header(t))
    msg.twist.linear = Vector3(x=float(velocity[0]), y=float(velocity[1]), z=float(velocity[2]))
    return msg


def value_text(value: object) -> str:
    """A DiagnosticStatus value as text: floats with 3 decimals (the live and serialised statuses alike)."""
    return f"{value:.3f}" if isinstance(value, float) else str(value)


def key_values(**items: object) -> list[KeyValue]:
    """DiagnosticStatus key-values (``value_text``)."""
    return [KeyValue(key=k, value=value_text(v)) for k, v in items.items()]


#: The hardware_id of every DiagnosticStatus the nodes publish.
HARDWARE_ID = "para_sim_ros"


def status(level: bytes, name: str, message: str, **items: object) -> DiagnosticStatus:
    """A DiagnosticStatus with key-values."""
    return DiagnosticStatus(level=level, name=name, message=message, hardware_id=HARDWARE_ID,
                            values=key_values(**items))


class StickPhases:
    """airdrop/phases: one DiagnosticStatus whose key-values are every jumper's phase, in exit order.

    One KeyValue per (jumper, phase) is made once and reused: building 1,000 a tick cost 4 ms
    of the simulator's tick at 1,000 jumpers.
    """

    def __init__(self, ids: Sequence[str]) -> None:
        self.ids = list(ids)
        self.values: dict[tuple[str, str], KeyValue] = {}

    def message(self, t: float, labels: Sequence[str]) -> DiagnosticArray:
        """The stick's phases at sim time t (labels in exit order)."""
        values = [self.values.get(pair) or self.values.setdefault(pair, KeyValue(key=pair[0], value=pair[1]))
                  for pair in zip(self.ids, labels, strict=True)]
        return DiagnosticArray(header=header(t), status=[DiagnosticStatus(
            level=DiagnosticStatus.OK, name="airdrop/phases", message="phase per jumper, exit order",
            hardware_id=HARDWARE_ID, values=values)])


def phase_events(t: float, ids: Sequence[str], events: Sequence[Any]) -> DiagnosticArray:
    """airdrop/events: the engine's phase events (physics.engine.Event) since the last tick, stamped t.

    Every number as repr, so a reader gets the event's exact doubles back.
    """
    return DiagnosticArray(header=header(t), status=[
        status(DiagnosticStatus.OK, f"airdrop/{ids[ev.jumper]}/phase", ev.phase.label,
               jumper=ids[ev.jumper], phase=ev.phase.label, time_s=repr(ev.time),
               x=repr(ev.position[0]), y=repr(ev.position[1]), z=repr(ev.position[2]),
               vx=repr(ev.velocity[0]), vy=repr(ev.velocity[1]), vz=repr(ev.velocity[2]),
               speed=repr(ev.speed), path_angle=repr(ev.path_angle)) for ev in events])


#: The fields of the monitor's airdrop/closest_breach, in order (its layout's dimension label).
CLOSEST_BREACH_FIELDS = ("separation_m", "threshold_m", "clearance_m", "pairs_breaching")


def closest_breach(data: Sequence[float]) -> Float64MultiArray:
    """The monitor's deepest breach of a tick: CLOSEST_BREACH_FIELDS as a labelled 1-D array."""
    dim = MultiArrayDimension(label=",".join(CLOSEST_BREACH_FIELDS), size=len(data), stride=len(data))
    return Float64MultiArray(layout=MultiArrayLayout(dim=[dim], data_offset=0), data=[float(x) for x in data])


def aircraft_frames(stick: Sequence[System]) -> list[tuple[str, tuple[float, float], float, float]]:
    """One tf frame per aircraft: its name ("aircraft", or aircraft_a1, ...), t = 0 ground point, height, speed."""
    first = {s.aircraft: s for s in reversed(stick)}
    return [(f"{AIRCRAFT_FRAME}_{a}" if a else AIRCRAFT_FRAME, first[a].release, first[a].altitude, first[a].speed)
            for a in dict.fromkeys(s.aircraft for s in stick)]


def path_quaternions(direction: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """path_orientation for every column of direction (3 × n) at once: (n × 4) x, y, z, w."""
    dx, dy, dz = direction
    yaw = np.where(np.hypot(dx, dy) > 1e-9, np.arctan2(dy, dx), yaw) * 0.5
    pitch = -0.5 * np.arcsin(np.clip(dz, -1.0, 1.0))
    sz, cz, sy, cy = np.sin(yaw), np.cos(yaw), np.sin(pitch), np.cos(pitch)
    return np.stack([-sz * sy, cz * sy, sz * cy, cz * cy], axis=1)


def directions_of(q: np.ndarray) -> np.ndarray:
    """The unit x axis of each orientation row (x, y, z, w), n × 3: the flight-path directions poses carry."""
    return np.stack(x_axis(*q.T), axis=1)


