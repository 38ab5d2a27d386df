"""Vectorised fixed-step RK4 over N jumpers with phase events located inside the step.

One code path serves 1 and 10,000 jumpers: the state is an (8, N) array, the phase an
(N,) array, and each phase's equations are selected by mask. Events (exit, line
stretch, full inflation, landing) are located per jumper by Illinois root finding on
the RK4 step length, so event times do not jitter with the step.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from para_sim_ros.physics import deployment
from para_sim_ros.physics.dynamics import (
    ABOARD,
    DEPLOYING,
    DESCENDING,
    ELL,
    INFLATING,
    LANDED,
    N_STATE,
    PHASE_LABELS,
    TH,
    VB,
    Phase,
    Rates,
    S,
    V,
    X,
    Y,
    Z,
    event_function,
    landing_function,
    locate,
    rates,
    rk4,
)
from para_sim_ros.physics.systems import System, SystemArrays

#: Inflation and the post-opening transient are stepped at this multiple of physics.dt:
#: their time scale (~0.1 s) is 100 times the deployment's snatch (engineering choice,
#: checked by the step-halving test).
INFLATION_STEP_FACTOR = 5

#: Time after full inflation during which the fine step is kept, s. The post-opening
#: transient decays with tau = v_t/g ≈ 0.6 s; three time constants (engineering choice).
SETTLE_TIME = 2.0
#: An exit within this time of a step's end happens at the step's end, s (so 3 × 0.4 s is
#: the 1.2 s tick, not 2e-16 s after it; ROS stamps carry whole nanoseconds).
EXIT_TOL = 1e-9


def _event_values(x1: np.ndarray, ph: np.ndarray, p: SystemArrays) -> tuple[np.ndarray, np.ndarray]:
    """Phase-event and landing functions at trial states (>= 0: the event lies inside the step)."""
    return event_function(x1, ph, p), landing_function(x1, ph, p)


def finite_or_none(value: float) -> float | None:
    """A float for JSON: NaN and inf (an event that has not happened) become None."""
    f = float(value)
    return f if np.isfinite(f) else None


@dataclass
class Summary:
    """Per-jumper results, NaN where an event has not happened (yet)."""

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

    def row(self, k: int, fields: Sequence[str]) -> dict[str, float | None]:
        """Jumper k's results for the given fields, JSON-ready."""
        return {f: finite_or_none(getattr(self, f)[k]) for f in fields}

    @classmethod
    def empty(cls, exit_time: np.ndarray) -> Summary:
        """All-NaN results for jumpers that have not left the aircraft."""
        n = exit_time.size
        nan = {f: np.full(n, np.nan) for f in cls.__dataclass_fields__ if f != "exit_time"}
        nan["peak_snatch_force"] = np.zeros(n)
        nan["peak_opening_force"] = np.zeros(n)
        return cls(exit_time=exit_time.copy(), **nan)


@dataclass(frozen=True)
class Event:
    """A phase change of one jumper, with its state just before the transition."""

    jumper: int
    phase: Phase       # the phase entered
    time: float        # s
    position: tuple[float, float, float]  # m, map frame
    speed: float       # m/s (the jumper's, before any merge)
    path_angle: float  # rad


