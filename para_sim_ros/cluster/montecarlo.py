"""Monte Carlo of a stick: P(breach) per pair with Wilson intervals and landing footprints, on Dask.

The unit of work is a batch of runs flown together through one vectorised Engine (runs are
independent: each has its own jumpers and its own row of the wind tables). Each run is sampled
on its own grid, by the same rule as ``run.simulate`` (every medium step while one of its
jumpers exits, deploys, inflates or settles, else every coarse step), and the engine never
cuts a step for a caller, so a run's result is the same whatever batch it is flown in: it
depends only on (seed, run index). Batches run in this process or on Dask distributed (a
LocalCluster by default, or an existing scheduler: cluster.dask_batches); workers import no ROS.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields
from functools import partial

import numpy as np

from para_sim_ros.cluster.dask_batches import NO_WORKER_TIMEOUT, on_dask
from para_sim_ros.cluster.dispersion import Dispersion, draw, heights
from para_sim_ros.cluster.flight import fly
from para_sim_ros.cluster.ledger import Ledger
from para_sim_ros.cluster.pairs import stick_pairs
from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.errors import ConfigError
from para_sim_ros.physics import wind as air
from para_sim_ros.physics.engine import Engine
from para_sim_ros.physics.jit import set_threads
from para_sim_ros.physics.parameters import Scenario
from para_sim_ros.physics.systems import System

#: z of a two-sided 95 % normal interval.
Z95 = 1.959963984540054
#: Largest number of runs one study may ask for.
MAX_RUNS = 10_000_000
#: Largest stick a Monte Carlo flies (every pair of a run is checked at every sample).
MAX_JUMPERS = 200
#: Most systems one batch flies in one engine: about 23 kB each (bench/results.json: 10,000 in
#: 226 MB), so a batch stays near 1 GB. The largest stick with the largest --batch (200 × 4,096
#: = 819,200 systems, 18 GB) raised MemoryError (issue 22 item 10): the batch is cut to fit,
#: which changes no number (every run is seeded by its own index).
MAX_BATCH_SYSTEMS = 50_000


def batch_that_fits(batch: int, jumpers: int) -> int:
    """The largest batch of at most `batch` runs whose systems fit in MAX_BATCH_SYSTEMS (at least 1)."""
    return max(1, min(batch, MAX_BATCH_SYSTEMS // max(1, jumpers)))
#: The early stop is checked after every this many runs (a fixed grid of run counts, so where
#: a study stops does not depend on batch size or workers).
CHECK_EVERY = 500
#: A run that has not landed after this long is stopped (sim s).
T_MAX = 36_000.0


def wilson(k: int, n: int, *, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval (lo, hi) of a binomial proportion k/n (E. B. Wilson, JASA 22, 1927)."""
    if n <= 0:
        return 0.0, 1.0
    p = k / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z / den * math.sqrt(p * (1.0 - p) / n + z * z / (4 * n * n))
    lo = 0.0 if k == 0 else max(0.0, centre - half)  # exact ends (no rounding below 0 or above 1)
    hi = 1.0 if k == n else min(1.0, centre + half)
    return lo, hi


@dataclass
class Batch:
    """Results of runs [start, start + R) of an N-jumper stick (P = N − 1 adjacent pairs).

    crit (R, P): critical distance at the line stretch of whichever of the pair left later
    (never to a jumper aboard), m; crit_time (R, P), s from the run's first nominal exit; dmin
    (R, P): the adjacent pair's closest approach, m (crit included); dsep (R, P): its closest
    approach from the critical instant on (criteria.DEPLOYED_SEPARATION), m; clearance (R, P): the
    nearest distance between their parts, m; breach (R, P): dmin below the pair's Eq. 6
    distance (leader: the one that left first); threshold (R, P): that Eq. 6 distance, m;
    swapped (R, P): the pair left in the other order (exit jitter); any_breach (R,): any pair
    of the run (not only adjacent) closer than its Eq. 6 distance at a sample or an exit
    instant, or a critical distance below it; closest (R,): the closest approach of any pair, m
    (ledger.Ledger.closest_approach); landing_x, landing_y (R, N),
    m; landing_time (R, N), s; exit_time, mass (R, N): the draws; failed (R,): a jumper's
    state stopped being finite or plausible (the run is left out); cross_breach (R, Q): for a
    formation, whether any pair of systems from each pair of aircraft (``aircraft_pairs``) came
    closer than its Eq. 6 distance (Q = 0 for one aircraft). With a formation, P counts the
    adjacent pairs within each stick (``pairs.stick_pairs``).
    """

    start: int
    crit: np.ndarray
    crit_time: np.ndarray
    dmin: np.ndarray
    dsep: np.ndarray
    clearance: np.ndarray
    breach: np.ndarray
    threshold: np.ndarray
    swapped: np.ndarray
    any_breach: np.ndarray
    closest: np.ndarray
    landing_x: np.ndarray
    landing_y: np.ndarray
    landing_time: np.ndarray
    exit_time: np.ndarray
    mass: np.ndarray
    failed: np.ndarray
    cross_breach: np.ndarray

    @property
    def size(self) -> int:
        """Number of runs."""
        return int(self.failed.size)

    @classmethod
    def concat(cls, parts: Sequence[Batch]) -> Batch:
        """Consecutive batches as one."""
        names = [f.name for f in fields(cls) if f.name != "start"]
        return cls(parts[0].start, *(np.concatenate([getattr(b, n) for b in parts]) for n in names))

    def head(self, n: int) -> Batch:
        """The first n runs."""
        names = [f.name for f in fields(self) if f.name != "start"]
        return Batch(self.start, *(getattr(self, k)[:n] for k in names))


