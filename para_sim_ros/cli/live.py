"""`para-sim live` (the nodes on a real ROS graph, recorded) and `para-sim analyze` (a recording played back)."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from para_sim_ros.cli.common import json_text
from para_sim_ros.errors import DISAGREE, ConfigError
from para_sim_ros.physics.parameters import Scenario


def cmd_live(args: argparse.Namespace) -> int:
    """`para-sim live`: simulator + monitor + recorder on a real ROS graph; the bag DIR/<name>/, summary.md."""
    from para_sim_ros.fileio import check_writable_dir
    from para_sim_ros.resources import config_dir

    config = Path(args.config) if args.config else config_dir() / "two_queue_stick.yaml"
    Scenario.load(config)  # bad input stops here, before any process starts
    port = args.foxglove
    if port is not None and not 0 <= port <= 65535:
        raise ConfigError("--foxglove", f"{port} is not a TCP port in [0, 65535] (0: any free port)")
    if port:  # taken: refused now (exit 2), not a viewer dying after the drop has started
        import socket

        with socket.socket() as probe:
            try:
                probe.bind(("127.0.0.1", port))
            except OSError:
                raise ConfigError("--foxglove", f"port {port} on 127.0.0.1 is in use (0: any free port)") from None
    out = check_writable_dir(args.out, field="--out")
    from para_sim_ros.ros.live import graph_environment, run_live
    from para_sim_ros.ros.live_summary import print_summary

    # This process joins the nodes' graph: it takes their environment (DDS on this machine, one
    # domain) once, here at the program's top, before rclpy starts; run_live itself changes none.
    env = graph_environment(os.environ)
    os.environ.update(env)
    from para_sim_ros.fileio import locked_dir

    with locked_dir(out, field="--out"):  # the input was accepted: the nodes write into it, one run at a time
        result = run_live(config.resolve(), out.resolve(), name=config.stem, foxglove_port=port, env=env)
    print_summary(result)
    if result.died:
        print(f"para-sim: the {', '.join(result.died)} died mid-drop: the live check is incomplete (exit {DISAGREE}); "
              f"see {result.summary}", file=sys.stderr)
        return DISAGREE
    bad = {k: v for k, v in result.codes.items() if v != 0}
    if bad:
        print(f"para-sim: error: node exit codes {bad}; logs in {out / 'logs'}", file=sys.stderr)
        return 1
    if result.interrupted:
        return 130
    if not result.safe_to_report:
        print(f"para-sim: the live check is incomplete or disagrees with the recording (exit {DISAGREE}); "
              f"see {result.summary}", file=sys.stderr)
        return DISAGREE
    return 0


def cmd_analyze(args: argparse.Namespace) -> int:
    """`para-sim analyze`: playback analysis of a recording."""
    from para_sim_ros.analysis import playback, report
    from para_sim_ros.fileio import check_writable_dir
    from para_sim_ros.recording.reader import RecordingError, Recovery, check_file

    try:
        check_file(args.recording)
    except RecordingError as exc:
        raise ConfigError("RUN.mcap", str(exc)) from None
    rec = Path(args.recording)
    default = rec.with_name(rec.name + "_analysis") if rec.is_dir() else rec.with_suffix("")  # never inside a bag
    out = check_writable_dir(args.out or default, field="--out")
    recovery = Recovery() if args.recover else None
    try:
        pb = playback.load(args.recording, recover=args.recover, report=recovery)
    except RecordingError as exc:
        raise ConfigError("RUN.mcap", str(exc)) from None
    result = report.write(pb, out, Path(args.recording).name, figures=not args.no_figures, recovery=recovery)
    agree = all(w["agree"] for w in result["warnings"])
    if recovery is not None:
        print(f"para-sim: --recover: {recovery.describe()}", file=sys.stderr)
    code = 0 if agree else DISAGREE
    if args.json:
        print(json_text(result))
        return code
    from para_sim_ros.cluster.criteria import headline

    if result["partial"]:
        print(f"PARTIAL: {result['partial']}")
    print(headline(result["verdict"]))
    print(f"{len(result['jumpers'])} jumpers, {result['ticks']} ticks from {args.recording}")
    for p in result["pairs"]:
        crit = p["critical_distance"]
        clear = p.get("clearance")
        if crit is None:  # the follower's lines never stretched in this recording (it ended first)
            print(f"  {p['leader']}-{p['follower']}: not reached (no line stretch of {p['follower']} recorded)")
            continue
        print(f"  {p['leader']}-{p['follower']}: critical {crit:.2f} m at {p['critical_time']:.3f} s vs Eq. 6 "
              f"{p['safety_distance']:.2f} m -> {'safe' if p['safe'] else 'UNSAFE'}"
              f"; nearest parts {'-' if clear is None else round(clear, 2)} m")
    print(f"monitor warnings {'agree' if agree else 'DISAGREE'} with the offline breaches "
          f"({len(result['breaching_pairs_monitor'])} vs {len(result['breaching_pairs_offline'])} pairs)")
    print(f"wrote {out}/analysis.md, analysis.json, trajectories.csv and figures")
    if not agree:
        print(f"para-sim: the monitor's warnings disagree with the recomputation (exit {DISAGREE})", file=sys.stderr)
    return code
