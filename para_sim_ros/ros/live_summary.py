"""What `para-sim live` reports: per-pair warning logs, the run's result, summary.md, the pairs table, the console.

Plain text from a LiveResult (no DDS): `live` fills the result as the run goes
(ros/live.py) and writes these at its end; tests build results directly.
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypedDict

from para_sim_ros.cluster import criteria

#: Whether the vendored tf2_msgs (TFMessage) is installed: a pip-only install (no `make`) has none.
TF_AVAILABLE = importlib.util.find_spec("tf2_msgs") is not None
#: What the summary and the console say once when it is not.
TF_MISSING = ("No `/tf` or `/tf_static` was published or recorded: tf2_msgs is not installed (a pip-only install). "
              "`make venv .venv/.tf2_msgs` builds it into the venv from interfaces/tf2_msgs.")

#: Warning lines `live` prints per wall second at most (a 1,000-jumper stick makes hundreds).
CONSOLE_LINES = 40
#: Pairs summary.md lists (the closest); with more, all go to PAIRS_TABLE beside it.
PAGE_PAIRS = 40
PAIRS_TABLE = "warned_pairs.csv"

class Coverage(TypedDict, total=False):
    """The monitor's coverage at exit (its status file); empty if it did not report one."""

    evaluated: int
    missed: int
    late: int
    spans: list[str]  # missed ticks as 't0-t1' sim s, and how many were never received


class Offline(TypedDict, total=False):
    """The recording recomputed offline: whether the monitor agrees, or why it could not be checked."""

    agree: bool
    error: str
    seconds: float
    pairs_offline: list[list[str]]
    pairs_monitor: list[list[str]]
    disagreeing: list[str]


@dataclass
class PairLog:
    """What the monitor said about one pair: first and last WARN stamp, closest separation."""

    first: float
    last: float
    closest: float
    threshold: float
    warnings: int = 0
    open: bool = True
    deployed: int = 0  # of the warnings, those with both systems' lines out (criteria.DEPLOYED_SEPARATION)
    closest_deployed: float = float("inf")


@dataclass
class LiveResult:
    """Where the run went and what each process reported."""

    recording: Path
    summary: Path
    pairs: dict[tuple[str, str], PairLog] = field(default_factory=dict)
    published: dict[str, int] = field(default_factory=dict)
    recorded: dict[str, int] = field(default_factory=dict)
    codes: dict[str, int] = field(default_factory=dict)
    coverage: Coverage = field(default_factory=Coverage)  # the monitor's: evaluated, missed, late, spans
    offline: Offline = field(default_factory=Offline)  # the recording recomputed: agree, pairs
    critical: dict[tuple[str, str], dict[str, float]] = field(default_factory=dict)  # heard live: unsafe = its ERROR
    contacts: dict[tuple[str, str], float] = field(default_factory=dict)  # closest parts at or below the threshold
    judged: dict[str, Any] = field(default_factory=dict)  # the monitor's verdict, criteria and pairs at exit
    died: dict[str, int] = field(default_factory=dict)  # nodes that exited before the drop ended: their status
    recorder_error: str = ""  # why the file system refused the recorder's writes, if it did
    interrupted: bool = False
    simulator_finished: bool = True  # it reported its counts at exit (the ticks it announced are known)

    @property
    def safe_to_report(self) -> bool:
        """Whether the run may be reported as checked: every tick evaluated, the monitor agreeing offline.

        Without the simulator's counts the ticks it announced are unknown, so none can be shown missed.
        """
        return (not self.interrupted and not self.died and self.simulator_finished and self.coverage.get("missed") == 0
                and bool(self.offline.get("agree")))


