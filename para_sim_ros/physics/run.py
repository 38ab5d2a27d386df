"""Offline runs: fly a stick to the ground, sampling it only for the callers that ask.

``simulate`` advances the engine sample by sample on a global grid (every medium step
while anyone exits, deploys, inflates or settles, every coarse step otherwise; both are
multiples of the jumpers' own steps, so sampling never changes a result). Each sample
goes to the observers (the streaming pair analysis) and, if asked, into a Trajectory:
memory is O(N) without it, O(N × samples) with it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from para_sim_ros.physics.dynamics import LANDED
from para_sim_ros.physics.engine import Engine, Event, Summary, SystemParts
from para_sim_ros.physics.interpolation import hermite_between
from para_sim_ros.physics.systems import System
from para_sim_ros.physics.viewing import next_sample


def position_between(j: int, t: float, ta: float, pa: np.ndarray, va: np.ndarray, tb: float,
                     pb: np.ndarray, vb: np.ndarray, events: Sequence[Event]) -> np.ndarray:
    """Jumper j's position at t from the samples bracketing it; its events inside are exact samples.

    interpolation.hermite_between, with j's events between the samples as its knots.
    """
    mine = [e for e in events if e.jumper == j and ta < e.time < tb]
    k = len(mine)
    out = np.empty(3)
    hermite_between(j, float(t), float(ta), np.asarray(pa, dtype=float), np.asarray(va, dtype=float), float(tb),
                    np.asarray(pb, dtype=float), np.asarray(vb, dtype=float), np.full(k, j, dtype=np.int64),
                    np.array([e.time for e in mine], dtype=float), np.array([e.position for e in mine],
                                                                            dtype=float).reshape(k, 3),
                    np.array([e.velocity for e in mine], dtype=float).reshape(k, 3), out)
    return out


@dataclass(frozen=True)
class Trajectory:
    """Samples of every jumper (n samples × N jumpers) on the sampling grid.

    t (s); x, y, z (m, map frame); vx, vy, vz (m/s, over the ground); speed (m/s,
    air-relative); phase (Phase codes); canopy_drag_area (CA)s (m²); events: the exact
    phase changes between samples.
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    vz: np.ndarray
    speed: np.ndarray
    phase: np.ndarray
    canopy_drag_area: np.ndarray
    events: tuple[Event, ...]
    parts: SystemParts | None = None  # Engine.parts() stacked over the samples (playback: rebuilt)

    def position_at(self, j: int, t: float) -> np.ndarray:
        """Jumper j's position (3,), m, at time t (s): cubic Hermite between samples."""
        k = int(np.clip(np.searchsorted(self.t, t) - 1, 0, self.t.size - 2))
        if self.t.size < 2:
            return np.array([self.x[0, j], self.y[0, j], self.z[0, j]])
        a, b = k, k + 1
        return position_between(
            j, t, self.t[a], np.array([self.x[a, j], self.y[a, j], self.z[a, j]]),
            np.array([self.vx[a, j], self.vy[a, j], self.vz[a, j]]), self.t[b],
            np.array([self.x[b, j], self.y[b, j], self.z[b, j]]),
            np.array([self.vx[b, j], self.vy[b, j], self.vz[b, j]]), self.events)


@dataclass(frozen=True)
class Sample:
    """The stick at one sample time.

    t (s); position and velocity over the ground (N, 3), m and m/s; phase (N,); events: the
    phase changes since the previous sample.
    """

    t: float
    position: np.ndarray
    velocity: np.ndarray
    phase: np.ndarray
    events: tuple[Event, ...]
    parts: SystemParts | None = None  # Engine.parts(): the systems' geometry, for clearances


class Observer(Protocol):
    """Anything that consumes samples in time order (the streaming pair analysis)."""

    def update(self, sample: Sample) -> None:
        """Take the next sample."""


@dataclass(frozen=True)
class Run:
    """A finished offline run: the systems, their results, events and (if asked) trajectories."""

    systems: tuple[System, ...]
    summary: Summary
    trajectory: Trajectory | None
    events: tuple[Event, ...] = ()

    def path(self) -> Trajectory:
        """The trajectory; ValueError for a run flown without one (``trajectory=False``)."""
        if self.trajectory is None:
            raise ValueError("the run was simulated without a trajectory; fly it with trajectory=True")
        return self.trajectory


class _Recorder:
    """Keeps every sample: the Trajectory of a run."""

    def __init__(self) -> None:
        self.cols: dict[str, list[np.ndarray]] = {k: [] for k in ("t", "p", "v", "speed", "phase", "ca")}

    def add(self, s: Sample, engine: Engine) -> None:
        c = self.cols
        c["t"].append(np.array(s.t))
        c["p"].append(s.position)
        c["v"].append(s.velocity)
        c["speed"].append(engine.speed())
        c["phase"].append(s.phase)
        c["ca"].append(engine.canopy_drag_area.copy())

    def trajectory(self, events: Sequence[Event]) -> Trajectory:
        c = self.cols
        p, v = np.array(c["p"]), np.array(c["v"])
        return Trajectory(t=np.array(c["t"]), x=p[:, :, 0], y=p[:, :, 1], z=p[:, :, 2], vx=v[:, :, 0],
                          vy=v[:, :, 1], vz=v[:, :, 2], speed=np.array(c["speed"]), phase=np.array(c["phase"]),
                          canopy_drag_area=np.array(c["ca"]), events=tuple(events))


def simulate(systems: Sequence[System], *, dt: float = 0.001, dt_descent: float = 0.5,
             t_max: float = 36_000.0, progress: Callable[[float, float], None] | None = None,
             trajectory: bool = True, observers: Sequence[Observer] = (),
             wind: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
             wind_index: np.ndarray | None = None) -> Run:
    """Fly every system from t = 0 until all have landed (or t_max, s), sampling as asked.

    trajectory: keep every sample (plots, playback-style analysis); observers: each sample is
    passed to their ``update``; progress, if given, is called now and then with (sim time s,
    fraction landed); wind, wind_index: the Engine's wind table (or tables and each jumper's row).
    Without trajectory or observers the engine runs to the end in one call.
    """
    engine = Engine(systems, dt=dt, dt_descent=dt_descent, wind=wind, wind_index=wind_index)
    if not trajectory and not observers:
        engine.run(t_max=t_max)
        if progress is not None:
            progress(engine.t, float(np.mean(engine.phase == LANDED)))
        return Run(tuple(systems), engine.summary, None, tuple(engine.events))
    keep = _Recorder() if trajectory else None
    limit = round(t_max / dt)
    fine, coarse = engine.medium_ticks, engine.coarse_ticks
    new: list[Event] = engine.advance_to(0.0)
    count = 0
    while True:
        s = Sample(engine.t, engine.position().T, engine.velocity().T, engine.phase.copy(), tuple(new),
                   engine.parts() if observers else None)
        for obs in observers:
            obs.update(s)
        if keep is not None:
            keep.add(s, engine)
        if engine.done or engine.tick >= limit:
            break
        count += 1
        if progress is not None and count % 1000 == 0:
            progress(engine.t, float(np.mean(engine.phase == LANDED)))
        new = engine.advance_to(next_sample(engine.tick, engine.busy(), fine, coarse, limit) * dt)
    if progress is not None:
        progress(engine.t, float(np.mean(engine.phase == LANDED)))
    events = tuple(engine.events)
    return Run(tuple(systems), engine.summary, keep.trajectory(events) if keep else None, events)
