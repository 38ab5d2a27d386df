"""`para-sim live`: recorder, monitor and simulator as separate processes on one DDS graph.

This is what a launch file would do: start the recorder and the monitor first, the
simulator holding sim time 0 until both have matched its pose topics, print warnings
as they happen, stop everything once all have landed, and summarise.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from para_sim_ros.cluster.criteria import DEPLOYED_SEPARATION
from para_sim_ros.errors import ConfigError
from para_sim_ros.fileio import atomic_write_text
from para_sim_ros.recording import cdr
from para_sim_ros.ros.live_summary import (
    CONSOLE_LINES,
    PAGE_PAIRS,
    PAIRS_TABLE,
    Coverage,
    LiveResult,
    Offline,
    PairLog,
    pairs_csv,
    summary_markdown,
)
from para_sim_ros.ros.status import PARAMETER as STATUS
from para_sim_ros.ros.status import read_status
from para_sim_ros.ros.topics import DIAGNOSTICS, EVENTS_TOPIC, RELIABLE, WARNINGS

#: prctl option: a signal the kernel sends the child when its parent dies (linux/prctl.h).
PR_SET_PDEATHSIG = 1


class WarningPrinter(Node):
    """Prints each breach when it starts and when it clears."""

    def __init__(self, pairs: dict[tuple[str, str], PairLog],
                 critical: dict[tuple[str, str], dict[str, float]] | None = None,
                 contacts: dict[tuple[str, str], float] | None = None) -> None:
        super().__init__("live_console")
        self.pairs = pairs
        self.critical = {} if critical is None else critical  # the paper's criterion per pair, as the monitor judged it
        self.window_start, self.in_window, self.held = time.monotonic(), 0, 0  # console lines per wall second
        self.contacts = {} if contacts is None else contacts  # closest parts per pair at or below the threshold
        self.monitor_accounted = -1  # ticks the monitor evaluated or counted missed, from its latest health status
        # raw, read by recording.cdr: rclpy's conversion of a 400-pair array cost ~13 ms, at 50 Hz most of a core
        self.create_subscription(DiagnosticArray, "/airdrop/interaction_warnings", self._on, RELIABLE, raw=True)
        self.create_subscription(DiagnosticArray, "/diagnostics", self._health, RELIABLE)

    def _say(self, line: str) -> None:
        """Print a warning line; past CONSOLE_LINES a wall second, count it instead (summary.md has them all)."""
        now = time.monotonic()
        if now - self.window_start >= 1.0:
            if self.held:
                print(f"  ... and {self.held} more warning line(s) in that second (all in summary.md)", flush=True)
            self.window_start, self.in_window, self.held = now, 0, 0
        self.in_window += 1
        if self.in_window <= CONSOLE_LINES:
            print(line, flush=True)
        else:
            self.held += 1

    def _health(self, msg: DiagnosticArray) -> None:
        for st in msg.status:
            if st.name == "airdrop/monitor":
                kv = {v.key: v.value for v in st.values}
                try:
                    accounted = int(kv.get("evaluations", -1)) + int(kv.get("missed_ticks", 0))
                except ValueError:  # not the monitor's (a peer on the graph): said, never the run's end
                    self.get_logger().error("a diagnostics status named airdrop/monitor whose counts are not "
                                            "whole numbers: ignored", throttle_duration_sec=5.0)
                    continue
                self.monitor_accounted = accounted

    def _on(self, data: bytes) -> None:
        try:
            t, statuses = cdr.diagnostic_array(data)
            if any("leader" not in kv or "follower" not in kv for _, _, kv in statuses):
                raise ValueError("a status without leader and follower")
        except ValueError as exc:  # not the monitor's: said, not shown (the offline check reads the recording)
            self.get_logger().error(f"a warnings message it cannot read: {exc}", throttle_duration_sec=5.0)
            return
        for level, name, kv in statuses:
            key = (kv["leader"], kv["follower"])
            if name.startswith("airdrop/critical/"):  # the paper's criterion, once per pair at line stretch
                if "critical_distance_m" not in kv:  # not judged: its ticks were missed
                    self._say(f"  t = {t:7.3f} s  CRITICAL  {key[0]}-{key[1]}: NOT JUDGED (ticks missed)")
                    continue
                row = {"distance": float(kv["critical_distance_m"]), "threshold": float(kv["threshold_m"]),
                       "time": float(kv["critical_time_s"]), "unsafe": level == cdr.ERROR}
                self.critical[key] = row
                verdict = "UNSAFE (below Eq. 6)" if row["unsafe"] else "safe"
                self._say(f"  t = {t:7.3f} s  CRITICAL  {key[0]}-{key[1]}: {row['distance']:5.2f} m at line "
                          f"stretch vs Eq. 6 {row['threshold']:.2f} m: {verdict}")
                continue
            if name.startswith("airdrop/clearance/"):  # parts within monitor.clearance_threshold
                if key not in self.contacts:
                    self.contacts[key] = float(kv["clearance_m"])
                    self._say(f"  t = {t:7.3f} s  CLEARANCE  {key[0]}-{key[1]}: parts {float(kv['clearance_m']):.2f} "
                              f"m apart (threshold {float(kv['clearance_threshold_m']):g} m)")
                self.contacts[key] = min(self.contacts[key], float(kv["clearance_m"]))
                continue
            sep = float(kv["separation_m"])
            log = self.pairs.get(key)
            if level == cdr.WARN:
                thr = float(kv["threshold_m"])
                if log is None or not log.open:
                    self._say(f"  t = {t:7.3f} s  WARN  {key[0]}-{key[1]}: {sep:5.2f} m < {thr:.2f} m "
                              f"({kv['leader_phase']} / {kv['follower_phase']}"
                              f"{'' if kv.get('criterion') == DEPLOYED_SEPARATION else ': before line stretch'})")
                if log is None:
                    log = self.pairs[key] = PairLog(first=t, last=t, closest=sep, threshold=thr)
                log.open, log.last, log.closest = True, t, min(log.closest, sep)
                log.warnings += 1
                if kv.get("criterion") == DEPLOYED_SEPARATION:
                    log.deployed += 1
                    log.closest_deployed = min(log.closest_deployed, sep)
            elif log is not None and log.open:
                log.open = False
                self._say(f"  t = {t:7.3f} s  clear {key[0]}-{key[1]}: {sep:5.2f} m")


def _status_file(logs: Path, name: str) -> Path:
    """Where a node started by `live` keeps its status (ros/status.py): logs/<name>.json."""
    return logs / f"{name}.json"


def _status(logs: Path, name: str) -> dict[str, Any]:
    """A node's latest status document; {} if it wrote none (stopped before it started)."""
    return read_status(_status_file(logs, name))