def fly_batch(scenario: Scenario, dispersion: Dispersion, *, seed: int, start: int, stop: int,
              threads: int | None = None) -> Batch:
    """Runs [start, stop) of a study seeded `seed`, flown together through one Engine."""
    if threads is not None:
        set_threads(threads)
    base = build_stick(scenario)
    draws = [draw(scenario, dispersion, seed=seed, index=i, base=base) for i in range(start, stop)]
    r, n = len(draws), len(draws[0].systems)
    wind = air.stack([d.wind for d in draws], heights(scenario, dispersion))
    index = None if wind is None else np.repeat(np.arange(r), n)
    systems = [s for d in draws for s in d.systems]
    engine = Engine(systems, dt=scenario.dt, dt_descent=scenario.dt_descent, wind=wind, wind_index=index,
                    strict=False)
    within = stick_pairs(draws[0].systems)
    adjacent = np.array([(q * n + a, q * n + b) for q in range(r) for a, b in within], dtype=np.int64)
    pairs = Ledger(systems, runs=r, report=adjacent)
    failed = fly(pairs, engine, t_max=T_MAX, strict=False)
    shift = np.array([d.time_shift for d in draws])
    s = engine.summary
    shape, per_pair = (r, n), (r, len(within))
    dmin = pairs.minimum()[0].reshape(per_pair)
    threshold = pairs.crit_thr.reshape(per_pair)
    with np.errstate(invalid="ignore"):
        breach = dmin < threshold
    return Batch(start=start, crit=pairs.crit.reshape(per_pair), crit_time=pairs.t2.reshape(per_pair) - shift[:, None],
                 dmin=dmin, dsep=pairs.deployed_minimum()[0].reshape(per_pair),
                 clearance=pairs.clearance().reshape(per_pair), breach=breach, threshold=threshold,
                 swapped=pairs.swapped.reshape(per_pair), any_breach=pairs.any_breach(),
                 closest=pairs.closest_approach(), landing_x=s.landing_x.reshape(shape).copy(),
                 landing_y=s.landing_y.reshape(shape).copy(),
                 landing_time=s.landing_time.reshape(shape) - shift[:, None],
                 exit_time=s.exit_time.reshape(shape) - shift[:, None],
                 mass=np.array([[x.mass for x in d.systems] for d in draws]), failed=failed,
                 cross_breach=_cross_breach(pairs, draws[0].systems, runs=r))


def aircraft_pairs(systems: Sequence[System]) -> list[tuple[str, str]]:
    """Every pair of a formation's aircraft, in order (none for one aircraft)."""
    planes = [a for a in dict.fromkeys(s.aircraft for s in systems) if a]
    return [(a, b) for i, a in enumerate(planes) for b in planes[i + 1:]]


