"""The engine: a stick of systems, each jumper on its own step, advanced by the compiled kernel.

``advance_to(t)`` brings every jumper to sim time t (a timer tick); between calls each
jumper is stepped on its own schedule (``dynamics``): 1 fine tick while deploying, a few
while inflating and settling, the coarse step in steady descent, with its events located
inside its own step. Memory is O(N): nothing is kept per step (``run.simulate`` samples
trajectories when a caller asks for them).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from para_sim_ros.errors import NumericalError
from para_sim_ros.physics import dynamics as k
from para_sim_ros.physics import stepping, viewing
from para_sim_ros.physics import wind as air
from para_sim_ros.physics.dynamics import ABOARD, DEPLOYING, DESCENDING, INFLATING, LANDED, PHASE_LABELS, Phase
from para_sim_ros.physics.systems import System, SystemArrays

#: Inflation and the post-opening transient are stepped at this multiple of physics.dt:
#: their time scale (~0.1 s) is 100 times the deployment's snatch (engineering choice,
#: checked by the step-halving and reference tests).
INFLATION_STEP_FACTOR = 20
#: Time after full inflation during which the medium step is kept, s. The post-opening
#: transient decays with tau = v_t/g ≈ 0.6 s; three time constants (engineering choice).
SETTLE_TIME = 2.0
#: Two times closer than this are the same instant, s (ROS stamps carry whole nanoseconds).
TIME_TOL = 1e-12


def finite_or_none(value: float) -> float | None:
    """A float for JSON: NaN and inf (an event that has not happened) become None.

    math.isfinite, not numpy's ufunc on a scalar (20 times slower: 45,000 calls, 40 ms of a
    1,000-jumper `jump`).
    """
    f = float(value)
    return f if math.isfinite(f) else None


@dataclass
class Summary:
    """Per-jumper results, NaN where an event has not happened (yet); speeds are air-relative."""

    exit_time: np.ndarray
    line_stretch_time: np.ndarray
    line_stretch_speed: np.ndarray
    full_inflation_time: np.ndarray
    full_inflation_speed: np.ndarray
    peak_snatch_force: np.ndarray
    peak_opening_force: np.ndarray
    landing_time: np.ndarray
    landing_speed: np.ndarray
    landing_x: np.ndarray
    landing_y: np.ndarray

    def row(self, j: int, fields: Sequence[str]) -> dict[str, float | None]:
        """Jumper j's results for the given fields, JSON-ready."""
        return {f: finite_or_none(getattr(self, f)[j]) for f in fields}

    def phase_at(self, j: int, t: float) -> str:
        """Jumper j's phase label at t s, from its event times (NaN: not reached)."""
        times = (self.exit_time[j], self.line_stretch_time[j], self.full_inflation_time[j], self.landing_time[j])
        reached = sum(1 for x in times if np.isfinite(x) and x <= t)
        return PHASE_LABELS[reached]

    @classmethod
    def of_matrix(cls, m: np.ndarray) -> Summary:
        """Live column views of the kernel's (N, N_SUMMARY) summary matrix."""
        return cls(*(m[:, c] for c in range(k.N_SUMMARY)))

    @classmethod
    def empty(cls, exit_time: np.ndarray) -> Summary:
        """All-NaN results (peaks 0) for jumpers that have not left the aircraft."""
        m = blank_summary(exit_time.size)
        m[:, k.S_EXIT] = exit_time
        return cls.of_matrix(m)


def blank_summary(n: int) -> np.ndarray:
    """An (n, N_SUMMARY) summary matrix before any event: NaN, peak forces 0."""
    m = np.full((n, k.N_SUMMARY), np.nan)
    m[:, [k.S_PEAK_FL, k.S_PEAK_FK]] = 0.0
    return m


