"""The Monte Carlo against its Dask scheduler's faults: one that is not there, not a scheduler, killed mid-study;
SIGTERM and a terminal's Ctrl-C. Each keeps what is finished and says so (issue 22 items 8 and 11)."""

from __future__ import annotations

import contextlib
import json
import socket
import sys

import pytest
from conftest import run_cli
from test_montecarlo import _free_port, _mc_config


def test_an_unreachable_scheduler_is_a_clear_error(tmp_path):
    r = run_cli("montecarlo", "--config", str(_mc_config(tmp_path)), "--runs", "5", "--out", str(tmp_path / "o"),
                "--scheduler", f"tcp://127.0.0.1:{_free_port()}")
    assert r.returncode == 2 and "--scheduler: cannot reach" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "o" / "montecarlo.json").exists()


def test_an_existing_scheduler_by_address(tmp_path):
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, host="127.0.0.1", dashboard_address=None) as cluster:
        r = run_cli("montecarlo", "--config", str(_mc_config(tmp_path)), "--runs", "6", "--seed", "2",
                    "--out", str(tmp_path / "o"), "--scheduler", cluster.scheduler_address, "--json")
    here = run_cli("montecarlo", "--config", str(_mc_config(tmp_path)), "--runs", "6", "--seed", "2",
                   "--out", str(tmp_path / "h"), "--workers", "0", "--json")
    assert r.returncode == 0 and here.returncode == 0, r.stderr + here.stderr
    a, b = json.loads(r.stdout), json.loads(here.stdout)
    for k in ("seconds", "workers"):
        a.pop(k), b.pop(k)
    assert a == b


def test_a_listener_that_is_not_a_scheduler_is_refused_within_the_deadline(tmp_path):
    # Issue 22 item 8: a silent socket or an HTTP server held --scheduler past its 5 s, and other
    # schemes or garbage exited 1.
    import os
    import subprocess
    import threading

    from para_sim_ros.cluster.dask_batches import CONNECT_DEADLINE

    silent = socket.socket()
    silent.bind(("127.0.0.1", 0))
    silent.listen(4)
    chatty = socket.socket()
    chatty.bind(("127.0.0.1", 0))
    chatty.listen(4)

    def answer() -> None:  # an "HTTP server": whatever it is sent, it says this and hangs up
        while True:
            try:
                conn, _ = chatty.accept()
            except OSError:
                return
            conn.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n" + b"\xff" * 4096)
            conn.close()

    threading.Thread(target=answer, daemon=True).start()
    try:
        cfg = str(_mc_config(tmp_path))
        for address in (f"tcp://127.0.0.1:{silent.getsockname()[1]}", f"tcp://127.0.0.1:{chatty.getsockname()[1]}",
                        "inproc://x", "tls://127.0.0.1:8786", "tcp://127.0.0.1:99999", "tcp://" + "a" * 300 + ":1"):
            # a hang fails by the generous timeout, not by a measured time
            r = subprocess.run([sys.executable, "-m", "para_sim_ros", "montecarlo", "--config", cfg, "--runs", "5",
                                "--out", str(tmp_path / "o"), "--scheduler", address], capture_output=True,
                               text=True, timeout=30 * CONNECT_DEADLINE, env=os.environ.copy())
            assert r.returncode == 2 and r.stderr.startswith("para-sim: error: --scheduler") and "Traceback" not in r.stderr, \
                (address[:40], r.stderr)
            assert r.stderr.count("\n") == 1 and "\\xff" not in r.stderr, r.stderr
    finally:
        silent.close()
        chatty.close()


SCHEDULER_SCRIPT = """
import logging, sys, time
from distributed import LocalCluster
cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                       dashboard_address=None, silence_logs=logging.ERROR)
print(cluster.scheduler_address, flush=True)
time.sleep(600)
"""


def _popen_study(tmp_path, *extra):
    import os
    import subprocess

    err = (tmp_path / "study.err").open("w+")
    proc = subprocess.Popen([sys.executable, "-m", "para_sim_ros", "montecarlo", "--config", str(_mc_config(tmp_path)),
                             "--runs", "4000", "--batch", "8", "--seed", "3", "--out", str(tmp_path / "o"), *extra],
                            stdout=subprocess.PIPE, stderr=err, text=True, env=os.environ.copy(),
                            start_new_session=True)
    return proc, err