def _cross_breach(ledger: Ledger, systems: Sequence[System], *, runs: int) -> np.ndarray:
    """(R, Q): whether any breach span of each run joined two systems of each pair of aircraft."""
    pairs = aircraft_pairs(systems)
    out = np.zeros((runs, len(pairs)), dtype=bool)
    if not pairs:
        return out
    column = {key: q for q, (a, b) in enumerate(pairs) for key in ((a, b), (b, a))}
    n = len(systems)
    for row in ledger.spans():
        a, b = systems[row.leader % n].aircraft, systems[row.follower % n].aircraft
        if a != b:
            out[row.leader // n, column[(a, b)]] = True
    return out


# -- the study: batches in order, on Dask or here -------------------------------------------------

def widest_halfwidth(b: Batch) -> float:
    """The widest 95 % Wilson half-width among P(any breach) and each adjacent pair's and aircraft pair's P(breach)."""
    ok = ~b.failed
    n = int(ok.sum())
    ks = [int(b.any_breach[ok].sum())] + [int(c) for c in b.breach[ok].sum(axis=0)] \
        + [int(c) for c in b.cross_breach[ok].sum(axis=0)]
    return max((hi - lo) / 2.0 for lo, hi in (wilson(k, n) for k in ks))


@dataclass(frozen=True)
class Study:
    """A finished (or early-stopped, or interrupted) study: its runs, in index order from 0."""

    runs: Batch
    requested: int
    seed: int
    stopped_early: bool
    interrupted: bool
    seconds: float
    workers: int
    lost: str = ""  # why the study stopped short other than Ctrl-C/SIGTERM (a lost scheduler): "" if it did not
    batch: int = 0  # runs per batch flown (the requested --batch, or less: batch_that_fits)


def _check(scenario: Scenario, *, runs: int, batch: int, workers: int, until_halfwidth: float | None) -> None:
    """The study's own inputs: clear errors before any work."""
    if not 1 <= runs <= MAX_RUNS:
        raise ConfigError("--runs", f"expected a whole number in [1, {MAX_RUNS}], got {runs}")
    if not 1 <= batch <= 4096:
        raise ConfigError("--batch", f"expected a whole number in [1, 4096], got {batch}")
    if not 0 <= workers <= 64:
        raise ConfigError("--workers", f"expected a whole number in [0, 64] (0: in this process), got {workers}")
    if until_halfwidth is not None and not 0.0 < until_halfwidth < 0.5:
        raise ConfigError("--until-halfwidth", f"expected a number in (0, 0.5), got {until_halfwidth}")
    if scenario.systems > MAX_JUMPERS:
        raise ConfigError("stick.masses", f"{scenario.systems} systems: a Monte Carlo flies at most {MAX_JUMPERS}")
    if scenario.systems < 2:
        raise ConfigError("stick.masses", "a Monte Carlo of interactions needs at least two systems")


@dataclass
class _Prefix:
    """The finished batches taken in run order so far: runs taken, the batches, the last early-stop check, the stop."""

    prefix: int = 0
    parts: list[Batch] = field(default_factory=list)
    checked: int = 0
    final: int | None = None


def run_study(scenario: Scenario, dispersion: Dispersion, *, runs: int, seed: int, batch: int = 256,
              workers: int = 2, scheduler: str | None = None, until_halfwidth: float | None = None,
              progress: Callable[[float, str], None] | None = None,
              worker_timeout: float = NO_WORKER_TIMEOUT) -> Study:
    """Runs 0..runs-1 in batches of `batch`; in this process when workers is 0 and no scheduler.

    With until_halfwidth the study stops at the first multiple of CHECK_EVERY runs where the
    widest Wilson half-width is at or below it. Ctrl-C stops it with the runs done so far; so does
    an existing scheduler with no live worker for worker_timeout s (the study's `lost` says so).
    """
    _check(scenario, runs=runs, batch=batch, workers=workers, until_halfwidth=until_halfwidth)
    batch = batch_that_fits(batch, scenario.systems)
    t0 = time.monotonic()
    starts = list(range(0, runs, batch))
    done: dict[int, Batch] = {}
    state = _Prefix()

    def absorb(b: Batch) -> bool:
        """Take a finished batch; True once the study may stop."""
        done[b.start] = b
        while state.prefix in done:
            part = done.pop(state.prefix)
            state.parts.append(part)
            state.prefix += part.size
        if until_halfwidth is not None and state.prefix >= state.checked + CHECK_EVERY:
            joined = Batch.concat(state.parts)
            for c in range(state.checked + CHECK_EVERY, state.prefix + 1, CHECK_EVERY):
                state.checked = c
                if widest_halfwidth(joined.head(c)) <= until_halfwidth:
                    state.final = c
                    return True
        if progress is not None:
            progress(state.prefix / runs, f"{state.prefix}/{runs} runs")
        return state.prefix >= runs

    interrupted = False
    lost = ""
    n_workers = workers
    try:
        if workers == 0 and scheduler is None:
            for s in starts:
                if absorb(fly_batch(scenario, dispersion, seed=seed, start=s, stop=min(s + batch, runs))):
                    break
        else:
            work = partial(fly_batch, scenario, dispersion, seed=seed)
            interrupted, lost = on_dask(work, starts, runs=runs, batch=batch, workers=workers, scheduler=scheduler,
                                        absorb=absorb, worker_timeout=worker_timeout)
            n_workers = workers if scheduler is None else -1
    except KeyboardInterrupt:
        interrupted = True
    if not state.parts:
        if lost:
            raise StudyLost(f"{lost}, before the first batch finished")
        raise KeyboardInterrupt("interrupted before the first batch finished")
    joined = Batch.concat(state.parts)
    final = state.final if state.final is not None else joined.size
    return Study(joined.head(final), runs, seed, state.final is not None, interrupted,
                 time.monotonic() - t0, n_workers, lost, batch)


class StudyLost(RuntimeError):
    """The study's workers or scheduler went away before any batch finished: nothing to keep."""