def summary_markdown(result: LiveResult, config: Path) -> str:
    """summary.md: per-pair warnings and the published-vs-recorded message counts."""
    lines = [f"# Live airdrop: {config.name}", ""]
    if result.judged.get("verdict"):
        ordered = {name: result.judged["criteria"][name] for name in criteria.CRITERIA
                   if name in result.judged.get("criteria", {})}
        lines += [f"**{criteria.headline(result.judged['verdict'])}** (the monitor, live)", "",
                  *criteria.table(ordered), ""]
    else:
        lines += ["**NOT JUDGED**: the monitor reported no verdict (it did not exit cleanly).", ""]
    lines += [f"Recording: `{result.recording.name}`", "", "## Warnings by kind", "", *kinds_table(result), ""]
    if result.critical:
        lines += ["## Critical distance at the follower's line stretch (`critical_distance`, live)", "",
                  "| pair | t2 s | critical m | Eq. 6 m | verdict |", "|---|---|---|---|---|"]
        for (a, b), c in sorted(result.critical.items(), key=lambda kv: kv[1]["time"]):
            ok = "**unsafe**" if c["unsafe"] else "safe"
            lines.append(f"| {a}-{b} | {c['time']:.3f} | {c['distance']:.2f} | {c['threshold']:.2f} | {ok} |")
        lines.append("")
    lines += ["## Inside Eq. 6 at any moment (monitor, every pair, every tick: `any_moment_separation`)", ""]
    if result.pairs:
        worst = sorted(result.pairs.items(), key=lambda kv: (kv[1].closest, kv[0]))[:PAGE_PAIRS]
        if len(result.pairs) > len(worst):
            lines += [f"{len(result.pairs):,} pairs came within their Eq. 6 distance; the {len(worst)} closest "
                      f"are below, every one in [`{PAIRS_TABLE}`]({PAIRS_TABLE}).", ""]
        lines += ["| pair | first s | last s | closest m | threshold m | warnings | of them with lines out |",
                  "|---|---|---|---|---|---|---|"]
        for (a, b), p in worst:
            lines.append(f"| {a}-{b} | {p.first:.3f} | {p.last:.3f} | {p.closest:.2f} | {p.threshold:.2f} "
                         f"| {p.warnings} | {p.deployed} |")
    elif result.safe_to_report:
        lines.append("No pair came within its Eq. 6 safety distance.")
    else:
        lines.append("The monitor warned of no pair, but this is **not an all-clear**: see below.")
    lines += ["", "## Coverage and cross-check", ""]
    cov, off = result.coverage, result.offline
    for name, code in result.died.items():
        if name == "recorder" and result.recorder_error:
            lines.append(f"- **The recorder could not write the bag** ({result.recorder_error}): the recording "
                         "stopped there and is read up to its last complete chunk.")
            continue
        lines.append(f"- **The {name} died mid-drop** (exit status {code}): the drop was stopped there"
                     + ("; the recording is read up to its last complete chunk" if name == "recorder" else
                        "; the ticks it had not evaluated are not checked, and its verdict is missing"
                        if name == "monitor" else "") + ".")
    if result.interrupted:
        lines.append("- **Interrupted** before every system had landed: the rest of the drop was not evaluated.")
    if not result.simulator_finished:
        lines.append("- The simulator reported no counts (it did not exit cleanly): the ticks it sent are unknown.")
    if not cov:
        lines.append("- The monitor reported no coverage (it did not exit cleanly): its warnings cannot be trusted.")
    else:
        lines.append(f"- Ticks evaluated by the monitor: {cov['evaluated']}; **not evaluated: {cov['missed']}**"
                     + (f" (sim s {', '.join(cov['spans'])})" if cov["spans"] else "")
                     + f"; evaluated late: {cov['late']}.")
    if "error" in off:
        lines.append(f"- Offline recomputation failed: {off['error']}")
    elif off:
        names = off.get("disagreeing", [])
        more = f" and {len(names) - PAGE_PAIRS} more" if len(names) > PAGE_PAIRS else ""
        shown = ", ".join(names[:PAGE_PAIRS]) + more
        verdict = "agree tick by tick" if off["agree"] else f"**DISAGREE** ({shown})"
        lines.append(f"- Offline recomputation of the recording: the monitor's warnings {verdict} "
                     f"({len(off['pairs_monitor'])} vs {len(off['pairs_offline'])} breaching pairs).")
    lines += ["", "## Messages", "", "| topic | published | recorded |", "|---|---|---|"]
    for topic in sorted(set(result.published) | set(result.recorded)):
        lines.append(f"| `{topic}` | {result.published.get(topic, '-')} | {result.recorded.get(topic, '-')} |")
    if not TF_AVAILABLE:
        lines += ["", TF_MISSING]
    lines += ["", "Exit codes: " + ", ".join(f"{k} {v}" for k, v in result.codes.items())]
    return "\n".join(lines) + "\n"


