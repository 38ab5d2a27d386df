"""`para-sim jump` and `para-sim carp`: one stick or formation flown offline, its table and figure, its release point.

The command line's parser is in cli/main.py (cli/plan.py: plan, montecarlo).
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from para_sim_ros.cli.common import json_text
from para_sim_ros.cluster.jump import jump_result
from para_sim_ros.errors import ConfigError
from para_sim_ros.physics.parameters import Scenario
from para_sim_ros.physics.units import DISPLAYS, SI, Display


def _fmt(v: Any, width: int, prec: int = 2) -> str:
    """A table cell: numbers right-aligned, None as a dash."""
    if v is None:
        return "-".rjust(width)
    if isinstance(v, bool):
        return ("yes" if v else "NO").rjust(width)
    if isinstance(v, float):
        return f"{v:{width}.{prec}f}"
    return str(v).rjust(width)


def format_jump(result: dict[str, Any], *, scenario: Scenario | None = None, display: Display = SI) -> str:
    """The readable table of `para-sim jump`: lengths, speeds and masses in `display`'s units (the JSON stays SI)."""
    from para_sim_ros.cluster.criteria import PRIMARY, headline

    m, ms, kg = (display.unit(u) for u in ("m", "m/s", "kg"))

    def cell(v: Any, si: str, width: int, prec: int) -> str:
        return _fmt(display.value(v, si) if isinstance(v, float) else v, width, prec)

    wide = max([4, *(len(j["id"]) for j in result["jumpers"])])
    # (field, header, width, decimals, SI unit or "" for none)
    cols = [("id", "id", wide, 0, ""), ("mass", kg, 6, 1, "kg"), ("exit_time", "exit s", 7, 2, ""),
            ("line_stretch_time", "t2 s", 6, 3, ""), ("line_stretch_speed", f"v2 {ms}", 7, 1, "m/s"),
            ("full_inflation_time", "tfi s", 6, 2, ""), ("full_inflation_speed", f"vfi {ms}", 8, 1, "m/s"),
            ("peak_snatch_force", "F_L kN", 7, 2, "kN"), ("peak_opening_force", "F_k kN", 7, 2, "kN"),
            ("landing_time", "land s", 7, 1, ""), ("landing_speed", f"vl {ms}", 7, 2, "m/s"),
            ("landing_x", f"x {m}", 7, 1, "m"), ("landing_y", f"y {m}", 6, 2, "m")]
    lines = [headline(result["verdict"], display=display)]
    lines += [f"  also {headline(v, display=display)}" for name, v in result["criteria"].items() if name != PRIMARY]
    if scenario is not None:
        speed, height = display.value(scenario.speed, "m/s"), display.value(scenario.altitude, "m")
        lines.append(f"aircraft {speed:.1f} {ms} at {height:.0f} {m} above the drop zone; "
                     f"{len(result['jumpers'])} systems (units: {display.name})")
    lines += ["", "  ".join(h.rjust(w) for _, h, w, _, _ in cols)]
    for j in result["jumpers"]:
        row = []
        for key, _, w, prec, si in cols:
            v = j[key]
            if si == "kN":
                row.append(_fmt(None if v is None else v / 1000.0, w, prec))
            else:
                row.append(cell(v, si, w, prec))
        lines.append("  ".join(row))
    if result["pairs"]:
        lines.append("")
        pc = [("leader", "leader", 6, 0, ""), ("follower", "follower", 8, 0, ""), ("critical_time", "t2 s", 6, 3, ""),
              ("critical_distance", f"crit {m}", 7, 2, "m"), ("safety_distance", f"Eq.6 {m}", 7, 2, "m"),
              ("safe", "safe", 5, 0, ""), ("deployed_min_distance", f"dep {m}", 7, 2, "m"),
              ("min_distance", f"min {m}", 7, 2, "m"), ("min_distance_time", "at s", 6, 2, ""),
              ("critical_clearance", f"t2clr {m}", 8, 2, "m"), ("clearance", f"clear {m}", 7, 2, "m"),
              ("clearance_time", "at s", 6, 2, "")]
        lines.append(f"adjacent pairs: crit {m} = critical_distance at t2, safe by it; dep {m} = deployed_separation "
                     f"(closest from t2 on); min {m} = any_moment_separation; clear {m} = near_contact (parts)")
        lines.append("  ".join(h.rjust(w) for _, h, w, _, _ in pc))
        for p in result["pairs"]:
            lines.append("  ".join(cell(p[k], si, w, prec) for k, _, w, prec, si in pc))
    if result.get("formation"):
        lines += ["", f"formation (offset along, across, up {m}; green light s):"]
        for a in result["formation"]["aircraft"]:
            o = [display.value(float(x), "m") for x in a["offset"]]
            lines.append(f"  {a['id']:>4}  {o[0]:8.1f} {o[1]:7.1f} {o[2]:6.1f}  {a['green_light']:6.2f} s  "
                         f"{a['systems']} systems")
        lines += ["", "across sticks, per pair of aircraft (closest pair, phases then, Eq. 6 breaches):"]
        for r in result["formation"]["aircraft_pairs"]:
            c = r["closest"]
            near = ("not followed pair by pair (too many cross pairs): breaches from the all-pair search"
                    if not r["followed"] else "never both in the air" if c is None else
                    f"{c['leader']}-{c['follower']} {display.value(c['distance'], 'm'):.2f} {m} at {c['time']:.2f} s "
                    f"({c['leader_phase']}/{c['follower_phase']}), "
                    f"Eq. 6 {display.value(c['safety_distance'], 'm'):.2f} {m}")
            lines.append(f"  {r['aircraft'][0]}-{r['aircraft'][1]}: {near}; {r['breaching_pairs']} pair(s) breach")
    if result.get("breaches"):
        lines += ["", "closer than Eq. 6 at any moment, exit included (all pairs; any_moment_separation):"]
        for b in result["breaches"]:
            lines.append(f"  {b['leader']}-{b['follower']}: {b['start']:.3f}-{b['end']:.3f} s, "
                         f"closest {display.value(b['min_distance'], 'm'):.2f} {m} < "
                         f"{display.value(b['threshold'], 'm'):.2f} {m}")
    return "\n".join(lines)


