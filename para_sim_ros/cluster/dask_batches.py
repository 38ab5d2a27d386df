"""The Monte Carlo's batches on Dask distributed: the client, its logging, its signals, the loop.

A LocalCluster on 127.0.0.1 by default (its workers started with SIGINT ignored and their
distributed logging quiet), or an existing scheduler by a tcp:// address reached within a
deadline. ``on_dask`` keeps a bounded number of batches in flight, hands each finished one to
the study (montecarlo.run_study), stops on Ctrl-C or SIGTERM at its next look, and keeps the
finished batches when the scheduler or a worker is lost. Nothing here knows what a batch flies.
"""

from __future__ import annotations

import contextlib
import math
import signal
import threading
import time
from collections.abc import Callable, Iterator
from itertools import islice
from typing import Any

from para_sim_ros.errors import ConfigError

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


def dask_client(*, workers: int, scheduler: str | None) -> Any:  # distributed.Client, imported lazily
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



#: How often the Dask loop looks for a finished batch or a stop signal, s.
POLL = 0.05


@contextlib.contextmanager
def _stop_on_signals(stop: threading.Event) -> Iterator[None]:
    """While on the main thread, SIGINT, SIGTERM and SIGHUP (a closed terminal) set `stop` instead of raising.

    A KeyboardInterrupt raised inside distributed's own calls (a result being fetched) hit a
    fault of distributed's sync (NameError: free variable 'future', logged with a traceback)
    and was sometimes swallowed: a terminal's Ctrl-C then let the whole study run on (CI,
    issue 22 item 11's test). The loop stops at its next look instead, within POLL s. SIGHUP too:
    raised as the CLI's KeyboardInterrupt it landed once in a distributed Future's finalizer,
    where Python ignores it, and the study ran on (fresh-clone CI, session 15).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    stops = (signal.SIGINT, signal.SIGTERM, *([signal.SIGHUP] if hasattr(signal, "SIGHUP") else []))
    previous = {sig: signal.signal(sig, lambda *_: stop.set()) for sig in stops}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)



#: Wall time given to closing a client whose scheduler may be gone, s.
CLOSE_TIMEOUT = 5.0
#: Wall time a study on an existing scheduler waits while it has no live worker, s, before it stops
#: with the batches finished (`montecarlo --worker-timeout`): one with none, or whose only worker
#: was killed, waited for ever, silent (issue 33 item 8).
NO_WORKER_TIMEOUT = 30.0
#: How often the scheduler is asked how many workers it has while no batch is ready, s.
WORKER_CHECK = 1.0


class _Watchdog:
    """How long a scheduler has had no worker, asked at most every WORKER_CHECK s."""

    def __init__(self, client: Any, timeout: float) -> None:
        self.client, self.timeout = client, timeout
        self.asked = -math.inf
        self.alone_since: float | None = None

    def expired(self) -> bool:
        """Whether the scheduler has had no live worker for `timeout` s (a scheduler that cannot answer: not yet)."""
        now = time.monotonic()
        if now - self.asked >= WORKER_CHECK:
            self.asked = now
            try:
                n = len(self.client.scheduler_info(n_workers=-1).get("workers", {}))
            except Exception:  # noqa: BLE001 - a scheduler lost is the results' error to report, not this one's
                return False
            self.alone_since = (self.alone_since or now) if n == 0 else None
        return self.alone_since is not None and now - self.alone_since >= self.timeout


def on_dask(work: Callable[..., Any], starts: list[int], *, runs: int, batch: int, workers: int,
            scheduler: str | None, absorb: Callable[[Any], bool],
            worker_timeout: float = NO_WORKER_TIMEOUT) -> tuple[bool, str]:
    """Batches `work(start=, stop=, threads=)` on Dask, a bounded number in flight; (interrupted, why it stopped short).

    `work` is shipped to the workers (montecarlo.fly_batch with its scenario bound); each result
    goes to `absorb` in the order it finishes, which says when the study may stop. A batch that
    cannot be had (the scheduler killed, its workers gone: any error fetching a result) ends the
    study there with the batches finished so far, and says so: issue 22 item 11, where a killed
    scheduler threw away 320 finished drops. On an existing scheduler, worker_timeout s with no
    live worker ends it the same way.
    """
    from concurrent.futures import CancelledError

    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    # What a lost scheduler or worker raises (CommClosedError is an OSError): the finished batches
    # are kept. Anything else a batch raises is a fault of the batch, and is not hidden as "lost".
    lost_errors = (OSError, TimeoutError, CancelledError, KilledWorker)
    client = dask_client(workers=workers, scheduler=scheduler)
    try:
        n = max(1, len(client.scheduler_info(n_workers=-1).get("workers", {})) or workers or 1)
        threads = 1 if scheduler is None else None
        todo = iter(starts)
        queue = as_completed()
        for s in list(islice(todo, 2 * n)):
            queue.add(client.submit(work, start=s, stop=min(s + batch, runs), threads=threads, pure=False))
        stop = threading.Event()
        alone = _Watchdog(client, worker_timeout) if scheduler is not None else None
        try:
            with _stop_on_signals(stop):
                while not queue.is_empty():
                    if stop.is_set():
                        return True, ""
                    if not queue.has_ready():
                        if alone is not None and alone.expired():
                            return False, f"stopped: no live Dask worker at {scheduler} for {worker_timeout:g} s"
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
                        queue.add(client.submit(work, start=s, stop=min(s + batch, runs), threads=threads,
                                                pure=False))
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
