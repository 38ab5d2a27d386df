"""`para-sim`'s parser and dispatch: one subcommand per command, each run by its family's module.

jump, carp: cli/jump.py; plan, montecarlo: cli/plan.py; reproduce: cli/reproduce.py; live,
analyze: cli/live.py; the options every command shares: cli/common.py.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from para_sim_ros.cli.common import NOTICES, Parser, say_notices, scenario_from_args
from para_sim_ros.cli.live import cmd_analyze, cmd_live
from para_sim_ros.cli.reproduce import cmd_reproduce
from para_sim_ros.errors import ConfigError, NumericalError
from para_sim_ros.physics.profiles import DEFAULT_PROFILE, PROFILES


def _cmd_jump(args: argparse.Namespace) -> int:
    """`para-sim jump` (cli/jump.py)."""
    from para_sim_ros.cli.jump import cmd_jump

    return cmd_jump(args, scenario_from_args(args))


def _cmd_carp(args: argparse.Namespace) -> int:
    """`para-sim carp` (cli/jump.py)."""
    from para_sim_ros.cli.jump import cmd_carp

    return cmd_carp(args, scenario_from_args(args))


def _cmd_montecarlo(args: argparse.Namespace) -> int:
    """`para-sim montecarlo` (cli/plan.py)."""
    from para_sim_ros.cli.plan import cmd_montecarlo

    return cmd_montecarlo(args, scenario_from_args(args))


def _cmd_plan(args: argparse.Namespace) -> int:
    """`para-sim plan` (cli/plan.py)."""
    from para_sim_ros.cli.plan import cmd_plan

    return cmd_plan(args)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = Parser(prog="para-sim", description="Airdrop stick simulator (paper Eq. 1-6).")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    jump = sub.add_parser("jump", help="simulate the configured stick offline")
    jump.add_argument("--config", help="ROS 2 parameter YAML (default: built-in Section 3 values)")
    jump.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a parameter (YAML value)")
    jump.add_argument("--json", action="store_true", help="print JSON (DESIGN §7 fields)")
    jump.add_argument("--units", choices=("si", "aviation"), default="si",
                      help="the table's lengths, speeds and masses: si (m, m/s, kg; default) or aviation (ft, kt, lb); "
                           "the JSON is SI")
    jump.add_argument("--plot", metavar="F.png", help="write velocity-time and trajectory figures")
    jump.add_argument("--plot-seconds", type=float, default=6.0, help="time span of --plot after exit, s")
    jump.set_defaults(func=_cmd_jump)
    cp = sub.add_parser("carp", help="computed air release point: where the first jumper leaves, in this wind")
    cp.add_argument("--config", help="ROS 2 parameter YAML (default: built-in Section 3 values)")
    cp.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a parameter (YAML value)")
    cp.add_argument("--dz-length", type=float, help="drop-zone length along the track, m")
    cp.add_argument("--dz-width", type=float, help="drop-zone width across the track, m")
    cp.add_argument("--json", action="store_true", help="print JSON (DESIGN §8 fields)")
    cp.add_argument("--units", choices=("si", "aviation"), default="si",
                    help="the console's lengths and speeds: si (m, m/s; default) or aviation (ft, kt); JSON, CSV: SI")
    cp.add_argument("--csv", metavar="F.csv", help="also write the landing points (id, east_m, north_m) as CSV")
    cp.add_argument("--geojson", metavar="F.geojson",
                    help="also write the drop on a map (needs drop_zone.origin): target, release, track, footprint")
    cp.add_argument("--kml", metavar="F.kml", help="the same map as KML (needs drop_zone.origin)")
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
    pl.add_argument("--speed", type=_quantity, help="deplaning velocity, m/s or with a unit: 130kt (default: config)")
    pl.add_argument("--altitude", type=_quantity,
                    help="exit height above the drop zone, m or with a unit: 1250ft (default: config)")
    pl.add_argument("--queues", type=int, default=2, help="1 or 2 exit queues (default 2)")
    pl.add_argument("--exit-width", type=float, default=2.5, help="exit width, m (default 2.5)")
    pl.add_argument("--min-interval", type=float, default=0.4, help="door's minimum interval, s (default 0.4)")
    pl.add_argument("--margin", type=float, default=1.0, help="required critical distance / Eq. 6 distance (default 1)")
    pl.add_argument("--resolution", type=float, default=0.1,
                    help="gaps are rounded up to multiples of this, s: what a jumpmaster can call (default 0.1)")
    pl.add_argument("--config", help="ROS 2 parameter YAML for the canopy (default: built-in Section 3 values)")
    pl.add_argument("--objective", choices=("critical", "clearance"), default="critical",
                    help="keep critical distances above margin × Eq. 6, or clearances above --min-clearance")
    pl.add_argument("--min-clearance", type=float, default=2.0,
                    help="with --objective clearance: nearest parts at line stretch, m (default 2)")
    pl.add_argument("--dispersion", metavar="F", help="YAML with a dispersion: block: plan to --probability")
    pl.add_argument("--probability", type=float, help="largest P(breach) per adjacent pair (with --dispersion)")
    pl.add_argument("--criterion", choices=("any_moment_separation", "critical_distance"),
                    default="any_moment_separation",
                    help="which P --probability bounds, in the pricing and in the plan's check (cluster/criteria.py; "
                         "default any_moment_separation: the closest approach; critical_distance: the paper's)")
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
    mc.add_argument("--worker-timeout", type=float, default=30.0, metavar="S",
                    help="with --scheduler: stop (keeping the finished runs, exit 3) after S s with no live worker "
                         "(default 30)")
    mc.add_argument("--batch", type=int, default=256, help="runs flown together per task (default 256)")
    mc.add_argument("--until-halfwidth", type=float, help="stop once every 95 %% interval is this narrow")
    mc.add_argument("--table", choices=("parquet", "csv"), default="parquet", help="per-run table format")
    mc.add_argument("--dz-length", type=float, help="drop-zone length along the track, m (drawn on the footprint)")
    mc.add_argument("--dz-width", type=float, help="drop-zone width across the track, m")
    mc.add_argument("--out", default="montecarlo_out", help="output directory (default: montecarlo_out)")
    mc.add_argument("--release-from", choices=("config", "carp"), default="config",
                    help="drop from the config's aircraft.release (default) or from the computed release point "
                         "(carp: the nominal stick lands centred on the target)")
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


def _quantity(text: str) -> float | str:
    """A flag's number, or its text where it carries a unit (130kt): the registry converts and checks it."""
    try:
        return float(text)
    except ValueError:
        return text


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: exit 0 on success, 2 on bad input (one line naming the field), 1 on failure."""
    try:
        return _run(argv)
    finally:
        NOTICES.clear()  # what a failed run had to say is not said by the next in this process


def _run(argv: Sequence[str] | None) -> int:
    """The command, its failures each one line with its exit status; notices said only on success."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        status = int(args.func(args))
        say_notices()  # once the command succeeded (bad input, found at any point, is one line)
        return status
    except ConfigError as exc:
        print(f"para-sim: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("para-sim: interrupted", file=sys.stderr)
        return 130
    except NumericalError as exc:  # each value in range, together not flyable (a 6.8 kg system under 2,000 m²)
        print(f"para-sim: error: these inputs cannot be flown: {exc}", file=sys.stderr)
        return 2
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