def kinds_table(result: LiveResult) -> list[str]:
    """The monitor's warnings counted apart by kind: one row per criterion (pairs, and ticks where per tick)."""
    unsafe = sum(1 for c in result.critical.values() if c["unsafe"])
    deployed = [p for p in result.pairs.values() if p.deployed]
    judged = result.judged.get("criteria", {})

    def failing(name: str) -> str:
        v = judged.get(name)
        return "-" if v is None else f"{v['failing']} of {v['pairs']}"

    return ["| kind (criterion) | level | adjacent pairs failing (the monitor's ledger) | live warnings |",
            "|---|---|---|---|",
            f"| critical distance at line stretch (`{criteria.CRITICAL_DISTANCE}`) | ERROR | "
            f"{failing(criteria.CRITICAL_DISTANCE)} | {unsafe} of {len(result.critical)} pairs judged live |",
            f"| inside Eq. 6 with both lines out (`{criteria.DEPLOYED_SEPARATION}`) | WARN | "
            f"{failing(criteria.DEPLOYED_SEPARATION)} | {sum(p.deployed for p in deployed)} ticks, {len(deployed)} "
            "pairs (the line-stretch instant itself is in the row above) |",
            f"| inside Eq. 6 at any moment, exit included (`{criteria.ANY_MOMENT}`) | WARN | "
            f"{failing(criteria.ANY_MOMENT)} | {sum(p.warnings for p in result.pairs.values())} ticks, "
            f"{len(result.pairs)} pairs (every pair, not only adjacent) |",
            f"| parts in near contact (`{criteria.NEAR_CONTACT}`) | WARN | {failing(criteria.NEAR_CONTACT)} | "
            f"{len(result.contacts)} pairs |"]


def pairs_csv(result: LiveResult) -> str:
    """Every pair the monitor warned of, one CSV row each (closest first): what summary.md leaves out."""
    rows = ["leader,follower,first_s,last_s,closest_m,threshold_m,warnings"]
    for (a, b), p in sorted(result.pairs.items(), key=lambda kv: (kv[1].closest, kv[0])):
        rows.append(f"{a},{b},{p.first:.6f},{p.last:.6f},{p.closest:.4f},{p.threshold:.4f},{p.warnings}")
    return "\n".join(rows) + "\n"


def print_summary(result: LiveResult) -> None:
    """The per-pair summary at the end of a live run (an all-clear only for a fully checked run)."""
    if result.judged.get("verdict"):
        print(criteria.headline(result.judged["verdict"]))
    if not TF_AVAILABLE:
        print(TF_MISSING)
    if not result.pairs and result.safe_to_report:
        print("no pair came within its Eq. 6 safety distance")
    cov, off = result.coverage, result.offline
    if cov.get("missed"):
        print(f"NOT CHECKED: the monitor did not evaluate {cov['missed']} tick(s) "
              f"({', '.join(cov['spans']) or '-'} s): no all-clear for them")
    elif not cov:
        print("NOT CHECKED: the monitor reported no coverage")
    if not result.simulator_finished:
        print("NOT CHECKED: the simulator reported no counts (the ticks it sent are unknown)")
    if off and not off.get("agree"):
        print("NOT CHECKED: the monitor's warnings disagree with the offline recomputation of the recording "
              f"({off.get('error') or ', '.join(off.get('disagreeing', []))})")
    if cov.get("late"):
        print(f"note: the monitor evaluated {cov['late']} tick(s) late "
              "(more than monitor.stale_after_s of wall time after they were sent)")
    if result.interrupted:
        print("interrupted: the drop was not flown to the end")
    for name, code in result.died.items():
        what = (f"could not write the bag ({result.recorder_error})" if name == "recorder" and result.recorder_error
                else f"died mid-drop (exit status {code})")
        print(f"NOT CHECKED: the {name} {what}; what survived is in {result.summary}")
    closest = sorted(result.pairs.items(), key=lambda kv: kv[1].closest)[:CONSOLE_LINES]
    for (a, b), p in sorted(closest):
        print(f"{a}-{b}: below {p.threshold:.2f} m from {p.first:.2f} to {p.last:.2f} s, closest {p.closest:.2f} m")
    if len(result.pairs) > len(closest):
        print(f"... the {len(closest)} closest of {len(result.pairs)} breaching pairs; all of them in {result.summary}")
    lost = {t: n - result.recorded.get(t, 0) for t, n in result.published.items() if result.recorded.get(t, 0) != n}
    print(f"wrote {result.recording} and {result.summary}"
          + (f"; recorded counts differ from published: {lost}" if lost else "; every published message recorded"))
