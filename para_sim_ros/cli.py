"""`para-sim`: the offline command line (jump, carp, reproduce, plan, montecarlo, live, analyze)."""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

from para_sim_ros.cluster.jump import JUMPER_FIELDS as JUMPER_FIELDS  # the CLI's names, as importers have them
from para_sim_ros.cluster.jump import jump_result as jump_result
from para_sim_ros.errors import DISAGREE, ConfigError, UsageError
from para_sim_ros.physics.parameters import Scenario, check_value, parse_override
from para_sim_ros.physics.profiles import DEFAULT_PROFILE, PROFILES


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error as one line and exit status 2."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(self.prog, message)


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """Load --config and apply every --set override (names as in DESIGN §5)."""
    overrides = {}
    for text in args.set or []:
        key, value = parse_override(text)
        check_value(key, value)
        overrides[key] = value
    return Scenario.load(args.config, overrides)


def _cmd_jump(args: argparse.Namespace) -> int:
    """`para-sim jump` (cli_jump)."""
    from para_sim_ros.cli_jump import cmd_jump

    return cmd_jump(args, scenario_from_args(args))


def _cmd_carp(args: argparse.Namespace) -> int:
    """`para-sim carp` (cli_jump)."""
    from para_sim_ros.cli_jump import cmd_carp

    return cmd_carp(args, scenario_from_args(args))


def cmd_reproduce(args: argparse.Namespace) -> int:
    """`para-sim reproduce`: the paper's validation and studies, figures, claims.json, report.md."""
    import tempfile

    from para_sim_ros.fileio import check_writable_dir
    from para_sim_ros.progress import Progress
    from para_sim_ros.studies.reproduce import reproduce

    out = check_writable_dir(args.out, field="--out")
    try:
        out.mkdir(parents=True, exist_ok=True)  # nothing to refuse after this: reproduce takes no other input
    except OSError as exc:
        raise ConfigError("--out", f"output directory {out} cannot be made ({exc.strerror})") from None
    # Everything is written into a scratch folder and moved in at the end: nothing half-written.
    with tempfile.TemporaryDirectory(dir=out, prefix=".reproduce-") as scratch:
        by_profile = reproduce(Path(scratch), model=args.model, progress=Progress("reproduce"))
        _remove_other_layout(out, both=args.model == "both")
        for f in Path(scratch).iterdir():
            if f.is_dir() and (out / f.name).is_dir():
                for g in f.iterdir():
                    g.replace(out / f.name / g.name)
            else:
                f.replace(out / f.name)
    for name, claims in by_profile.items():
        print(f"{name} profile:")
        width = max(len(c.id) for c in claims)
        for c in claims:
            print(f"  {c.id:<{width}}  {c.verdict:<15} paper {c.paper}  model {c.model} {c.unit}")
        where = out / name if len(by_profile) > 1 else out
        fit = json.loads((where / "calibration.json").read_text())
        print(f"  calibration: {', '.join(fit['consumed_claims']) or 'nothing'} consumed; "
              + (", ".join(f"{k} = {v:g}" for k, v in fit["fitted"].items()) or "no constant fitted"))
    print(f"wrote {out / 'report.md'}, the claims, checks and calibration JSON and the figures")
    return 0


#: The files `reproduce` writes per profile (in --out for one profile, in --out/<profile>/ for both).
REPRODUCE_FILES = ("claims.json", "checks.json", "calibration.json")


def _remove_other_layout(out: Path, *, both: bool) -> None:
    """An earlier run's files of the other layout, which would sit beside this run's as if they were its."""
    from para_sim_ros.physics.profiles import PROFILES

    dirs = [out] if both else [out / p for p in PROFILES]
    for d in dirs:
        for name in REPRODUCE_FILES:
            if (d / name).is_file():
                (d / name).unlink()
        if d != out and d.is_dir() and not any(d.iterdir()):
            d.rmdir()


def _cmd_montecarlo(args: argparse.Namespace) -> int:
    """`para-sim montecarlo` (cli_plan)."""
    from para_sim_ros.cli_plan import cmd_montecarlo

    return cmd_montecarlo(args, scenario_from_args(args))


