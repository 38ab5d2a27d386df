"""Live-graph benchmarks (issue 11): `para-sim live` at 100 and 1,000 jumpers over real DDS, measured in one run.

100 jumpers at 50 Hz and 10 × real time, 1,000 jumpers at 10 Hz in real time: the simulator's
achieved tick rate, the start-up (the recorder's first log line to the simulator's "drop
started"), the monitor's latency (a tick's send time to its evaluation; for warnings, to the
warning), and whether every published message was recorded. Writes bench/live.json with the
machine and versions. DDS stays on this machine (loopback, a domain id of its own). Never run
by the test suite (timings are not tests).
"""

from __future__ import annotations

import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", str(201 + os.getpid() % 30))

import numpy as np  # noqa: E402
import yaml  # noqa: E402

from para_sim_ros.ros.live import run_live  # noqa: E402
from para_sim_ros.ros.status import read_status  # noqa: E402

HERE = Path(__file__).resolve().parent
MASSES = [90.0, 120.0, 70.0, 145.0]
CASES = {
    "100 jumpers, 50 Hz, 10x real time": {"n": 100, "publish_rate_hz": 50.0, "real_time_factor": 10.0,
                                          "stick.interval": 0.4, "aircraft.altitude": 300.0,
                                          "targets": {"rate_fraction_min": 0.95, "latency_p95_ms_max": 100.0}},
    "1,000 jumpers, 10 Hz, real time": {"n": 1000, "publish_rate_hz": 10.0, "real_time_factor": 1.0,
                                        "stick.interval": 0.1, "aircraft.altitude": 300.0,
                                        "targets": {"startup_s_max": 10.0, "warning_latency_p95_ms_max": 200.0}},
    "1,000 jumpers, 50 Hz, real time": {"n": 1000, "publish_rate_hz": 50.0, "real_time_factor": 1.0,
                                        "stick.interval": 0.1, "aircraft.altitude": 300.0,
                                        "targets": {"rate_fraction_min": 0.95, "warning_latency_p95_ms_max": 100.0,
                                                    "offline_over_drop_max": 1.0}},
    # issue 21: the same 1,000-jumper case with the Foxglove viewer and one connected client
    # (test/foxglove_client.py) taking the poses, tf, markers and warnings: within 10 % of it.
    "1,000 jumpers, 10 Hz, real time, Foxglove viewer + 1 client": {
        "n": 1000, "publish_rate_hz": 10.0, "real_time_factor": 1.0, "stick.interval": 0.1,
        "aircraft.altitude": 300.0, "foxglove": True, "compare_with": "1,000 jumpers, 10 Hz, real time",
        "targets": {"startup_s_max": 10.0, "warning_latency_p95_ms_max": 200.0}},
}
#: The viewer's client takes these (the heavy ones: a 1,000-jumper tick's poses, tf and markers).
CLIENT_TOPICS = ["/airdrop/poses", "/tf", "/airdrop/markers", "/airdrop/interaction_warnings"]
def run_case(name: str, case: dict, work: Path) -> dict:
    """One live run; its figures from the nodes' status files (ros/status.py) and the summary."""
    n = case["n"]
    values = {"aircraft.speed": 100.0, "aircraft.altitude": case["aircraft.altitude"],
              "stick.masses": np.resize(MASSES, n).tolist(), "stick.queues": 2,
              "stick.interval": case["stick.interval"], "publish_rate_hz": case["publish_rate_hz"],
              "real_time_factor": case["real_time_factor"]}
    cfg = work / f"stick{n}.yaml"
    cfg.write_text(yaml.safe_dump({"/**": {"ros__parameters": values}}))
    out = work / f"out{n}"
    client = None
    port = None
    if case.get("foxglove"):
        import socket

        sys.path.insert(0, str(HERE.parent / "test"))
        from foxglove_client import FoxgloveClient

        with socket.socket() as probe:
            probe.bind(("127.0.0.1", 0))
            port = probe.getsockname()[1]
        client = FoxgloveClient(port, CLIENT_TOPICS, connect_within=600.0, decode=False)
        client.start()
    t0 = time.monotonic()
    result = run_live(cfg, out, name=f"stick{n}", foxglove_port=port)
    wall = time.monotonic() - t0
    heard = client.finish() if client is not None else None
    logs = out / "logs"
    rec, sim, mon = (read_status(logs / f"{x}.json") for x in ("recorder", "simulator", "monitor"))
    lat = {k: float("nan") if v is None else v for k, v in mon["latency_ms"].items()}  # null: none measured
    lost = {t: k - result.recorded.get(t, 0) for t, k in result.published.items() if result.recorded.get(t, 0) != k}
    row = {"case": name, "jumpers": n, "requested_hz": sim["requested_hz"], "achieved_hz": sim["rate_hz"],
           "rate_fraction": sim["rate_hz"] / sim["requested_hz"], "ticks": sim["ticks"],
           "final_lag_s": sim["lag_s"], "startup_s": sim["since"]["running"] - rec["since"]["recording"],
           "latency_p50_ms": lat["p50"], "latency_p95_ms": lat["p95"],
           "warning_latency_p50_ms": lat["warning_p50"], "warning_latency_p95_ms": lat["warning_p95"],
           "published": sum(result.published.values()), "recorded": sum(result.recorded.values()),
           "lossless": not lost, "lost": lost, "missed_ticks": result.coverage.get("missed"),
           "monitor_agrees_offline": bool(result.offline.get("agree")),
           "disagreeing_pairs": result.offline.get("disagreeing", [])[:20],
           "offline_error": result.offline.get("error", ""), "wall_s": wall,
           "offline_s": float(result.offline.get("seconds", float("nan"))),
           "drop_s": sim["ticks"] * case["real_time_factor"] / case["publish_rate_hz"],
           "exit_codes": result.codes}
    row["offline_over_drop"] = row["offline_s"] / row["drop_s"]  # live's offline check against the drop's sim time
    if heard is not None:
        row["client_messages"] = {t: len(v) for t, v in heard.raw.items()}
        row["client_error"] = heard.error
    row["targets"] = case["targets"]
    row["met"] = row["lossless"] and all(row[k[:-4]] >= v if k.endswith("_min") else row[k[:-4]] <= v
                                         for k, v in case["targets"].items())
    return row