def _counts(logs: Path, name: str, key: str) -> dict[str, int]:
    """The per-topic counts a node reported at exit (`published`, `recorded`); {} if it did not finish.

    A recorder whose writes were refused ("failed") reports what it wrote before.
    """
    doc = _status(logs, name)
    counts = doc.get(key, {}) if doc.get("state") in ("finished", "failed") else {}
    return {str(k): int(v) for k, v in counts.items()}


def _die_with_parent() -> None:
    """In the child before exec: SIGTERM when `live` dies, even by SIGKILL (no orphaned nodes)."""
    import ctypes

    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


def yaml_string(value: object) -> str:
    """A `-p name:=value` value rcl reads back as exactly this string (a path with ' #', ': ' or quotes in it).

    rcl parses the value as YAML, where ` #` starts a comment: `output:=DIR/run #1` recorded to
    `DIR/run` (issue 33 item 2). A single-quoted YAML scalar keeps every character; its quotes doubled.
    """
    return "'" + str(value).replace("'", "''") + "'"


def _start(name: str, args: list[str], logs: Path, env: dict[str, str]) -> subprocess.Popen[bytes]:
    """Start an installed node executable: its log in logs/<name>.log, its status in logs/<name>.json.

    It dies with this process.
    """
    exe = Path(sys.executable).parent / name
    _status_file(logs, name).unlink(missing_ok=True)  # an earlier run's status is not this one's
    log = (logs / f"{name}.log").open("w")
    return subprocess.Popen([str(exe), "--ros-args", *args, "-p", f"{STATUS}:={yaml_string(_status_file(logs, name))}"],
                            stdout=log, stderr=subprocess.STDOUT, env=env, start_new_session=True,
                            preexec_fn=_die_with_parent)


def _stop(proc: subprocess.Popen[bytes], timeout: float = 30.0) -> int:
    """SIGINT and wait (the recorder finishes its file); SIGKILL only if it hangs."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        return proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.wait()


#: Wall time allowed for the recorder and monitor to come up, s.
STARTUP_TIMEOUT = 60.0
#: Wall time the monitor is given to evaluate its backlog once the simulator has finished, s.
CATCH_UP = 30.0


def _await_listeners(node: Node, procs: dict[str, subprocess.Popen[bytes]], logs: Path) -> None:
    """Before the drop starts: the recorder records the monitor's topics and this console hears it."""
    wanted = {node.resolve_topic_name(t) for t in (WARNINGS, DIAGNOSTICS)}
    deadline = time.monotonic() + STARTUP_TIMEOUT
    while time.monotonic() < deadline:
        _spin(node)
        for name, proc in procs.items():
            if proc.poll() is not None:
                raise RuntimeError(f"{name} exited at start-up; see {logs / (name + '.log')}")
        recording = set(_status(logs, "recorder").get("topics", []))
        if wanted <= recording and node.count_publishers(WARNINGS) > 0:
            end = time.monotonic() + 0.5  # let the subscriptions' side of discovery settle
            while time.monotonic() < end:
                _spin(node)
            return
    raise RuntimeError(f"recorder and monitor not ready after {STARTUP_TIMEOUT:g} s; see {logs}")


