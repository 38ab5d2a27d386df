"""Monte Carlo of a stick: P(breach) per pair with Wilson intervals and landing footprints, on Dask.

The unit of work is a batch of runs flown together through one vectorised Engine (runs are
independent: each has its own jumpers and its own row of the wind tables). Each run is sampled
on its own grid, by the same rule as ``run.simulate`` (every medium step while one of its
jumpers exits, deploys, inflates or settles, else every coarse step), and the engine never
cuts a step for a caller, so a run's result is the same whatever batch it is flown in: it
depends only on (seed, run index). Batches run in this process or on Dask distributed (a
LocalCluster by default, or an existing scheduler); workers import no ROS.
"""

from __future__ import annotations

import contextlib
import math
import signal
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, fields
from itertools import islice
from typing import Any

import numpy as np

from para_sim_ros.cluster.dispersion import Dispersion, draw, heights
from para_sim_ros.cluster.flight import fly
from para_sim_ros.cluster.ledger import Ledger
from para_sim_ros.cluster.pairs import stick_pairs
from para_sim_ros.errors import ConfigError
from para_sim_ros.physics import wind as air
from para_sim_ros.physics.engine import Engine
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
    (R, P): the adjacent pair's closest approach, m (crit included); clearance (R, P): the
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
        import numba

        numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))
    draws = [draw(scenario, dispersion, seed=seed, index=i) for i in range(start, stop)]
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
                 dmin=dmin, clearance=pairs.clearance().reshape(per_pair), breach=breach, threshold=threshold,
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


#: Wall time a scheduler has to answer, s (distributed's own 5 s connect timeout does not cover
#: a listener that accepts and then says nothing, or speaks another protocol).
CONNECT_DEADLINE = 10.0


def _connect(client_type: Any, scheduler: str) -> Any:
    """A client of the Dask scheduler at tcp://HOST:PORT, or ConfigError within CONNECT_DEADLINE s.

    Only plain TCP is taken (inproc:// lives inside one process; tls:// needs certificates this
    command does not take). The handshake runs in a daemon thread, so a silent or foreign
    listener cannot hold the command past the deadline.
    """
    import re
    import threading

    m = re.fullmatch(r"tcp://([A-Za-z0-9.\-]{1,253}|\[[0-9A-Fa-f:]{2,45}\]):(\d{1,5})", scheduler)
    if m is None or not 0 < int(m.group(2)) < 65536:
        raise ConfigError("--scheduler", f"expected tcp://HOST:PORT (port 1-65535), got {scheduler!r:.80}")
    box: dict[str, Any] = {}

    def attempt() -> None:
        try:
            box["client"] = client_type(scheduler, timeout="5s")
        except BaseException as exc:  # noqa: BLE001 - any failure to talk to it is "cannot reach"
            box["error"] = exc

    thread = threading.Thread(target=attempt, name="dask-connect", daemon=True)
    thread.start()
    thread.join(CONNECT_DEADLINE)
    if "client" in box:
        return box["client"]
    reason = (f"{type(box['error']).__name__}" if "error" in box
              else f"no Dask scheduler answered within {CONNECT_DEADLINE:g} s")
    raise ConfigError("--scheduler", f"cannot reach {scheduler}: {reason}")


def quiet_distributed() -> None:
    """Sets every `distributed` logger of this process to CRITICAL.

    A study reports a lost scheduler or worker in one line (run_study's `lost`) and a batch's own
    fault by raising it here; distributed would also log each reconnect attempt's and each
    heartbeat's traceback on stderr while a cluster shuts down. distributed sets its loggers'
    levels itself, so each is set.
    """
    import logging

    for name in [n for n in logging.root.manager.loggerDict if n.split(".")[0] == "distributed"]:
        logging.getLogger(name).setLevel(logging.CRITICAL)
    logging.getLogger("distributed").setLevel(logging.CRITICAL)