@dataclass(frozen=True)
class Event:
    """A phase change of one jumper, with its state just before the transition."""

    jumper: int
    phase: Phase       # the phase entered
    time: float        # s
    position: tuple[float, float, float]  # m, map frame
    velocity: tuple[float, float, float]  # m/s, map frame (ground-relative)
    speed: float       # m/s, the jumper's air-relative speed (before any merge)
    path_angle: float  # rad, of the air-relative path


@dataclass(frozen=True)
class SystemParts:
    """The systems' geometry at one time, as cluster.clearance draws it: arrays (N, 3) and (N,).

    position: the jumpers, m; direction: unit air-relative path; segment: the line/bag segment's
    length behind the jumper, m; disc_at: the canopy disc's distance behind the jumper, m;
    radius: its projected radius, m (0 before line stretch). Stacked over samples, each gains a
    leading time axis (a playback's Trajectory.parts).
    """

    position: np.ndarray
    direction: np.ndarray
    segment: np.ndarray
    disc_at: np.ndarray
    radius: np.ndarray

    def at(self, i: int) -> SystemParts:
        """Sample i of parts stacked over samples."""
        return SystemParts(self.position[i], self.direction[i], self.segment[i], self.disc_at[i], self.radius[i])


class Engine:
    """Integrates a stick of systems in time; ``advance_to`` is what a timer calls."""

    def __init__(self, systems: Sequence[System], *, dt: float = 0.001, dt_descent: float = 0.5,
                 wind: air.WindTable | air.WindSet | None = None, wind_index: np.ndarray | None = None,
                 strict: bool = True) -> None:
        """Set up all jumpers aboard at t = 0; dt and dt_descent (s) are the fine and coarse steps.

        wind: a table (heights m ascending, east m/s, north m/s) of the wind the air moves with,
        linear between rows and constant beyond; None is calm. Or several tables on the same
        heights (east and north (T, M)) with wind_index (N,) naming each jumper's row. The
        aircraft keeps its airspeed and heading, so it moves over the ground with its airspeed
        plus the wind at its height. strict: a jumper whose state stops being finite or plausible
        raises NumericalError; otherwise it is left where it stopped and flagged in ``status``
        (a Monte Carlo batch reports that run as failed and goes on with the others).
        """
        if not systems:
            raise ValueError("a stick needs at least one system")
        self.systems = list(systems)
        self.p = SystemArrays.from_systems(self.systems)
        self.params = self.p.matrix()
        self.dt = dt
        self.coarse_ticks = max(1, round(dt_descent / dt))
        self.medium_ticks = min(INFLATION_STEP_FACTOR, self.coarse_ticks)
        n = len(self.systems)
        self.tick = 0
        self.state = np.zeros((n, k.N_STATE))  # each jumper's committed state (unused while aboard)
        self._kernel_phase = np.full(n, ABOARD, dtype=np.int64)  # each jumper's phase on its own grid
        self.ticks = np.zeros(n, dtype=np.int64)
        self.prev = np.zeros((n, k.N_STATE + 1))
        self._summary = blank_summary(n)
        self._summary[:, k.S_EXIT] = self.p.exit_time
        self.summary = Summary.of_matrix(self._summary)
        self._events = np.full((n, 4, k.N_EVENT), np.nan)
        self._seen = np.zeros((n, 4), dtype=bool)
        self.current = np.zeros((n, k.N_CURRENT))
        self.current[:, k.C_T1:] = np.nan
        self.status = np.zeros(n, dtype=np.int64)
        self.strict = strict
        self.wind = air.as_set(wind)
        self.wind_index = np.zeros(n, dtype=np.int64) if wind_index is None else np.asarray(wind_index, dtype=np.int64)
        if self.wind_index.shape != (n,) or np.any((self.wind_index < 0) | (self.wind_index >= self.wind[1].shape[0])):
            raise ValueError(f"wind_index: one row of the {self.wind[1].shape[0]} wind tables per jumper")
        self.params[:, k.P_WIND] = self.wind_index
        self._wind_kernel = (*self.wind, air.buckets(self.wind[0]))  # the tables and where to look in them
        if self.wind[0].size:
            w = air.at_rows(self.wind, self.wind_index, self.p.altitude)
            self.params[:, k.P_GX] += w[0]
            self.params[:, k.P_GY] += w[1]
        self._handed: list[Event] = []  # the events handed out, in order (``events``)
        self._unbuilt = np.zeros((0, 2), dtype=np.int64)  # handed out but not yet made Events: (jumper, slot)
        self._new = np.zeros((0, 2), dtype=np.int64)
        self._rows = np.arange(n, dtype=np.int64)  # every jumper, for the view
        self._view()

    # -- time ----------------------------------------------------------------------------
    @property
    def t(self) -> float:
        """Sim time, s from the first exit."""
        return self.tick * self.dt

    @property
    def done(self) -> bool:
        """True once every system has landed (at the engine's time t)."""
        return bool(np.all(self.phase == LANDED))

    def advance_to(self, t: float) -> list[Event]:
        """Bring every jumper to sim time t, s (rounded to the fine grid); returns the new events.

        Each jumper steps on its own grid to the first grid point at or after t; the state at
        t is interpolated (cubic Hermite on position and velocity, events as exact knots). So
        what a caller sees never changes what the engine computes: ticks and samples are free.
        """
        target = max(self.tick, round(t / self.dt))
        idx, active = viewing.due(target, t, self.dt, self.ticks, self._kernel_phase, self.p.exit_time)
        driver = stepping.advance_parallel if active >= stepping.PARALLEL_FROM else stepping.advance_serial
        driver(target, self.state, self._kernel_phase, self.ticks, self.params, *self._wind_kernel, self.dt,
               self.medium_ticks, self.coarse_ticks, SETTLE_TIME, self._summary, self._events,
               self.current, self.status, self.prev, idx)
        self.tick = target
        bad = np.flatnonzero(self.status != stepping.OK)
        if bad.size and self.strict:
            raise self.numerical_error(int(bad[0]))
        self._view()
        return self._collect()

    def kernel_arrays(self) -> tuple[Any, ...]:
        """The engine's state for a compiled loop that steps and views it (cluster.flight), in its order.

        State, kernel phases, own ticks, parameters, line lengths, the wind tables and their buckets, dt, the medium
        and coarse steps (ticks), the settling time, summary, event slots, current forces,
        status, each step's start; then the view's outputs (phase, position, velocity, deployed
        length, path, segment, disc distance, disc radius, busy, the tick and phase the parts are of),
        written in place.
        """
        return (self.state, self._kernel_phase, self.ticks, self.params, self.p.lines, *self._wind_kernel, self.dt,
                self.medium_ticks, self.coarse_ticks, SETTLE_TIME, self._summary, self._events, self.current,
                self.status, self.prev, self.phase, self._pos, self._vel, self._ell, self._dir, self._segment,
                self._disc_at, self._radius, self._busy, self._parts_key)

    def adopt(self, tick: int) -> None:
        """Take fine tick `tick` as the engine's time after a compiled loop stepped its arrays there.

        The view is taken anew and the events up to it are handed out, as ``advance_to`` does;
        they are made Events only when ``events`` is read (a Monte Carlo batch never reads
        them: 40 per 10-jumper run cost 0.7 ms of Python, a tenth of the run).
        """
        self.tick = int(tick)
        self._view()
        self._unbuilt = np.concatenate([self._unbuilt, self._ordered_new()])

    @property
    def events(self) -> list[Event]:
        """Every event handed out so far, in time order (then jumper, then phase)."""
        if self._unbuilt.shape[0]:
            self._handed.extend(self._event(int(j), int(slot)) for j, slot in self._unbuilt)
            self._unbuilt = self._unbuilt[:0]
        return self._handed

    def numerical_error(self, j: int) -> NumericalError:
        """The error of jumper j whose state went bad (strict engines raise it)."""
        what = ("the state stopped being finite" if self.status[j] == stepping.NON_FINITE
                else "the speed grew beyond what drag allows (the step is too long for this system)")
        return NumericalError(
            f"{self.systems[j].id}: {what} near t = {self.ticks[j] * self.dt:.3f} s while "
            f"{PHASE_LABELS[self._kernel_phase[j]]}; lower physics.dt or check the mass and canopy sizes")

    def run(self, *, t_max: float = 36_000.0) -> None:
        """Fly until every system has landed (or t_max, s); afterwards t is the last landing."""
        self.advance_to(t_max)
        if np.all(self._kernel_phase == LANDED):
            self.tick = min(self.tick, int(np.ceil(np.nanmax(self.summary.landing_time) / self.dt - 1e-9)))
            self._view()

    def _collect(self) -> list[Event]:
        """Events up to the engine's time not yet handed out (found by the view), in time order."""
        new = self._ordered_new()
        out = [self._event(int(j), int(slot)) for j, slot in new]
        self.events.extend(out)
        return out

    def _ordered_new(self) -> np.ndarray:
        """The (jumper, slot) rows found by the view and not yet handed out, in hand-out order; marks them handed."""
        new = self._new
        if new.shape[0]:
            new = new[viewing.event_order(new[:, 0].copy(), new[:, 1].copy(), self._events)]
            self._new = self._new[:0]
        return new

    def _event(self, j: int, slot: int) -> Event:
        e = self._events[j, slot]
        return Event(j, Phase(int(e[k.E_PHASE])), float(e[k.E_TIME]), (float(e[k.E_X]), float(e[k.E_Y]),
                     float(e[k.E_Z])), (float(e[k.E_VX]), float(e[k.E_VY]), float(e[k.E_VZ])),
                     float(e[k.E_SPEED]), float(e[k.E_PATH]))

    # -- the state at t, as the nodes and samplers read it ---------------------------------
    def _wind(self, z: np.ndarray) -> np.ndarray:
        """(2, N) wind (east, north), m/s, of every jumper's table at heights z (m)."""
        return air.at_rows(self.wind, self.wind_index, z)

    def _view(self) -> None:
        """Phases, positions, velocities, paths, parts and busy flags of every jumper at the engine's time.

        One compiled pass (physics/viewing.py): each jumper's state at t is the cubic Hermite
        inside its last step, its events as exact knots; the events at or before t not yet
        handed out are kept for ``_collect``.
        """
        n = self.state.shape[0]
        self.phase = np.empty(n, dtype=np.int64)
        self._pos, self._vel, self._dir = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
        self._ell, self._segment, self._disc_at, self._radius = (np.empty(n) for _ in range(4))
        self._busy = np.empty(n, dtype=np.bool_)
        self._parts_key = np.full(n, -1, dtype=np.int64)  # fresh arrays: every jumper's parts computed
        new = np.empty((4 * n, 2), dtype=np.int64)
        count = viewing.view_rows(self._rows, self.t, TIME_TOL, self.dt, self.coarse_ticks * self.dt, SETTLE_TIME,
                                  self.state, self._kernel_phase, self.ticks, self.params, self.p.lines,
                                  *self._wind_kernel, self._summary, self._events, self.prev, self.current,
                                  self._seen, self.phase, self._pos, self._vel, self._ell, self._dir, self._segment,
                                  self._disc_at, self._radius, self._busy, self._parts_key, new)
        self._new = np.concatenate([self._new, new[:count]]) if self._new.shape[0] else new[:count]

    def velocity(self) -> np.ndarray:
        """(3, N) velocity over the ground in the map frame, m/s (0 once landed)."""
        return self._vel.T.copy()

    def position(self) -> np.ndarray:
        """(3, N) jumper positions in the map frame, m."""
        return self._pos.T.copy()

    def air_velocity(self) -> np.ndarray:
        """(3, N) velocity relative to the air, m/s (the aircraft's airspeed aboard, 0 landed)."""
        u = self._vel.T.copy()
        u[:2] -= self._wind(self._pos[:, 2])
        aboard = self.phase == ABOARD
        u[0, aboard], u[1, aboard], u[2, aboard] = self.params[aboard, k.P_UX0], self.params[aboard, k.P_UY0], 0.0
        u[:, self.phase == LANDED] = 0.0
        return u

    def speed(self) -> np.ndarray:
        """(N,) air-relative speed, m/s: the aircraft's aboard, the jumper's in the air, 0 landed."""
        speed: np.ndarray = np.linalg.norm(self.air_velocity(), axis=0)
        return speed

    def path_direction(self) -> np.ndarray:
        """(3, N) unit vector along the air-relative path (the track aboard, the touchdown path landed)."""
        return self._dir.T.copy()

    def track_yaw(self) -> np.ndarray:
        """(N,) direction of the aircraft's track, rad counter-clockwise from east (REP 103 yaw)."""
        yaw: np.ndarray = np.arctan2(self.params[:, k.P_UY0], self.params[:, k.P_UX0])
        return yaw

    def phase_labels(self) -> list[str]:
        """Phase name of every jumper (``aboard`` ... ``landed``)."""
        return [PHASE_LABELS[c] for c in self.phase]

    @property
    def snatch_force(self) -> np.ndarray:
        """(N,) snatch force F_L (Eq. 2), N, at the start of each jumper's current step (0 landed)."""
        return np.where(self.phase == LANDED, 0.0, self.current[:, k.C_FL])

    @property
    def opening_force(self) -> np.ndarray:
        """(N,) opening load F_k (Eq. 4), N, at the start of each jumper's current step (0 landed)."""
        return np.where(self.phase == LANDED, 0.0, self.current[:, k.C_FK])

    @property
    def canopy_drag_area(self) -> np.ndarray:
        """(N,) canopy drag area (CA)s (Eq. 5), m², at the start of each jumper's current step (0 landed)."""
        return np.where(self.phase == LANDED, 0.0, self.current[:, k.C_CA])

    def canopy_position(self) -> np.ndarray:
        """(3, N) position of the canopy (bag while deploying), m: trailing the jumper along the path.

        The system is straight along the flight path (the paper's assumption): the bag sits
        the deployed length behind the jumper, the canopy L0 behind it once stretched.
        """
        ph = self.phase
        airborne = (ph != ABOARD) & (ph != LANDED)
        length = np.where(ph == DEPLOYING, self._ell, np.where(airborne, self.p.length, 0.0))
        canopy: np.ndarray = self.position() - length * self.path_direction()
        return canopy

    def canopy_diameter(self) -> np.ndarray:
        """(N,) projected canopy diameter, m: Dp·sqrt((CA)s/(CA)0), 0 before line stretch."""
        ratio = np.clip(self.canopy_drag_area / self.p.ca0, 0.0, 1.0)
        flying = (self.phase == INFLATING) | (self.phase == DESCENDING)
        return np.where(flying, self.p.dp_ratio * self.p.d0 * np.sqrt(ratio), 0.0)

    def parts(self) -> SystemParts:
        """The systems' parts at t: positions, unit paths (N, 3), segment, disc distance and radius (N,), m.

        The system as cluster.clearance sees it: deploying, the line/bag segment is what has paid
        out; once stretched, the lines L0 end in the canopy disc of projected radius
        Dp/2·sqrt((CA)s/(CA)0), the part of the canopy not yet open trailing beyond it.
        """
        return SystemParts(self._pos.copy(), self._dir.copy(), self._segment.copy(), self._disc_at.copy(),
                           self._radius.copy())

    def busy(self) -> bool:
        """Whether any jumper deploys, inflates, settles or exits within one coarse step from now."""
        return bool(np.any(self._busy))

    def busy_each(self) -> np.ndarray:
        """(N,) whether each jumper deploys, inflates, settles or exits within one coarse step from now.

        The view's flags (viewing.view_rows): the horizon of the sampling rule.
        """
        return self._busy.copy()