def cmd_live(args: argparse.Namespace) -> int:
    """`para-sim live`: simulator + monitor + recorder on a real ROS graph; the bag DIR/<name>/, summary.md."""
    from para_sim_ros.fileio import check_writable_dir
    from para_sim_ros.resources import config_dir

    config = Path(args.config) if args.config else config_dir() / "two_queue_stick.yaml"
    Scenario.load(config)  # bad input stops here, before any process starts
    port = args.foxglove
    if port is not None and not 0 <= port <= 65535:
        raise ConfigError("--foxglove", f"{port} is not a TCP port in [0, 65535] (0: any free port)")
    out = check_writable_dir(args.out, field="--out")
    from para_sim_ros.ros.live import run_live
    from para_sim_ros.ros.live_summary import print_summary

    out.mkdir(parents=True, exist_ok=True)  # the input was accepted: the nodes write into it
    result = run_live(config.resolve(), out.resolve(), name=config.stem, foxglove_port=port)
    print_summary(result)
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
    result = report.write(pb, out, Path(args.recording).name, figures=not args.no_figures)
    agree = all(w["agree"] for w in result["warnings"])
    if recovery is not None:
        result["recovery"] = {"messages": recovery.messages, "stopped_at": recovery.stopped_at,
                              "file_size": recovery.file_size, "reason": recovery.reason}
        print(f"para-sim: --recover: {recovery.describe()}", file=sys.stderr)
    code = 0 if agree else DISAGREE
    if args.json:
        print(json.dumps(result, indent=2))
        return code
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