def _quiet_workers(client: Any) -> None:
    """Runs quiet_distributed in each of a LocalCluster's worker processes, restarted ones too.

    A worker still flying a batch when the study stops outlives the scheduler for a moment, and
    its heartbeat then logged "Failed to communicate with scheduler" with a traceback (CI, issue
    22 item 11's SIGTERM test on a loaded machine).
    """
    from distributed.diagnostics.plugin import WorkerPlugin

    class Quiet(WorkerPlugin):
        idempotent = True

        def setup(self, worker: Any) -> None:  # noqa: ARG002 - the plugin's protocol
            quiet_distributed()

    client.register_plugin(Quiet(), name="para_sim_ros-quiet")


def _client(*, workers: int, scheduler: str | None):  # noqa: ANN202 - distributed.Client, imported lazily
    """A Dask client: an existing scheduler by address, or a LocalCluster on 127.0.0.1."""
    import logging

    from distributed import Client, LocalCluster

    quiet_distributed()
    if scheduler is not None:  # its workers are the user's: their logs are left as they are
        return _connect(Client, scheduler)
    # The workers are started with SIGINT ignored (an ignored signal stays ignored across exec,
    # and Python then installs no KeyboardInterrupt handler): a Ctrl-C at the terminal reaches
    # the whole process group, and every worker printed its traceback. This process stops them.
    main = threading.current_thread() is threading.main_thread()  # only there can a handler be set
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None, silence_logs=logging.CRITICAL)
    finally:
        if main:
            signal.signal(signal.SIGINT, previous)
    client = Client(cluster)
    _quiet_workers(client)
    return client


def run_study(scenario: Scenario, dispersion: Dispersion, *, runs: int, seed: int, batch: int = 256,
              workers: int = 2, scheduler: str | None = None, until_halfwidth: float | None = None,
              progress: Callable[[float, str], None] | None = None) -> Study:
    """Runs 0..runs-1 in batches of `batch`; in this process when workers is 0 and no scheduler.

    With until_halfwidth the study stops at the first multiple of CHECK_EVERY runs where the
    widest Wilson half-width is at or below it. Ctrl-C stops it with the runs done so far.
    """
    _check(scenario, runs=runs, batch=batch, workers=workers, until_halfwidth=until_halfwidth)
    batch = batch_that_fits(batch, scenario.systems)
    t0 = time.monotonic()
    starts = list(range(0, runs, batch))
    done: dict[int, Batch] = {}
    state = {"prefix": 0, "parts": [], "checked": 0, "final": None}

    def absorb(b: Batch) -> bool:
        """Take a finished batch; True once the study may stop."""
        done[b.start] = b
        while state["prefix"] in done:
            part = done.pop(state["prefix"])
            state["parts"].append(part)
            state["prefix"] += part.size
        if until_halfwidth is not None and state["prefix"] >= state["checked"] + CHECK_EVERY:
            joined = Batch.concat(state["parts"])
            for c in range(state["checked"] + CHECK_EVERY, state["prefix"] + 1, CHECK_EVERY):
                state["checked"] = c
                if widest_halfwidth(joined.head(c)) <= until_halfwidth:
                    state["final"] = c
                    return True
        if progress is not None:
            progress(state["prefix"] / runs, f"{state['prefix']}/{runs} runs")
        return state["prefix"] >= runs

    interrupted = False
    lost = ""
    n_workers = workers
    try:
        if workers == 0 and scheduler is None:
            for s in starts:
                if absorb(fly_batch(scenario, dispersion, seed=seed, start=s, stop=min(s + batch, runs))):
                    break
        else:
            interrupted, lost = _on_dask(scenario, dispersion, seed=seed, runs=runs, batch=batch, starts=starts,
                                         workers=workers, scheduler=scheduler, absorb=absorb)
            n_workers = workers if scheduler is None else -1
    except KeyboardInterrupt:
        interrupted = True
    if not state["parts"]:
        if lost:
            raise StudyLost(f"{lost}, before the first batch finished")
        raise KeyboardInterrupt("interrupted before the first batch finished")
    joined = Batch.concat(state["parts"])
    final = state["final"] if state["final"] is not None else joined.size
    return Study(joined.head(final), runs, seed, state["final"] is not None, interrupted,
                 time.monotonic() - t0, n_workers, lost, batch)