def _await_viewer(node: Node, proc: subprocess.Popen[bytes], logs: Path) -> str:
    """The viewer's address once it serves (its status says so), before the drop starts."""
    deadline = time.monotonic() + STARTUP_TIMEOUT
    while time.monotonic() < deadline:
        _spin(node)
        if proc.poll() is not None:
            raise RuntimeError(f"viewer exited at start-up (port taken?); see {logs / 'viewer.log'}")
        status = _status(logs, "viewer")
        if status.get("state") == "serving":
            return str(status["address"])
    raise RuntimeError(f"viewer not serving after {STARTUP_TIMEOUT:g} s; see {logs / 'viewer.log'}")


def graph_environment(environ: Mapping[str, str]) -> dict[str, str]:
    """The environment the nodes run in: `environ` with DDS kept on this machine and a domain of its own.

    What the caller set wins (a test session's domain, a user's); the defaults are loopback
    discovery and a domain id from this process's pid.
    """
    env = dict(environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 200))
    return env


def run_live(config: Path, out: Path, *, name: str, timeout: float = 3600.0,
             foxglove_port: int | None = None, env: Mapping[str, str] | None = None) -> LiveResult:
    """Run the live airdrop; the scenario was validated by the caller. foxglove_port: also serve it live.

    env: the nodes' environment (graph_environment(os.environ) if not given). This process's own
    console joins the same domain; its discovery range is its own environment's, which must keep
    DDS on this machine as the nodes' does (the `para-sim` entry point sees to it).
    """
    env = graph_environment(os.environ if env is None else env)
    if os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") != env["ROS_AUTOMATIC_DISCOVERY_RANGE"]:
        raise RuntimeError("this process's ROS_AUTOMATIC_DISCOVERY_RANGE differs from the nodes': set it before "
                           "starting (para-sim's entry point keeps DDS on this machine)")
    recording = out / name  # a rosbag2 bag directory; summary.md and logs/ beside it
    _replace_bag(recording)
    logs = out / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    result = LiveResult(recording=recording, summary=out / "summary.md")
    params = ["--params-file", str(config)]
    print(f"live airdrop: {config} -> {recording} (ROS_DOMAIN_ID {env['ROS_DOMAIN_ID']}, "
          f"discovery {env['ROS_AUTOMATIC_DISCOVERY_RANGE']})", flush=True)
    # Ctrl-C and SIGTERM take the same way out: stop the nodes in order, finish the recording.
    _STOP.clear()
    previous = {sig: signal.signal(sig, _interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}
    procs: dict[str, subprocess.Popen[bytes]] = {}
    node = None
    start = time.monotonic()
    try:
        procs["recorder"] = _start("recorder", ["-p", f"output:={yaml_string(recording)}"], logs, env)
        procs["monitor"] = _start("monitor", params, logs, env)
        rclpy.init(domain_id=int(env["ROS_DOMAIN_ID"]), signal_handler_options=SignalHandlerOptions.NO)
        node = WarningPrinter(result.pairs, result.critical, result.contacts)
        _await_listeners(node, procs, logs)
        if foxglove_port is not None:
            procs["viewer"] = _start("viewer", ["-p", f"port:={foxglove_port}"], logs, env)
            address = _await_viewer(node, procs["viewer"], logs)
            print(f"Foxglove: open a WebSocket connection to {address} (layout: config/foxglove_layout.json)",
                  flush=True)
        procs["simulator"] = _start("simulator", [*params, "-p", "wait_for_subscribers:=2",
                                                  "-p", "wait_for_every_topic:=true",
                                                  "-p", "exit_when_landed:=true", "-p", "wait_timeout:=60.0"],
                                    logs, env)
        while procs["simulator"].poll() is None and time.monotonic() - start < timeout and not result.died:
            _spin(node)
            for other in ("recorder", "monitor"):
                if procs[other].poll() is not None:  # the rest is stopped and the summary says what survived
                    result.died[other] = procs[other].returncode
                    print(f"para-sim: the {other} exited early (status {procs[other].returncode}): stopping the "
                          f"drop; see {logs / (other + '.log')}", file=sys.stderr, flush=True)
        if result.died:
            raise _NodeDied
        # The monitor caught up: its health accounts for every tick the simulator announced (its
        # status at exit counts them), at most CATCH_UP s; what it has not evaluated by then is missed.
        announced = _counts(logs, "simulator", "published").get(node.resolve_topic_name(EVENTS_TOPIC), 0)
        end = time.monotonic() + CATCH_UP
        while time.monotonic() < end and node.monitor_accounted < announced:
            _spin(node)
        settle = time.monotonic() + 0.5  # the last warnings' delivery
        while time.monotonic() < settle:
            _spin(node)
    except _NodeDied:
        pass  # the nodes still running are stopped below, in order; the summary is written from what is left
    except KeyboardInterrupt:
        result.interrupted = True
        print("interrupted: stopping the nodes and finishing the recording (further Ctrl-C is ignored)",
              file=sys.stderr, flush=True)
    finally:
        # The recorder is stopped last so it finishes the file with everything; a second Ctrl-C
        # or SIGTERM must not cut that short.
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)
        for name_ in ("simulator", "monitor", "viewer", "recorder"):
            if name_ in procs:
                result.codes[name_] = _stop(procs[name_])
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    result.published = _counts(logs, "simulator", "published")
    for topic, n in _counts(logs, "monitor", "published").items():  # both publish on diagnostics
        result.published[topic] = result.published.get(topic, 0) + n
    result.recorded = _counts(logs, "recorder", "recorded")
    recorder = _status(logs, "recorder")
    if recorder.get("state") == "failed":  # its writes were refused: the file holds what came before
        result.died.setdefault("recorder", result.codes.get("recorder", 0))
        result.recorder_error = str(recorder.get("error", ""))
    monitor = _status(logs, "monitor")
    if monitor.get("state") == "finished":
        c = monitor["coverage"]
        result.coverage = Coverage(evaluated=int(c["evaluated"]), missed=int(c["missed"]), late=int(c["late"]),
                                   spans=[str(x) for x in c["spans"]])
        result.judged = {k: monitor[k] for k in ("verdict", "criteria", "pairs") if k in monitor}
    result.simulator_finished = _status(logs, "simulator").get("state") == "finished"
    ticks = result.published.get("/airdrop/events")
    if result.coverage and ticks is not None:
        # Ticks the monitor never even heard of (still queued when it was stopped) are missed too.
        unheard = ticks - result.coverage["evaluated"] - result.coverage["missed"]
        if unheard > 0:
            result.coverage["missed"] += unheard
            result.coverage["spans"].append(f"{unheard} tick(s) never received")
    result.offline = _recompute(recording, recover="recorder" in result.died)
    if len(result.pairs) > PAGE_PAIRS:  # the page keeps the worst; every pair goes to a table beside it
        atomic_write_text(result.summary.with_name(PAIRS_TABLE), pairs_csv(result))
    atomic_write_text(result.summary, summary_markdown(result, config))
    return result


