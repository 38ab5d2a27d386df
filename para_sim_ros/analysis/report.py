"""`para-sim analyze`: pair report, warnings comparison, figures and a trajectory CSV of a recording."""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any

import numpy as np

from para_sim_ros.analysis.playback import Playback, tick_breaches
from para_sim_ros.cluster import criteria
from para_sim_ros.cluster.pairs import pair_reports, separations
from para_sim_ros.fileio import atomic_write_text
from para_sim_ros.physics.dynamics import PHASE_LABELS, Phase
from para_sim_ros.physics.engine import finite_or_none

#: Adjacent pairs drawn in separation.png (and jumpers named in a legend) at most.
MOST_PLOTTED = 12
JUMPER_FIELDS = ("exit_time", "line_stretch_time", "full_inflation_time", "landing_time", "landing_speed",
                 "landing_x", "landing_y")


def summarize(pb: Playback) -> dict[str, Any]:
    """Jumpers, adjacent pairs (critical and minimum distances vs Eq. 6), warnings vs offline breaches."""
    run, s = pb.run, pb.run.summary
    jumpers = [{"id": sys_.id, "mass": sys_.mass, "phases": pb.phases.get(sys_.id, []), **s.row(k, JUMPER_FIELDS)}
               for k, sys_ in enumerate(run.systems)]
    pairs = criteria.with_criteria([p.as_dict() for p in pair_reports(run)])
    offline = tick_breaches(pb)
    monitor = {k: sorted(v) for k, v in pb.warnings.items()}
    compare = []
    for key in sorted(set(offline) | set(monitor)):
        a, b = set(offline.get(key, [])), set(monitor.get(key, []))
        compare.append({"leader": key[0], "follower": key[1], "offline_ticks": len(a), "monitor_ticks": len(b),
                        "first": finite_or_none(min(a | b)), "last": finite_or_none(max(a | b)), "agree": a == b,
                        "only_offline": len(a - b), "only_monitor": len(b - a)})
    return {"verdict": criteria.verdict(pairs), "criteria": criteria.verdicts(pairs),
            "parts": "recorded" if pb.parts_recorded else "drawn at their largest",
            "jumpers": jumpers, "pairs": pairs, "warnings": compare,
            "breaching_pairs_offline": [list(k) for k in sorted(offline)],
            "breaching_pairs_monitor": [list(k) for k in sorted(monitor)],
            "topics": dict(sorted(pb.counts.items())), "ticks": int(pb.ticks.size)}


#: Seconds of the separation plot after the last critical instant: the pairs' closest approaches come
#: within a few seconds of their line stretches; beyond, the stick only descends apart.
AFTER_LAST_CRITICAL = 4.0


def separation_window(run: Any, reports: list[Any], *, end: float) -> tuple[float, float]:
    """The separation plot's time axis, s: from the first exit to a few seconds after the last critical instant.

    Never beyond `end` (the side view's window), never before the last exit plus two seconds.
    """
    first = float(min(s.exit_time for s in run.systems))
    last_exit = float(max(s.exit_time for s in run.systems))
    crit = [r.critical_time for r in reports if np.isfinite(r.critical_time)]
    t1 = max(max(crit, default=last_exit) + AFTER_LAST_CRITICAL, last_exit + 2.0)
    return first, min(t1, end)


def trajectory_csv(pb: Playback) -> str:
    """id, t, x, y, z, vx, vz, speed, phase for every jumper at every recorded tick."""
    tr = pb.run.path()
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["id", "t_s", "x_m", "y_m", "z_m", "vx_mps", "vz_mps", "speed_mps", "phase"])
    for k, sys_ in enumerate(pb.run.systems):
        for i, t in enumerate(tr.t):
            w.writerow([sys_.id, f"{t:.6f}", f"{tr.x[i, k]:.6f}", f"{tr.y[i, k]:.6f}", f"{tr.z[i, k]:.6f}",
                        f"{tr.vx[i, k]:.6f}", f"{tr.vz[i, k]:.6f}", f"{tr.speed[i, k]:.6f}",
                        PHASE_LABELS[tr.phase[i, k]]])
    return buf.getvalue()