#: How often the Dask loop looks for a finished batch or a stop signal, s.
POLL = 0.05


@contextlib.contextmanager
def _stop_on_signals(stop: threading.Event) -> Iterator[None]:
    """While on the main thread, SIGINT and SIGTERM set `stop` instead of raising.

    A KeyboardInterrupt raised inside distributed's own calls (a result being fetched) hit a
    fault of distributed's sync (NameError: free variable 'future', logged with a traceback)
    and was sometimes swallowed: a terminal's Ctrl-C then let the whole study run on (CI,
    issue 22 item 11's test). The loop stops at its next look instead, within POLL s.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {sig: signal.signal(sig, lambda *_: stop.set()) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


class StudyLost(RuntimeError):
    """The study's workers or scheduler went away before any batch finished: nothing to keep."""


#: Wall time given to closing a client whose scheduler may be gone, s.
CLOSE_TIMEOUT = 5.0


def _on_dask(scenario: Scenario, dispersion: Dispersion, *, seed: int, runs: int, batch: int,
             starts: list[int], workers: int, scheduler: str | None, absorb: Callable[[Batch], bool]
             ) -> tuple[bool, str]:
    """Batches on Dask, a bounded number in flight; returns (interrupted, why it stopped short or "").

    A batch that cannot be had (the scheduler killed, its workers gone: any error fetching a
    result) ends the study there with the batches finished so far, and says so: issue 22
    item 11, where a killed scheduler threw away 320 finished drops.
    """
    from concurrent.futures import CancelledError

    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    # What a lost scheduler or worker raises (CommClosedError is an OSError): the finished batches
    # are kept. Anything else a batch raises is a fault of the batch, and is not hidden as "lost".
    lost_errors = (OSError, TimeoutError, CancelledError, KilledWorker)
    client = _client(workers=workers, scheduler=scheduler)
    try:
        n = max(1, len(client.scheduler_info(n_workers=-1).get("workers", {})) or workers or 1)
        threads = 1 if scheduler is None else None
        todo = iter(starts)
        queue = as_completed()
        for s in list(islice(todo, 2 * n)):
            queue.add(client.submit(fly_batch, scenario, dispersion, seed=seed, start=s, stop=min(s + batch, runs),
                                    threads=threads, pure=False))
        stop = threading.Event()
        try:
            with _stop_on_signals(stop):
                while not queue.is_empty():
                    if stop.is_set():
                        return True, ""
                    if not queue.has_ready():
                        stop.wait(POLL)
                        continue
                    fut = next(queue)
                    try:
                        part = fut.result()
                    except lost_errors as exc:  # the scheduler or a worker went away; a bug in a batch still raises
                        return False, f"stopped: a batch could not be had from Dask ({type(exc).__name__})"
                    if absorb(part):
                        break
                    for s in islice(todo, 1):
                        queue.add(client.submit(fly_batch, scenario, dispersion, seed=seed, start=s,
                                                stop=min(s + batch, runs), threads=threads, pure=False))
                if stop.is_set():
                    return True, ""
        except KeyboardInterrupt:  # off the main thread no handler can be set: Python's own Ctrl-C
            return True, ""
        finally:
            for fut in list(queue.futures):
                try:
                    fut.cancel()
                except Exception:  # noqa: BLE001, S110 - a lost scheduler cannot cancel; nothing to undo
                    pass
        return False, ""
    finally:
        cluster = getattr(client, "cluster", None)
        try:
            client.close(timeout=CLOSE_TIMEOUT)
        except Exception:  # noqa: BLE001, S110 - closing a client whose scheduler died: nothing left to close
            pass
        if cluster is not None:
            cluster.close()