def _cmd_plan(args: argparse.Namespace) -> int:
    """`para-sim plan` (cli_plan)."""
    from para_sim_ros.cli_plan import cmd_plan

    return cmd_plan(args)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = _Parser(prog="para-sim", description="Airdrop stick simulator (paper Eq. 1-6).")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    jump = sub.add_parser("jump", help="simulate the configured stick offline")
    jump.add_argument("--config", help="ROS 2 parameter YAML (default: built-in Section 3 values)")
    jump.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a parameter (YAML value)")
    jump.add_argument("--json", action="store_true", help="print JSON (DESIGN §7 fields)")
    jump.add_argument("--plot", metavar="F.png", help="write velocity-time and trajectory figures")
    jump.add_argument("--plot-seconds", type=float, default=6.0, help="time span of --plot after exit, s")
    jump.set_defaults(func=_cmd_jump)
    cp = sub.add_parser("carp", help="computed air release point: where the first jumper leaves, in this wind")
    cp.add_argument("--config", help="ROS 2 parameter YAML (default: built-in Section 3 values)")
    cp.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a parameter (YAML value)")
    cp.add_argument("--dz-length", type=float, help="drop-zone length along the track, m")
    cp.add_argument("--dz-width", type=float, help="drop-zone width across the track, m")
    cp.add_argument("--json", action="store_true", help="print JSON (DESIGN §8 fields)")
    cp.set_defaults(func=_cmd_carp)
    rep = sub.add_parser("reproduce", help="the paper's validation and studies: figures, claims.json, report.md")
    rep.add_argument("--out", default="reproduce_out", help="output directory (default: reproduce_out)")
    rep.add_argument("--model", default=DEFAULT_PROFILE, choices=(*PROFILES, "both"),
                     help="model profile (physics/profiles.py): paper (default), fill_time, or both side by side")
    rep.set_defaults(func=cmd_reproduce)
    pl = sub.add_parser("plan", help="exit order and intervals that keep every adjacent pair safe")
    pl.add_argument("--masses", help="airborne masses, kg, comma-separated (e.g. 90,120,70,145); not with --formation")
    pl.add_argument("--formation", choices=("in_trail", "step_up", "lateral"),
                    help="a formation config's pattern: the smallest such spacing keeping every cross-stick pair "
                         "beyond margin × Eq. 6 (with --dispersion: to --probability per pair of aircraft)")
    pl.add_argument("--max", type=float, default=1000.0,
                    help="with --formation: largest spacing tried, m (default 1000)")
    pl.add_argument("--speed", type=float, help="deplaning velocity, m/s (default: config)")
    pl.add_argument("--altitude", type=float, help="exit height above the drop zone, m (default: config)")
    pl.add_argument("--queues", type=int, default=2, help="1 or 2 exit queues (default 2)")
    pl.add_argument("--exit-width", type=float, default=2.5, help="exit width, m (default 2.5)")
    pl.add_argument("--min-interval", type=float, default=0.4, help="door's minimum interval, s (default 0.4)")
    pl.add_argument("--margin", type=float, default=1.0, help="required critical distance / Eq. 6 distance (default 1)")
    pl.add_argument("--config", help="ROS 2 parameter YAML for the canopy (default: built-in Section 3 values)")
    pl.add_argument("--objective", choices=("critical", "clearance"), default="critical",
                    help="keep critical distances above margin × Eq. 6, or clearances above --min-clearance")
    pl.add_argument("--min-clearance", type=float, default=2.0,
                    help="with --objective clearance: nearest parts at line stretch, m (default 2)")
    pl.add_argument("--dispersion", metavar="F", help="YAML with a dispersion: block: plan to --probability")
    pl.add_argument("--probability", type=float, help="largest P(breach) per adjacent pair (with --dispersion)")
    pl.add_argument("--runs", type=int, default=400, help="runs pricing each gap and checking the plan (default 400)")
    pl.add_argument("--seed", type=int, default=0, help="seed of the pricing runs (the check uses seed + 1)")
    pl.add_argument("--workers", type=int, default=0, help="Dask workers for the check (default 0: this process)")
    pl.add_argument("--json", action="store_true", help="print JSON (DESIGN §7 fields)")
    pl.set_defaults(func=_cmd_plan)
    mc = sub.add_parser("montecarlo", help="probability of a breach and landing footprints over dispersed runs")
    mc.add_argument("--config", help="ROS 2 parameter YAML with a top-level dispersion: block (DESIGN §8)")
    mc.add_argument("--dispersion", metavar="F", help="YAML file whose dispersion: block to use (default: --config's)")
    mc.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a parameter (YAML value)")
    mc.add_argument("--runs", type=int, required=True, help="number of runs (drops of the stick)")
    mc.add_argument("--seed", type=int, default=0, help="study seed S: run i draws from SeedSequence([S, i])")
    mc.add_argument("--workers", type=int, help="Dask LocalCluster worker processes (0: in this process)")
    mc.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="an existing Dask scheduler")
    mc.add_argument("--batch", type=int, default=256, help="runs flown together per task (default 256)")
    mc.add_argument("--until-halfwidth", type=float, help="stop once every 95 %% interval is this narrow")
    mc.add_argument("--table", choices=("parquet", "csv"), default="parquet", help="per-run table format")
    mc.add_argument("--dz-length", type=float, help="drop-zone length along the track, m (drawn on the footprint)")
    mc.add_argument("--dz-width", type=float, help="drop-zone width across the track, m")
    mc.add_argument("--out", default="montecarlo_out", help="output directory (default: montecarlo_out)")
    mc.add_argument("--json", action="store_true", help="print montecarlo.json")
    mc.set_defaults(func=_cmd_montecarlo)

    lv = sub.add_parser("live", help="simulator + monitor + recorder on a real ROS 2 graph")
    lv.add_argument("--config", help="ROS 2 parameter YAML (default: config/two_queue_stick.yaml)")
    lv.add_argument("--out", default="live_out", help="output directory (default: live_out)")
    lv.add_argument("--foxglove", nargs="?", const=8765, type=int, metavar="PORT",
                    help="also serve the drop live to Foxglove on ws://127.0.0.1:PORT (default 8765; 0: any free port)")
    lv.set_defaults(func=cmd_live)
    an = sub.add_parser("analyze", help="playback analysis of a recording")
    an.add_argument("recording", metavar="RUN.mcap", help="a recording made by `para-sim live` or the recorder: "
                    "a rosbag2 bag directory or its .mcap")
    an.add_argument("--out", help="output directory (default: next to the recording: <bag>_analysis, or the "
                    ".mcap's name)")
    an.add_argument("--json", action="store_true", help="print JSON")
    an.add_argument("--recover", action="store_true", help="read the complete chunks of an unfinished file")
    an.add_argument("--no-figures", action="store_true",
                    help="numbers only (analysis.json, analysis.md, trajectories.csv): for many recordings")
    an.set_defaults(func=cmd_analyze)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: exit 0 on success, 2 on bad input (one line naming the field), 1 on failure."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        return int(args.func(args))
    except ConfigError as exc:
        print(f"para-sim: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("para-sim: interrupted", file=sys.stderr)
        return 130
    except RuntimeError as exc:
        print(f"para-sim: failed: {exc}", file=sys.stderr)
        return 1
    except BrokenPipeError:
        return 0
    except Exception as exc:  # a bug: one line (PARA_SIM_TRACEBACK=1 shows where)
        if os.environ.get("PARA_SIM_TRACEBACK"):
            raise
        print(f"para-sim: internal error: {type(exc).__name__}: {str(exc)[:300]} "
              "(PARA_SIM_TRACEBACK=1 shows the traceback)", file=sys.stderr)
        return 1


def entry() -> None:
    """Console-script wrapper."""
    sys.exit(main())


if __name__ == "__main__":
    entry()