def _wait_for_runs(err, proc, at_least: int, timeout: float = 180.0) -> None:
    """Until the progress bar says at least `at_least` runs are done (a state, not a wall time)."""
    import re
    import time

    end = time.monotonic() + timeout
    while time.monotonic() < end and proc.poll() is None:
        err.seek(0)
        done = [int(m) for m in re.findall(r"(\d+)/4000 runs", err.read())]
        if done and max(done) >= at_least:
            return
        time.sleep(0.2)
    raise AssertionError(f"the study never reached {at_least} runs")


@contextlib.contextmanager
def _scheduler(script: str):
    """A Dask scheduler run by `script` in its own process group: (its address, the process); killed after."""
    import os
    import signal
    import subprocess

    sched = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True, start_new_session=True)
    try:
        address = sched.stdout.readline().strip()
        assert address.startswith("tcp://127.0.0.1:"), address
        yield address, sched
    finally:
        if sched.poll() is None:
            os.killpg(sched.pid, signal.SIGKILL)
        sched.wait()


def test_a_killed_scheduler_keeps_the_finished_drops_and_says_so(tmp_path):
    # Issue 22 item 11: the scheduler killed mid-study gave exit 1 and an empty --out after 320 of
    # 1,000 drops. Now the finished drops are written, the summary says why it stopped, exit 3.
    import os
    import signal

    with _scheduler(SCHEDULER_SCRIPT) as (address, sched):
        proc, err = _popen_study(tmp_path, "--scheduler", address)
        _wait_for_runs(err, proc, 16)
        os.killpg(sched.pid, signal.SIGKILL)  # the scheduler and its worker, at once
        out, _ = proc.communicate(timeout=120)
    err.seek(0)
    stderr = err.read()
    assert proc.returncode == 3, stderr[-2000:]
    result = json.loads((tmp_path / "o" / "montecarlo.json").read_text())
    assert 16 <= result["runs"] < 4000 and result["runs"] % 8 == 0  # whole batches, a prefix of the study
    assert result["lost"].startswith("stopped: a batch could not be had from Dask")
    assert "STOPPED" in out and "incomplete (exit 3)" in stderr and "Traceback" not in stderr


@pytest.mark.parametrize("sig", ["SIGTERM", "SIGINT", "SIGHUP"])
def test_sigterm_or_a_terminals_ctrl_c_keeps_the_finished_drops_without_worker_tracebacks(tmp_path, sig):
    # SIGTERM discarded a LocalCluster study; a Ctrl-C (SIGINT to the whole process group, as a
    # terminal sends it) printed every worker's traceback. Both now end as Ctrl-C did: exit 130,
    # the runs so far written, and nothing but the study's own lines on stderr.
    import os
    import signal

    proc, err = _popen_study(tmp_path, "--workers", "2")
    _wait_for_runs(err, proc, 16)
    if sig in ("SIGTERM", "SIGHUP"):  # SIGHUP: the terminal or ssh session closed
        proc.send_signal(getattr(signal, sig))
    else:
        os.killpg(proc.pid, signal.SIGINT)
    out, _ = proc.communicate(timeout=120)
    err.seek(0)
    stderr = err.read()
    assert proc.returncode == 130, stderr[-2000:]
    result = json.loads((tmp_path / "o" / "montecarlo.json").read_text())
    assert result["interrupted"] and 16 <= result["runs"] < 4000
    assert "INTERRUPTED" in out and "Traceback" not in stderr and "KeyboardInterrupt" not in stderr, stderr[-3000:]


#: A scheduler with no worker at all (its address on stdout).
LONELY_SCHEDULER = """
import logging, time
from distributed import LocalCluster
cluster = LocalCluster(n_workers=0, host="127.0.0.1", dashboard_address=None, silence_logs=logging.ERROR)
print(cluster.scheduler_address, flush=True)
time.sleep(600)
"""


def test_a_scheduler_without_a_live_worker_stops_the_study_within_its_timeout(tmp_path):
    # it waited for ever, silent (150 s seen), with no worker or after kill -9 of its only one
    # (issue 33 item 8): now it stops after --worker-timeout with what finished, exit 3 (a hang
    # fails here as communicate's generous timeout)
    with _scheduler(LONELY_SCHEDULER) as (address, _):
        proc, err = _popen_study(tmp_path, "--scheduler", address, "--worker-timeout", "3")
        out, _ = proc.communicate(timeout=300)
    err.seek(0)
    stderr = err.read()
    assert proc.returncode == 3, stderr[-2000:]
    assert f"no live Dask worker at {address} for 3 s" in stderr + out and "Traceback" not in stderr, stderr[-2000:]