class _Kept:
    """A directory that stays (LIVE_KEEP), in place of a temporary one."""

    def __init__(self, path: str) -> None:
        self.path = path

    def __enter__(self) -> str:
        Path(self.path).mkdir(parents=True, exist_ok=True)
        return self.path

    def __exit__(self, *exc: object) -> None:
        return None


def main() -> None:
    """Run both cases, print a table, write bench/live.json."""
    import numba
    import rclpy  # noqa: F401 - the version below

    rows = []
    keep = os.environ.get("LIVE_KEEP")  # a directory to keep the runs in (bags, logs, summaries)
    with (tempfile.TemporaryDirectory() if not keep else _Kept(keep)) as tmp:
        for name, case in CASES.items():
            if os.environ.get("LIVE_CASES") and str(case["n"]) not in os.environ["LIVE_CASES"].split(","):
                continue
            if os.environ.get("LIVE_NAMES") and not any(part in name for part in os.environ["LIVE_NAMES"].split(";")):
                continue
            print(f"{name} ...", flush=True)
            rows.append(run_case(name, case, Path(tmp)))
            r = rows[-1]
            print(f"  {r['achieved_hz']:.2f} of {r['requested_hz']:g} Hz ({100 * r['rate_fraction']:.1f} %), "
                  f"start-up {r['startup_s']:.2f} s, latency p50/p95 {r['latency_p50_ms']:.1f}/"
                  f"{r['latency_p95_ms']:.1f} ms, warnings {r['warning_latency_p50_ms']:.1f}/"
                  f"{r['warning_latency_p95_ms']:.1f} ms, {r['recorded']} of {r['published']} messages recorded, "
                  f"missed ticks {r['missed_ticks']}, agree {r['monitor_agrees_offline']} "
                  f"(offline check {r['offline_s']:.1f} s for a {r['drop_s']:.0f} s drop), "
                  f"targets {'met' if r['met'] else 'NOT met'}", flush=True)
    by_name = {r["case"]: r for r in rows}
    for r in rows:  # a case measured against another one of the same run (the viewer's cost)
        base = by_name.get(CASES[r["case"]].get("compare_with", ""))
        if base is not None:
            r["rate_vs_base"] = r["achieved_hz"] / base["achieved_hz"]
            r["latency_p95_vs_base"] = r["latency_p95_ms"] / base["latency_p95_ms"]
            r["warning_latency_p95_vs_base"] = r["warning_latency_p95_ms"] / base["warning_latency_p95_ms"]
            r["within_10_percent"] = r["rate_vs_base"] >= 0.9 and r["latency_p95_vs_base"] <= 1.1
            r["met"] = r["met"] and r["within_10_percent"]
            print(f"  {r['case']}: rate {r['rate_vs_base']:.3f} x, latency p95 {r['latency_p95_vs_base']:.2f} x, "
                  f"warning latency p95 {r['warning_latency_p95_vs_base']:.2f} x of '{base['case']}'; the client "
                  f"heard {r.get('client_messages')}", flush=True)
    # A run of some cases (LIVE_CASES, LIVE_NAMES) keeps the other cases' rows of the last full run.
    kept = []
    if (HERE / "live.json").exists():
        kept = [r for r in json.loads((HERE / "live.json").read_text()).get("cases", []) if r["case"] not in by_name]
    doc = {"machine": {"cpus": os.cpu_count(), "python": sys.version.split()[0], "platform": platform.platform()},
           "versions": {"numpy": np.__version__, "numba": numba.__version__}, "cases": kept + rows}
    (HERE / "live.json").write_text(json.dumps(doc, indent=2) + "\n")
    print(f"wrote {HERE / 'live.json'}")


if __name__ == "__main__":
    main()