def _replace_bag(bag: Path) -> None:
    """Remove an earlier run's bag at this path (the recorder never overwrites one); refuse anything else."""
    if not bag.exists():
        return
    if not bag.is_dir() or any(p.name != "metadata.yaml" and p.suffix != ".mcap" for p in bag.iterdir()):
        raise ConfigError("--out", f"{bag} exists and is not a bag of an earlier run: move it or choose another --out")
    shutil.rmtree(bag)


#: Set by SIGINT or SIGTERM; the console's loops unwind on it between spins.
_STOP = threading.Event()


def _interrupt(signum: int, _frame: object) -> None:
    """SIGINT or SIGTERM to `live`: ask for the orderly shutdown (the loops raise KeyboardInterrupt).

    Raised from the handler itself, KeyboardInterrupt could land inside rclpy's C++ while it
    converts a callback's argument, and come out as pybind11's RuntimeError (exit 1, seen on a
    second Ctrl-C); a flag looked at between spins cannot.
    """
    _STOP.set()


def _spin(node: Node) -> None:
    """One pass of the console's executor, then unwind if a stop was asked for."""
    rclpy.spin_once(node, timeout_sec=0.05)
    if _STOP.is_set():
        raise KeyboardInterrupt


class _NodeDied(Exception):
    """A node exited before the drop ended (LiveResult.died names it): the run stops and reports what survived."""


def _recompute(recording: Path, *, recover: bool = False) -> Offline:
    """The recording's breaches recomputed offline, and whether the monitor's warnings agree tick by tick.

    recover: the recorder did not finish its file (it died): its complete chunks are read.
    """
    from para_sim_ros.analysis import playback, report
    from para_sim_ros.recording.reader import RecordingError

    t0 = time.monotonic()
    try:
        result = report.summarize(playback.load(recording, recover=recover))
    except RecordingError as exc:
        return Offline(agree=False, error=str(exc))
    return Offline(agree=all(w["agree"] for w in result["warnings"]), seconds=time.monotonic() - t0,
                   pairs_offline=result["breaching_pairs_offline"], pairs_monitor=result["breaching_pairs_monitor"],
                   disagreeing=[f"{w['leader']}-{w['follower']}" for w in result["warnings"] if not w["agree"]])