def draw(pb: Playback, out: Path, *, window: float = 12.0) -> list[str]:
    """Side view x-z, separation vs time per adjacent pair with its threshold, plan view x-y."""
    import matplotlib.pyplot as plt

    from para_sim_ros.plots import save

    run, tr = pb.run, pb.run.path()
    end = float(max(s.exit_time for s in run.systems)) + window
    keep = tr.t <= end
    names = []
    reports = list(pair_reports(run))  # adjacent pairs
    failing = [r for r in reports if criteria.judge(r.as_dict(), criteria.CRITICAL_DISTANCE)]
    below = {(r.leader, r.follower) for r in failing}
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for k, s in enumerate(run.systems):
        air = keep & (tr.phase[:, k] != Phase.ABOARD)
        ax.plot(tr.x[air, k], tr.z[air, k], label=f"{s.id} {s.mass:g} kg")
        t2 = run.summary.line_stretch_time[k]
        if np.isfinite(t2):
            p = tr.position_at(k, t2)
            ax.plot(p[0], p[2], "k|", ms=10)
    index = {s.id: k for k, s in enumerate(run.systems)}
    for n, r in enumerate(failing):  # the paper's criterion failed: where the follower stretched its lines
        p = tr.position_at(index[r.follower], r.critical_time)
        ax.plot(p[0], p[2], "x", color="red", ms=10, mew=2.5,
                label="critical distance below Eq. 6" if n == 0 else None)
        ax.annotate(f"{r.leader}-{r.follower} {r.critical_distance:.1f} m", (p[0], p[2]), fontsize=7, color="red",
                    xytext=(4, -10), textcoords="offset points")
    ax.set(xlabel="x along track (m)", ylabel="height above drop zone z (m)",
           title=f"Side view, first {window:g} s after the last exit (|: line stretch; x: a pair below Eq. 6 there)")
    ax.grid(alpha=0.3)
    if len(run.systems) <= MOST_PLOTTED:
        ax.legend(fontsize=7, ncol=2)
    names.append(save(fig, out / "side_view.png").name)

    if len(reports) > MOST_PLOTTED:  # a large stick: its closest pairs at line stretch, not a thousand lines
        reports = sorted(reports, key=lambda r: r.critical_distance if np.isfinite(r.critical_distance)
                         else np.inf)[:MOST_PLOTTED]
    if reports:
        pairs = [(index[r.leader], index[r.follower]) for r in reports]
        sep = separations(run, np.array(pairs))
        t0, t1 = separation_window(run, reports, end=end)
        shown = (tr.t >= t0) & (tr.t <= t1)
        fig, ax = plt.subplots(figsize=(9, 4.5))
        for col, ((a, b), rep) in enumerate(zip(pairs, reports, strict=True)):
            line, = ax.plot(tr.t[shown], sep[shown, col], label=f"{run.systems[a].id}-{run.systems[b].id}")
            if np.isfinite(rep.critical_time):
                bad = (rep.leader, rep.follower) in below
                ax.plot(rep.critical_time, rep.critical_distance, "o", ms=7, color="red" if bad else line.get_color(),
                        mfc="red" if bad else "none", mew=1.5)
        for thr in sorted({round(r.safety_distance, 2) for r in reports}):  # one line for pairs that share it
            ax.axhline(thr, color="black", ls="--", lw=1.0)
            ax.annotate(f"Eq. 6 S = {thr:.2f} m", (t0, thr), fontsize=7, xytext=(2, 2), textcoords="offset points")
        top = 2.5 * max(r.safety_distance for r in reports)
        ax.set_xlim(t0, t1)
        ax.set_ylim(0.0, top)
        more = "" if len(reports) == len(run.systems) - 1 else f" (the {len(reports)} closest at line stretch)"
        ax.set(xlabel="sim time t (s)", ylabel="separation (m)",
               title=f"Adjacent-pair separation{more}; dots: critical distance at line stretch (red: below Eq. 6)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=3)
        names.append(save(fig, out / "separation.png").name)

    fig, ax = plt.subplots(figsize=(9, 4.5))
    for k, s in enumerate(run.systems):
        air = tr.phase[:, k] != Phase.ABOARD
        if not air.any():  # never left the aircraft in this recording
            continue
        line, = ax.plot(tr.x[air, k], tr.y[air, k], "-", lw=3, alpha=0.5, label=s.id)
        ax.plot(tr.x[air, k][0], tr.y[air, k][0], "o", color=line.get_color())
        ax.plot(run.summary.landing_x[k], run.summary.landing_y[k], "X", ms=10, color=line.get_color())
    ax.set(xlabel="x along track (m)", ylabel="y left of track (m)",
           title="Plan view: exit points (o), ground tracks and landing points (X)")
    ax.set_ylim(-3.0 * max(1.0, np.nanmax(np.abs(tr.y))), 3.0 * max(1.0, np.nanmax(np.abs(tr.y))))
    ax.grid(alpha=0.3)
    if len(run.systems) <= MOST_PLOTTED:
        ax.legend(fontsize=7, ncol=3)
    names.append(save(fig, out / "plan_view.png").name)
    return names


def markdown(result: dict[str, Any], source: str, figs: list[str]) -> str:
    """analysis.md: pairs against Eq. 6 and the monitor's warnings against the offline breaches."""
    lines = [f"# Analysis of {source}{' (PARTIAL)' if result.get('partial') else ''}", "",
             *([f"**PARTIAL: {result['partial']}.** What follows covers only the part recorded.", ""]
               if result.get("partial") else []),
             f"**{criteria.headline(result['verdict'])}**", "",
             *criteria.table(result["criteria"]), "",
             f"{result['ticks']} recorded ticks; topics: "
             + ", ".join(f"`{t}` {n}" for t, n in result["topics"].items()), "",
             "## Adjacent pairs", "",
             "| leader | follower | critical t s | critical m | Eq. 6 m | safe (critical) | from t2 m | min m | at s "
             "| clearance m |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    def num(value: float | None, digits: int) -> str:
        """A number, or '-' where the recording has none (a follower that never left, a pair never airborne)."""
        return "-" if value is None else f"{value:.{digits}f}"

    for p in result["pairs"]:
        fails = p["fails"]["critical_distance"]
        safe = "-" if fails is None else "**no**" if fails else "yes"
        lines.append(f"| {p['leader']} | {p['follower']} | {num(p['critical_time'], 3)} | "
                     f"{num(p['critical_distance'], 2)} | {num(p['safety_distance'], 2)} | {safe} | "
                     f"{num(p['deployed_min_distance'], 2)} | {num(p['min_distance'], 2)} | "
                     f"{num(p['min_distance_time'], 2)} | {num(p.get('clearance'), 2)} |")
    drawn = ("as the simulator had them (`airdrop/deployment`: the trailing length and the canopy radius)"
             if result["parts"] == "recorded" else "at their largest (a recording without `airdrop/deployment`: "
             "the deploying segment at its full length, the fill from the line-stretch event)")
    lines += ["", "critical m: the critical distance at the follower's line stretch (`critical_distance`); from t2 m: "
              "the closest from then on (`deployed_separation`); min m: the closest at any moment, exit included "
              "(`any_moment_separation`); clearance m: the nearest parts (jumper, lines, canopy disc) over the "
              f"recording (`near_contact`), the parts {drawn}.", "",
              "## Monitor warnings vs offline breaches (all pairs, any moment: `any_moment_separation`)", "",
              "| pair | offline ticks | monitor ticks | first s | last s | agree |", "|---|---|---|---|---|---|"]
    for w in result["warnings"]:
        lines.append(f"| {w['leader']}-{w['follower']} | {w['offline_ticks']} | {w['monitor_ticks']} | "
                     f"{w['first']:.2f} | {w['last']:.2f} | {'yes' if w['agree'] else '**no**'} |")
    if not result["warnings"]:
        lines.append("| (none) | 0 | 0 | - | - | yes |")
    lines += [""] + [f"![{f}]({f})" for f in figs]
    return "\n".join(lines) + "\n"


def partial(pb: Playback, recovery: Any = None) -> str | None:
    """Why the analysis covers only part of the drop (None: all of it): a recovered file, systems never landed.

    recovery: recording.reader.Recovery of a `--recover` read (None: read whole).
    """
    why = []
    if recovery is not None and recovery.stopped_at is not None:
        why.append(f"recovered from a damaged recording: {recovery.describe()}")
    aloft = int(np.sum(~np.isfinite(pb.run.summary.landing_time)))
    if aloft:
        why.append(f"{aloft} of {len(pb.run.systems)} systems never landed in it (the recording ends at "
                   f"t = {float(pb.ticks[-1]):.2f} s)")
    return "; ".join(why) or None


def write(pb: Playback, out: Path, source: str, *, figures: bool = True, recovery: Any = None) -> dict[str, Any]:
    """Write the figures (unless not `figures`), trajectories.csv, analysis.md and analysis.json; return the summary.

    A partial recording (``partial``) says so first, in analysis.md's first line and as `partial` in the JSON.
    """
    import json

    result = {"partial": partial(pb, recovery), **summarize(pb)}
    if recovery is not None:
        result["recovery"] = {"messages": recovery.messages, "stopped_at": recovery.stopped_at,
                              "file_size": recovery.file_size, "reason": recovery.reason}
    figs = draw(pb, out) if figures else []
    atomic_write_text(out / "trajectories.csv", trajectory_csv(pb))
    atomic_write_text(out / "analysis.md", markdown(result, source, figs))
    atomic_write_text(out / "analysis.json", json.dumps(result, indent=2) + "\n")
    return result