def worst_cross_pairs(result: dict[str, Any], *, count: int = 5) -> tuple[list[tuple[str, str]], float]:
    """The closest cross pairs of a formation's jump (one per pair of aircraft, nearest first) and the worst time."""
    rows = sorted((r["closest"] for r in result["formation"]["aircraft_pairs"] if r["closest"]),
                  key=lambda c: c["distance"])
    at = rows[0]["time"] if rows else 0.0
    return [(c["leader"], c["follower"]) for c in rows[:count]], at


def cmd_jump(args: argparse.Namespace, scenario: Scenario) -> int:
    """`para-sim jump`: one stick (or formation) offline; table, JSON and figure.

    scenario: --config with its --set overrides (cli.common.scenario_from_args).
    """
    from para_sim_ros.fileio import check_writable_file

    if not 0.0 < args.plot_seconds <= 3600.0:  # also refuses nan
        raise ConfigError("--plot-seconds", f"expected a time in (0, 3600] s, got {args.plot_seconds}")
    if args.plot:
        check_writable_file(args.plot, field="--plot")
    result, run = jump_result(scenario, trajectory=bool(args.plot))
    if args.plot and scenario.formation:
        from para_sim_ros.cluster.pairs import separations
        from para_sim_ros.plots import formation_figure

        worst, at = worst_cross_pairs(result)
        index = {s.id: k for k, s in enumerate(run.systems)}
        pairs = np.array([(index[a], index[b]) for a, b in worst], dtype=np.int64).reshape(-1, 2)
        formation_figure(run, worst, separations(run, pairs), args.plot, at=at,
                         title=f"para-sim jump: {len(scenario.formation)} aircraft, {len(run.systems)} jumpers")
    elif args.plot:
        from para_sim_ros.plots import velocity_and_trajectory

        curves = [(f"{s.id} {s.mass:g} kg", run, k) for k, s in enumerate(run.systems)]
        velocity_and_trajectory(curves, args.plot, title="para-sim jump", t_end=args.plot_seconds)
    print(json_text(result) if args.json else format_jump(result, scenario=scenario, display=DISPLAYS[args.units]))
    return 0


