"""`para-sim`: the offline command line (jump, reproduce, plan, live, analyze)."""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

from para_sim_ros.physics.parameters import ConfigError, Scenario, check_value, parse_override

JUMPER_FIELDS = ("exit_time", "line_stretch_time", "line_stretch_speed", "full_inflation_time",
                 "full_inflation_speed", "peak_snatch_force", "peak_opening_force", "landing_time",
                 "landing_speed", "landing_x", "landing_y")


class UsageError(ConfigError):
    """Bad command-line usage (reported like any bad input: one line, exit 2)."""


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error as one line and exit status 2."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(self.prog, message)


def _clean(value: Any) -> Any:
    """JSON-safe value: NaN and inf become null, numpy scalars plain floats."""
    if isinstance(value, float) or hasattr(value, "dtype"):
        f = float(value)
        return f if math.isfinite(f) else None
    return value


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """Load --config and apply every --set override (names as in DESIGN §5)."""
    overrides = {}
    for text in args.set or []:
        key, value = parse_override(text)
        check_value(key, value)
        overrides[key] = value
    return Scenario.load(args.config, overrides)


def jump_result(scenario: Scenario) -> tuple[dict[str, Any], Any]:
    """Simulate the scenario's stick; the DESIGN §7 JSON object and the Run."""
    from para_sim_ros.cluster.pairs import pair_reports
    from para_sim_ros.cluster.schedule import build_stick
    from para_sim_ros.physics.run import simulate

    run = simulate(build_stick(scenario), dt=scenario.dt, dt_descent=scenario.dt_descent)
    s = run.summary
    jumpers = [
        {"id": sys_.id, "mass": sys_.mass, **{f: _clean(getattr(s, f)[k]) for f in JUMPER_FIELDS}}
        for k, sys_ in enumerate(run.systems)
    ]
    pairs = [{k: _clean(v) for k, v in p.as_dict().items()} for p in pair_reports(run)]
    return {"jumpers": jumpers, "pairs": pairs}, run


def _fmt(v: Any, width: int, prec: int = 2) -> str:
    """A table cell: numbers right-aligned, None as a dash."""
    if v is None:
        return "-".rjust(width)
    if isinstance(v, bool):
        return ("yes" if v else "NO").rjust(width)
    if isinstance(v, float):
        return f"{v:{width}.{prec}f}"
    return str(v).rjust(width)


def format_jump(result: dict[str, Any]) -> str:
    """The readable table of `para-sim jump`."""
    cols = [("id", "id", 4, 0), ("mass", "kg", 6, 1), ("exit_time", "exit s", 7, 2),
            ("line_stretch_time", "t2 s", 6, 3), ("line_stretch_speed", "v2 m/s", 7, 1),
            ("full_inflation_time", "tfi s", 6, 2), ("full_inflation_speed", "vfi m/s", 8, 1),
            ("peak_snatch_force", "F_L kN", 7, 2), ("peak_opening_force", "F_k kN", 7, 2),
            ("landing_time", "land s", 7, 1), ("landing_speed", "vl m/s", 7, 2),
            ("landing_x", "x m", 7, 1), ("landing_y", "y m", 6, 2)]
    lines = ["  ".join(h.rjust(w) for _, h, w, _ in cols)]
    for j in result["jumpers"]:
        row = []
        for key, _, w, prec in cols:
            v = j[key]
            if key.startswith("peak_") and v is not None:
                v = v / 1000.0
            row.append(_fmt(v, w, prec))
        lines.append("  ".join(row))
    if result["pairs"]:
        lines.append("")
        pc = [("leader", "leader", 6, 0), ("follower", "follower", 8, 0), ("critical_time", "t2 s", 6, 3),
              ("critical_distance", "crit m", 7, 2), ("safety_distance", "Eq.6 m", 7, 2), ("safe", "safe", 5, 0),
              ("min_distance", "min m", 7, 2), ("min_distance_time", "at s", 6, 2)]
        lines.append("  ".join(h.rjust(w) for _, h, w, _ in pc))
        for p in result["pairs"]:
            lines.append("  ".join(_fmt(p[k], w, prec) for k, _, w, prec in pc))
    return "\n".join(lines)


def cmd_jump(args: argparse.Namespace) -> int:
    """`para-sim jump`: one stick offline; table, JSON and figure."""
    from para_sim_ros.fileio import check_writable_file

    scenario = scenario_from_args(args)
    if args.plot:
        check_writable_file(args.plot, field="--plot")
    result, run = jump_result(scenario)
    if args.plot:
        from para_sim_ros.plots import velocity_and_trajectory

        curves = [(f"{s.id} {s.mass:g} kg", run, k) for k, s in enumerate(run.systems)]
        velocity_and_trajectory(curves, args.plot, title="para-sim jump", t_end=args.plot_seconds)
    print(json.dumps(result, indent=2) if args.json else format_jump(result))
    return 0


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
    jump.set_defaults(func=cmd_jump)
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
    except BrokenPipeError:
        return 0


def entry() -> None:
    """Console-script wrapper."""
    sys.exit(main())


if __name__ == "__main__":
    entry()
