"""`para-sim live` under faults: a stalled monitor is never an all-clear; signals never orphan a node
or leave a recording unfinished (real processes, real DDS)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import psutil
import pytest
from conftest import ROOT, write_params

from para_sim_ros.recording.reader import _has_footer

STICK = {"aircraft.speed": 60.0, "aircraft.altitude": 150.0, "stick.masses": [90.0, 120.0, 70.0, 145.0],
         "stick.queues": 2, "stick.interval": 0.4, "publish_rate_hz": 50.0, "real_time_factor": 4.0}


def _live(tmp_path, **extra):
    cfg = write_params(tmp_path / "stick.yaml", **{**STICK, **extra})
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "para_sim_ros", "live", "--config", str(cfg), "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT, env=os.environ.copy())
    return proc, out


def _wait_for(predicate, timeout: float = 120.0, what: str = "") -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


def _log_has(out, name: str, text: str) -> bool:
    log = out / "logs" / f"{name}.log"
    return log.exists() and text in log.read_text(errors="replace")


def _node(proc, name: str) -> psutil.Process:
    for child in psutil.Process(proc.pid).children(recursive=True):
        if any(part.endswith(f"/{name}") for part in child.cmdline()):
            return child
    raise AssertionError(f"no {name} process under live")


def test_a_monitor_stalled_mid_drop_is_not_an_all_clear(tmp_path):
    # 200 ticks a second, 0.02 s of sim each: the drop's ~1,500 ticks. The monitor is stopped
    # mid-breach and kept stopped until the simulator has published the last tick, so well over
    # the 1,000 samples DDS keeps per topic for it went out meanwhile and ticks are lost, however
    # fast or slow the machine runs the simulator (a wait on the simulator's own word, not on the clock).
    proc, out = _live(tmp_path, publish_rate_hz=200.0)
    _wait_for(lambda: _log_has(out, "simulator", "waiting for"), what="the simulator")
    monitor = _node(proc, "monitor")
    _wait_for(lambda: _log_has(out, "simulator", "drop started"), what="the drop")
    time.sleep(0.6)
    monitor.suspend()  # SIGSTOP mid-breach
    _wait_for(lambda: _log_has(out, "simulator", "systems landed at t"), timeout=240.0,
              what="the simulator's last tick")
    monitor.resume()
    stdout, stderr = proc.communicate(timeout=300)
    summary = (out / "summary.md").read_text()
    assert proc.returncode == 3, stdout + stderr
    assert "not evaluated: " in summary and "not evaluated: 0" not in summary
    assert "No pair came within" not in summary and "no pair came within" not in stdout
    assert "NOT CHECKED" in stdout and "Traceback" not in stderr


def test_sigkill_to_live_orphans_no_node_and_the_recording_is_finished(tmp_path):
    proc, out = _live(tmp_path)
    _wait_for(lambda: _log_has(out, "simulator", "waiting for"), what="the simulator")
    nodes = [_node(proc, n) for n in ("recorder", "monitor", "simulator")]
    proc.kill()
    proc.wait()
    gone, alive = psutil.wait_procs(nodes, timeout=60)
    assert not alive, [p.cmdline() for p in alive]
    assert _has_footer(out / "stick" / "stick_0.mcap")  # the recorder finished on SIGTERM from the kernel


@pytest.mark.parametrize("signals", [(signal.SIGINT, signal.SIGINT), (signal.SIGTERM,)], ids=["two-sigint", "sigterm"])
def test_interrupting_live_finishes_the_recording_and_the_summary(tmp_path, signals):
    proc, out = _live(tmp_path)
    _wait_for(lambda: _log_has(out, "simulator", "waiting for"), what="the simulator")
    nodes = [_node(proc, n) for n in ("recorder", "monitor", "simulator")]
    _wait_for(lambda: _log_has(out, "simulator", "drop started"), what="the drop")
    time.sleep(1.0)  # mid-drop: jumpers airborne, none landed
    for sig in signals:
        proc.send_signal(sig)
        time.sleep(0.3)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stdout + stderr
    assert "Traceback" not in stderr and "ExternalShutdownException" not in stderr
    gone, alive = psutil.wait_procs(nodes, timeout=30)
    assert not alive
    assert _has_footer(out / "stick" / "stick_0.mcap")
    assert "Interrupted" in (out / "summary.md").read_text()
    # A recording in which no jumper landed still analyses (it raised IndexError in plan_view).
    r = subprocess.run([sys.executable, "-m", "para_sim_ros", "analyze", str(out / "stick"), "--out",
                        str(tmp_path / "an")], capture_output=True, text=True, cwd=ROOT, env=os.environ.copy(),
                       timeout=300)
    assert r.returncode in (0, 3) and "Traceback" not in r.stderr, r.stdout + r.stderr
    assert (tmp_path / "an" / "plan_view.png").read_bytes()[:4] == b"\x89PNG"
