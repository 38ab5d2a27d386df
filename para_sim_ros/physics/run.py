"""Offline runs: integrate a stick to the ground and keep its trajectories."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from para_sim_ros.physics.dynamics import Phase
from para_sim_ros.physics.engine import Engine, Event, Summary
from para_sim_ros.physics.systems import System


@dataclass(frozen=True)
class Trajectory:
    """Samples of every jumper on the engine's step grid (n samples × N jumpers).

    t (s); x, y, z (m, map frame); vx, vz (m/s); speed (m/s); phase (Phase codes);
    canopy_drag_area (CA)s (m²); events: the exact phase changes between samples.
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    vx: np.ndarray
    vz: np.ndarray
    speed: np.ndarray
    phase: np.ndarray
    canopy_drag_area: np.ndarray
    events: tuple[Event, ...]

    def position_at(self, j: int, t: float) -> np.ndarray:
        """Jumper j's position (3,), m, at time t (s): cubic Hermite between samples."""
        k = int(np.clip(np.searchsorted(self.t, t) - 1, 0, self.t.size - 2))
        ta, tb = self.t[k], self.t[k + 1]
        pa = np.array([self.x[k, j], self.y[k, j], self.z[k, j]])
        pb = np.array([self.x[k + 1, j], self.y[k + 1, j], self.z[k + 1, j]])
        va = np.array([self.vx[k, j], 0.0, self.vz[k, j]])
        vb = np.array([self.vx[k + 1, j], 0.0, self.vz[k + 1, j]])
        for ev in self.events:  # an event inside the bracket is an exact sample
            if ev.jumper == j and ta < ev.time < tb:
                ve = ev.speed * np.array([np.cos(ev.path_angle), 0.0, np.sin(ev.path_angle)])
                if t <= ev.time:
                    tb, pb, vb = ev.time, np.array(ev.position), ve
                else:
                    ta, pa, va = ev.time, np.array(ev.position), ve
        h = tb - ta
        if h <= 0.0:
            return pa
        s = (t - ta) / h
        h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
        h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
        return h00 * pa + h10 * h * va + h01 * pb + h11 * h * vb


@dataclass(frozen=True)
class Run:
    """A finished offline run: the systems, their results and trajectories."""

    systems: tuple[System, ...]
    summary: Summary
    trajectory: Trajectory


def simulate(systems: Sequence[System], *, dt: float = 0.001, dt_descent: float = 0.1,
             t_max: float = 36_000.0, progress: Callable[[float, float], None] | None = None) -> Run:
    """Integrate every system from t = 0 until all have landed (or t_max, s); sample each step.

    progress, if given, is called now and then with (sim time s, fraction landed).
    """
    engine = Engine(systems, dt=dt, dt_descent=dt_descent)
    cols: dict[str, list[np.ndarray]] = {k: [] for k in ("t", "x", "y", "z", "vx", "vz", "speed", "phase", "ca")}

    def sample(e: Engine) -> None:
        vel = e.velocity()
        cols["t"].append(np.array(e.t))
        cols["x"].append(e.x[0].copy())
        cols["y"].append(e.x[1].copy())
        cols["z"].append(e.x[2].copy())
        cols["vx"].append(vel[0])
        cols["vz"].append(vel[2])
        cols["speed"].append(e.speed())
        cols["phase"].append(e.phase.copy())
        cols["ca"].append(e.canopy_drag_area.copy())

    def on_step(e: Engine) -> None:
        sample(e)
        if progress is not None and e.tick % 1000 == 0:
            progress(e.t, float(np.mean(e.phase == Phase.LANDED)))

    sample(engine)
    engine.run(t_max=t_max, on_step=on_step)
    if progress is not None:
        progress(engine.t, float(np.mean(engine.phase == Phase.LANDED)))
    traj = Trajectory(
        t=np.array(cols["t"]), x=np.array(cols["x"]), y=np.array(cols["y"]), z=np.array(cols["z"]),
        vx=np.array(cols["vx"]), vz=np.array(cols["vz"]), speed=np.array(cols["speed"]),
        phase=np.array(cols["phase"]), canopy_drag_area=np.array(cols["ca"]), events=tuple(engine.events),
    )
    return Run(tuple(systems), engine.summary, traj)