def cmd_carp(args: argparse.Namespace, scenario: Scenario) -> int:
    """`para-sim carp`: the release point, forward throw, drift, footprint and green light (per aircraft too)."""
    from para_sim_ros.cluster.carp import compute_carp
    from para_sim_ros.fileio import atomic_write_text, check_writable_file

    for flag, path in (("--csv", args.csv), ("--geojson", args.geojson), ("--kml", args.kml)):
        if path:
            check_writable_file(path, field=flag)
    if (args.geojson or args.kml) and not scenario.values.get("drop_zone.origin"):
        raise ConfigError("drop_zone.origin", "--geojson and --kml lay the drop on a map: give the target's "
                                              "[latitude, longitude] (WGS-84), as --set drop_zone.origin='[35.2, -79]'")
    c = compute_carp(scenario, dz_length=args.dz_length, dz_width=args.dz_width)
    if args.csv:
        atomic_write_text(args.csv, c.csv_text())
    if args.geojson or args.kml:
        from para_sim_ros.mapping import carp_features, geojson_text, kml_text

        features = carp_features(c, scenario, dz_length=args.dz_length, dz_width=args.dz_width)
        if args.geojson:
            atomic_write_text(args.geojson, geojson_text(features))
        if args.kml:
            atomic_write_text(args.kml, kml_text(features, title="para-sim carp"))
    if args.json:
        print(json_text(c.as_dict()))
        return 0
    d = DISPLAYS[args.units]
    m, ms = d.unit("m"), d.unit("m/s")

    def ln(x: float) -> float:
        return float(d.value(x, "m") or 0.0)

    print(f"release (first exit) at E {ln(c.release[0]):.1f} {m}, N {ln(c.release[1]):.1f} {m} from the target")
    print(f"forward throw {ln(c.forward_throw):.1f} {m} along the track; wind drift E {ln(c.drift[0]):.1f} {m}, "
          f"N {ln(c.drift[1]):.1f} {m}; mean time aloft {c.time_aloft:.1f} s; ground speed "
          f"{float(d.value(c.ground_speed, 'm/s') or 0.0):.1f} {ms}")
    print(f"footprint {ln(c.length):.1f} {m} along the track × {ln(c.width):.1f} {m} across, centred on the target")
    if c.aircraft:  # a formation's: a line per aircraft (its own below), each stick's landings with --csv / --json
        print(f"  {len(c.landings)} landing points, by aircraft then exit: --csv F.csv or --json")
    else:
        for jid, e, n in c.landings:
            print(f"  {jid}: E {ln(e):8.1f} {m}  N {ln(n):8.1f} {m}")
    if c.green_light is not None:
        print(f"green light: {c.green_light[0]:+.2f} s to {c.green_light[1]:+.2f} s around the release time")
    for a in c.aircraft:
        f = a["footprint"]
        e, n = ln(a["release"][0]), ln(a["release"][1])
        print(f"  aircraft {a['id']}: first exit at E {e:.1f} {m}, N {n:.1f} {m}, "
              f"{a['green_light']:+.2f} s after the formation's first exit; its stick lands "
              f"{ln(f['length']):.0f} {m} × {ln(f['width']):.0f} {m} around E {ln(f['center'][0]):.1f}, "
              f"N {ln(f['center'][1]):.1f} {m}")
    if c.aircraft:
        delays = ", ".join(f"{a['own_point_delay']:.3f}" for a in c.aircraft)
        miss = max(a["own_point_miss"] for a in c.aircraft)
        print(f"each stick on its own point (the target moved across by its aircraft's offset): "
              f"--set formation.delays='[{delays}]' (within {ln(miss):.1f} {m} across its ground track)")
    if c.jumpers_per_pass is not None:
        print(f"jumpers per pass (TC 3-21.220 rule): {c.jumpers_per_pass}")
    if c.note:
        print(f"note: {c.note}")
    return 0