class Engine:
    """Integrates a stick of systems in time; ``advance_to`` is what a timer calls."""

    def __init__(self, systems: Sequence[System], *, dt: float = 0.001, dt_descent: float = 0.1) -> None:
        """Set up all jumpers aboard at t = 0; dt and dt_descent (s) are the fine and coarse steps."""
        if not systems:
            raise ValueError("a stick needs at least one system")
        self.systems = list(systems)
        self.p = SystemArrays.from_systems(self.systems)
        self.dt = dt
        self.coarse_ticks = max(1, round(dt_descent / dt))
        self.tick = 0
        n = len(self.systems)
        self.x = np.zeros((N_STATE, n))
        self._place_at_exit(np.arange(n), np.zeros(n))
        self.phase = np.full(n, ABOARD, dtype=int)
        self.summary = Summary.empty(self.p.exit_time)
        self.events: list[Event] = []
        self.canopy_drag_area = np.zeros(n)
        self.snatch_force = np.zeros(n)
        self.opening_force = np.zeros(n)

    @property
    def t(self) -> float:
        """Sim time, s from the first exit."""
        return self.tick * self.dt

    @property
    def done(self) -> bool:
        """True once every system has landed."""
        return bool(np.all(self.phase == LANDED))

    def speed(self) -> np.ndarray:
        """(N,) speed, m/s: the aircraft's aboard, the jumper's in the air, 0 landed."""
        return np.where(self.phase == ABOARD, self.p.speed, np.where(self.phase == LANDED, 0.0, self.x[V]))

    def velocity(self) -> np.ndarray:
        """(3, N) velocity in the map frame, m/s: the speed along the flight path."""
        v, th = self.speed(), self.path_angle()
        return np.vstack([v * np.cos(th), np.zeros_like(v), v * np.sin(th)])

    def position(self) -> np.ndarray:
        """(3, N) jumper positions in the map frame, m."""
        return self.x[[X, Y, Z]].copy()

    def path_angle(self) -> np.ndarray:
        """(N,) flight-path angle θ, rad (0 aboard, level flight)."""
        return np.where(self.phase == ABOARD, 0.0, self.x[TH])

    def phase_labels(self) -> list[str]:
        """Phase name of every jumper (``aboard`` ... ``landed``)."""
        return [PHASE_LABELS[k] for k in self.phase]

    def canopy_position(self) -> np.ndarray:
        """(3, N) position of the canopy (bag while deploying), m: trailing the jumper along the path.

        The system is straight along the flight path (the paper's assumption): the bag sits
        the deployed length behind the jumper, the canopy L0 behind it once stretched.
        """
        th = self.path_angle()
        ph = self.phase
        length = np.where(ph == DEPLOYING, self.x[ELL], np.where(ph == ABOARD, 0.0, self.p.length))
        length = np.where(ph == LANDED, 0.0, length)
        return self.position() - length * np.vstack([np.cos(th), np.zeros_like(th), np.sin(th)])

    def canopy_diameter(self) -> np.ndarray:
        """(N,) projected canopy diameter, m: Dp·sqrt((CA)s/(CA)0), 0 before line stretch."""
        ratio = np.clip(self.canopy_drag_area / self.p.ca0, 0.0, 1.0)
        flying = (self.phase == INFLATING) | (self.phase == DESCENDING)
        return np.where(flying, self.p.dp_ratio * self.p.d0 * np.sqrt(ratio), 0.0)

    def _step_ticks(self) -> int:
        """Length of the next step in fine ticks: deploying 1, inflating or settling a few, else coarse."""
        ph = self.phase
        k = self.coarse_ticks
        if np.any(ph == DEPLOYING):
            return 1
        medium = min(INFLATION_STEP_FACTOR, k)
        if np.any((ph == ABOARD) & (self.p.exit_time <= self.t + (k + 1) * self.dt)):
            return 1 if np.any((ph == ABOARD) & (self.p.exit_time <= self.t + (medium + 1) * self.dt)) else medium
        settling = (ph == DESCENDING) & (self.t < self.summary.full_inflation_time + SETTLE_TIME)
        if np.any(ph == INFLATING) or np.any(settling):
            return medium
        return k

    def step(self, max_tick: int | None = None) -> None:
        """Advance one step, ending on a multiple of its own length (so grids align)."""
        k = self._step_ticks()
        end = (self.tick // k + 1) * k
        if max_tick is not None:
            end = min(end, max_tick)
        if end <= self.tick:
            return
        self._integrate(self.tick * self.dt, end * self.dt)
        self.tick = end

    def advance_to(self, t: float) -> None:
        """Advance to sim time t, s (rounded to the fine step grid)."""
        target = round(t / self.dt)
        while self.tick < target and not self.done:
            self.step(max_tick=target)
        if self.done:
            self.tick = max(self.tick, target)

    def run(self, *, t_max: float = 36_000.0, on_step: Callable[[Engine], None] | None = None) -> None:
        """Step until every system has landed (or t_max, s), calling on_step after each step."""
        limit = round(t_max / self.dt)
        while not self.done and self.tick < limit:
            self.step()
            if on_step is not None:
                on_step(self)

    # -- one step with events ------------------------------------------------------------
    def _integrate(self, t0: float, t1: float) -> None:
        """Move every jumper from t0 to t1, handling any number of events on the way.

        The common case is one RK4 step over the full arrays (aboard jumpers ride along at
        the aircraft's speed, landed ones are frozen); only jumpers with an event in the
        step are redone as a subset, stopping at each event.
        """
        ph = self.phase
        x1, r1 = rk4(self.x, ph, self.p, np.full(ph.size, t1 - t0))
        self._forces(slice(None), r1)
        g_ev, g_land = _event_values(x1, ph, self.p)
        hit = (ph != ABOARD) & (ph != LANDED) & ((g_ev >= 0.0) | (g_land >= 0.0))
        exiting = (ph == ABOARD) & (self.p.exit_time <= t1 + EXIT_TOL)
        redo = hit | exiting
        keep = ~redo
        self.x[:, keep] = x1[:, keep]
        if np.any(redo):
            self._integrate_subset(np.flatnonzero(redo), t0, t1)
        self.x[X] = np.where(self.phase == ABOARD, self.p.speed * t1, self.x[X])
        landed = self.phase == LANDED
        self.snatch_force[landed] = 0.0
        self.opening_force[landed] = 0.0

    def _integrate_subset(self, idx: np.ndarray, t0: float, t1: float) -> None:
        """Jumpers idx from t0 to t1, one event at a time (exit, stretch, inflation, landing)."""
        t_cur = np.full(self.phase.size, t1)
        t_cur[idx] = t0
        for _ in range(8):  # at most exit, stretch, inflation, landing in one step
            todo = np.flatnonzero((t_cur < t1 - 1e-12) & (self.phase != LANDED))
            if todo.size == 0:
                break
            aboard = todo[self.phase[todo] == ABOARD]
            if aboard.size:
                self._board(aboard, t_cur, t1)
            air = todo[(self.phase[todo] != ABOARD) & (t_cur[todo] < t1 - 1e-12)]
            if air.size:
                self._fly(air, t_cur, t1)

    def _board(self, idx: np.ndarray, t_cur: np.ndarray, t1: float) -> None:
        """Jumpers aboard ride with the aircraft; those whose exit time falls in the step jump."""
        soon = self.p.exit_time[idx] <= t1 + EXIT_TOL
        jump, stay = idx[soon], idx[~soon]
        t_cur[stay] = t1
        if jump.size == 0:
            return
        te = np.minimum(np.maximum(self.p.exit_time[jump], t_cur[jump]), t1)
        self._place_at_exit(jump, te)
        inflate = self.p.inflate_at_exit[jump]
        self.phase[jump] = np.where(inflate, INFLATING, DEPLOYING)
        t_cur[jump] = te
        for j, t in zip(jump, te, strict=True):
            self._log(j, Phase(self.phase[j]), t)
            if self.p.inflate_at_exit[j]:
                self.summary.line_stretch_time[j] = t
                self.summary.line_stretch_speed[j] = self.p.speed[j]

    def _place_at_exit(self, idx: np.ndarray, t: np.ndarray) -> None:
        """State of jumpers idx leaving the aircraft at times t: at the door, at the aircraft's speed, θ = 0."""
        self.x[:, idx] = 0.0
        self.x[X, idx] = self.p.speed[idx] * t
        self.x[Y, idx] = self.p.y0[idx]
        self.x[Z, idx] = self.p.altitude[idx]
        self.x[V, idx] = self.x[VB, idx] = self.p.speed[idx]

    def _fly(self, idx: np.ndarray, t_cur: np.ndarray, t1: float) -> None:
        """RK4 from t_cur to t1 for airborne jumpers, stopping at the first event of each."""
        p = self.p.take(idx)
        x0, ph = self.x[:, idx], self.phase[idx]
        h = t1 - t_cur[idx]
        x1, r1 = rk4(x0, ph, p, h)
        self._forces(idx, r1)
        g_ev, g_land = _event_values(x1, ph, p)
        hit_ev, hit_land = g_ev >= 0.0, g_land >= 0.0
        quiet = ~(hit_ev | hit_land)
        self.x[:, idx[quiet]] = x1[:, quiet]
        t_cur[idx[quiet]] = t1
        hit = np.flatnonzero(~quiet)
        if hit.size == 0:
            return
        sub = idx[hit]
        ps = p.take(hit)
        xs, phs, hs = x0[:, hit], ph[hit], h[hit]
        h_ev = np.full(hit.size, np.inf)
        h_land = np.full(hit.size, np.inf)
        e = np.flatnonzero(hit_ev[hit])
        if e.size:
            h_ev[e] = locate(xs[:, e], phs[e], ps.take(e), hs[e], g_ev[hit][e], event_function)
        la = np.flatnonzero(hit_land[hit])
        if la.size:
            h_land[la] = locate(xs[:, la], phs[la], ps.take(la), hs[la], g_land[hit][la], landing_function)
        h_star = np.minimum(h_ev, h_land)
        xe, _ = rk4(xs, phs, ps, h_star)
        self._forces(sub, rates(xe, phs, ps))  # the forces at the event itself (peak F_L is here)
        self.x[:, sub] = xe
        t_cur[sub] = t_cur[sub] + h_star
        for k, j in enumerate(sub):
            if h_land[k] <= h_ev[k]:
                self._land(j, t_cur[j])
            elif self.phase[j] == DEPLOYING:
                self._stretch(j, t_cur[j])
            else:
                self._inflated(j, t_cur[j])

    def _forces(self, idx: np.ndarray | slice, r: Rates) -> None:
        """Keep current and peak F_L and F_k at an evaluated state."""
        self.snatch_force[idx] = r.snatch_force
        self.opening_force[idx] = r.opening_force
        self.canopy_drag_area[idx] = r.canopy_drag_area
        s = self.summary
        s.peak_snatch_force[idx] = np.maximum(s.peak_snatch_force[idx], r.snatch_force)
        s.peak_opening_force[idx] = np.maximum(s.peak_opening_force[idx], r.opening_force)

    def _log(self, j: int, phase: Phase, t: float) -> None:
        """Record an event with the jumper's state at that instant."""
        x = self.x[:, j]
        self.events.append(Event(int(j), phase, float(t), (float(x[X]), float(x[Y]), float(x[Z])),
                                 float(x[V]), float(x[TH])))

    def _stretch(self, j: int, t: float) -> None:
        """Line stretch: merge the two bodies conserving momentum, start inflating at S = 0."""
        p, x = self.p, self.x
        x[ELL, j] = p.length[j]
        m_front = p.jumper_mass[j] + p.canopy_mass[j]
        v = deployment.merge_at_line_stretch(m_front=m_front, v_w=x[V, j], m_back=p.pilot_mass[j], v_ys=x[VB, j])
        self._log(j, Phase.INFLATING, t)
        x[V, j] = x[VB, j] = v
        x[S, j] = 0.0
        self.phase[j] = INFLATING
        self.summary.line_stretch_time[j] = t
        self.summary.line_stretch_speed[j] = v

    def _inflated(self, j: int, t: float) -> None:
        """Full inflation at S = S_m: steady canopy from here on."""
        self.x[S, j] = self.p.sm[j]
        self.phase[j] = DESCENDING
        self.summary.full_inflation_time[j] = t
        self.summary.full_inflation_speed[j] = self.x[V, j]
        self._log(j, Phase.DESCENDING, t)

    def _land(self, j: int, t: float) -> None:
        """Touchdown at z = 0."""
        self.x[Z, j] = 0.0
        s = self.summary
        s.landing_time[j], s.landing_speed[j] = t, self.x[V, j]
        s.landing_x[j], s.landing_y[j] = self.x[X, j], self.x[Y, j]
        self.phase[j] = LANDED
        self._log(j, Phase.LANDED, t)
