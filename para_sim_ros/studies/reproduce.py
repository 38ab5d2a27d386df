"""`para-sim reproduce`: Table 1-3 cases in one vectorised run, the claims, figures and report.

Every case of a profile shares one parameter set (the configs, with the inflation constants of the
model profile: physics/profiles.py); only the paper's own table values change between cases.
`--model both` flies both profiles' cases in the same run and writes each profile's claims and
one side-by-side table.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from para_sim_ros.cluster.pairs import PairTracker, safety_distance_eq6
from para_sim_ros.fileio import atomic_write_text
from para_sim_ros.physics.atmosphere import G0, density
from para_sim_ros.physics.parameters import Scenario
from para_sim_ros.physics.profiles import DEFAULT_PROFILE, PROFILE_KEYS, PROFILES
from para_sim_ros.physics.run import Run, simulate
from para_sim_ros.resources import config_dir
from para_sim_ros.studies.calibration import C9_EXPERIMENT_SPEED, C9_PAPER_MODEL_SPEED, Calibration, calibration_record
from para_sim_ros.studies.cases import MASSES_T3, Batch, Plan, build_batch
from para_sim_ros.studies.claims import VERDICTS, Claim, evaluate_claims, inflation_check


@dataclass
class ProfileResult:
    """One profile's cases in the shared run and what they give."""

    name: str
    base: Scenario
    plan: Plan
    calibration: Calibration
    claims: list[Claim]
    checks: list[Claim]
    data: dict[str, Any]


def _figures(run: Run, results: Sequence[ProfileResult], out: Path, safety: float) -> list[tuple[str, str]]:
    """Figures in the manner of Figs. 3-10 and 12-14, every profile's curves on the same axes; (file, caption)."""
    from para_sim_ros import plots

    figs: list[tuple[str, str]] = []
    both = len(results) > 1

    def add(name: str, caption: str) -> Path:
        figs.append((name, caption))
        return out / name

    def label(r: ProfileResult, text: str) -> str:
        return f"{r.name}: {text}" if both else text

    series = []
    for r in results:
        v1x, v1y = r.data["v1"]
        fit = np.polyfit(v1x, v1y, 1)
        series += [(label(r, "model (line stretch)"), v1x, v1y), (label(r, "straight-line fit"), v1x, np.polyval(fit, v1x))]
    plots.xy_figure(series, add("fig03_deployed_velocity.png", "Fig. 3: deployed (line-stretch) velocity vs deplaning "
                                "velocity, Table 1 deployment case"),
                    title="Fig. 3 - deployed velocity", xlabel="deplaning velocity (m/s)", ylabel="deployed velocity (m/s)",
                    blocks=len(results))
    s, tr = run.summary, run.path()
    early = tr.t <= 3.0
    marks = [(float(s.full_inflation_time[results[0].plan.v2]), C9_EXPERIMENT_SPEED, "experiment at full inflation (22.9 m/s)"),
             (float(s.full_inflation_time[results[0].plan.v2]), C9_PAPER_MODEL_SPEED, "paper's model (24.7 m/s)")]
    marks += [(float(s.full_inflation_time[r.plan.v2]), float(s.full_inflation_speed[r.plan.v2]),
               label(r, "this model at full inflation")) for r in results]
    plots.xy_figure([(label(r, "model"), tr.t[early], tr.speed[early, r.plan.v2]) for r in results],
                    add("fig04_c9_inflation.png", "Fig. 4: C-9 velocity during inflation from line stretch at 77 m/s; "
                        "squares: full inflation"),
                    title="Fig. 4 - C-9 inflation", xlabel="time since line stretch t (s)", ylabel="speed v (m/s)",
                    marks=marks)
    for num, key, fmt in ((5, "alt", "{:g} m"), (7, "speed", "{:g} m/s"), (9, "mass", "{:g} kg")):
        curves = [(label(r, fmt.format(k)), run, j) for r in results for k, j in getattr(r.plan, key).items()]
        what = {"alt": "altitudes", "speed": "deplaning velocities", "mass": "masses"}[key]
        plots.velocity_figure(curves, add(f"fig{num:02d}_velocity_{key}.png", f"Fig. {num}: velocity at different {what}"),
                              title=f"Fig. {num} - velocity, {what}", t_end=5.0, blocks=len(results))
        plots.trajectory_figure(curves, add(f"fig{num + 1:02d}_trajectory_{key}.png",
                                            f"Fig. {num + 1}: trajectories at different {what} (first 20 s)"),
                                title=f"Fig. {num + 1} - trajectory, {what}", t_end=20.0, blocks=len(results))
    line = (safety, f"safety distance {safety:.2f} m (Eq. 6)")
    plots.xy_figure([(label(r, "90-90 kg, 100 m/s, 0.4 s"), list(r.data["crit_alt"]), list(r.data["crit_alt"].values()))
                     for r in results],
                    add("fig12_critical_altitude.png", "Fig. 12: critical distance vs altitude"),
                    title="Fig. 12 - critical distance, altitude", xlabel="airborne altitude (m)",
                    ylabel="critical distance (m)", hline=line, blocks=len(results))
    plots.xy_figure([(label(r, "90-90 kg, 1000 m, 0.4 s"), list(r.data["crit_speed"]),
                      list(r.data["crit_speed"].values())) for r in results],
                    add("fig13_critical_speed.png", "Fig. 13: critical distance vs deplaning velocity"),
                    title="Fig. 13 - critical distance, velocity", xlabel="deplaning velocity (m/s)",
                    ylabel="critical distance (m)", hline=line, blocks=len(results))
    grid_series = [(label(r, f"follower {m2:g} kg"), list(MASSES_T3), [r.data["crit_mass"][(m1, m2)] for m1 in MASSES_T3])
                   for r in results for m2 in MASSES_T3]
    plots.xy_figure(grid_series, add("fig14_critical_mass.png", "Fig. 14: critical distance vs leader mass, one line "
                                     "per follower mass"),
                    title="Fig. 14 - critical distance, masses", xlabel="leader (first system) mass (kg)",
                    ylabel="critical distance (m)", hline=line, blocks=len(results))
    clear = []
    for r in results:
        crit, at_t2, least = (np.array(c) for c in zip(*r.data["clearance"], strict=True))
        clear += [(label(r, "clearance at the follower's line stretch"), crit, at_t2),
                  (label(r, "least clearance over the descent"), crit, least)]
    every = np.concatenate([np.array([c[0] for c in r.data["clearance"]]) for r in results])
    clear.append(("clearance = critical distance", np.sort(every), np.sort(every)))
    plots.xy_figure(clear, add("fig15_clearance.png", "Clearance (nearest parts: jumper, lines, canopy disc) against the "
                               "paper's critical distance, every Table 3 pair"),
                    title="Clearance vs critical distance, Table 3 pairs", xlabel="critical distance (m)",
                    ylabel="clearance (m)", hline=(0.0, "contact"), scatter=True, blocks=len(results))
    return figs


def _value_text(v: Any) -> str:
    """A claims value as table text."""
    if isinstance(v, dict):
        return "; ".join(f"{k}: {_value_text(x)}" for k, x in v.items())
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def calibration_markdown(cal: Calibration) -> list[str]:
    """A profile's calibration: what was fitted, to which claims, the objective, the residual, the sensitivity."""
    lines = [f"### Calibration ({cal.profile} profile)", ""]
    if not cal.consumed_claims:
        return lines + [f"Nothing fitted: {cal.objective}. V2 at these constants: {cal.model['V2']:.2f} m/s "
                        f"({cal.residual['V2']:+.2f} m/s from the experiment).", ""]
    fitted = ", ".join(f"`{k}` = {v:g}" for k, v in cal.fitted.items())
    sens = "; ".join(f"{k} {v:+.2f}" for k, v in cal.sensitivity.items())
    return lines + [f"Fitted {fitted} to {', '.join(cal.consumed_claims)} alone. Objective: {cal.objective}. "
                    f"V2 {cal.model['V2']:.3f} m/s (residual {cal.residual['V2']:+.4f} m/s); the term moves the fit: "
                    f"{sens}.", ""]


def _claim_details(r: ProfileResult) -> list[str]:
    """Definitions, clauses, flagged magnitudes and the checks of one profile."""
    lines = []
    for c in r.claims:
        clauses = "; ".join(f"{k}: {'yes' if v else 'NO'}" for k, v in c.clauses.items())
        lines.append(f"- **{c.id}**: {c.definition}." + (f" {c.note}." if c.note else "")
                     + (f" Clauses: {clauses}." if clauses else ""))
    flagged = [c for c in r.claims if c.verdict == "trend-only"]
    lines += ["", f"#### Magnitudes more than 25 % off the paper's ({r.name} profile)", ""]
    if not flagged:
        lines.append("None.")
    for c in flagged:
        misses = "; ".join(f"{what}: paper {paper:g}, model {model:.3g}" for what, paper, model in c.magnitudes
                           if abs(model - paper) > 0.25 * abs(paper))
        lines.append(f"- **{c.id}**: {misses}. " + FLAG_REASONS.get((r.name, c.id), FLAG_REASONS.get(
            ("", c.id), "The sign agrees; the magnitude depends on constants the paper does not give.")))
    lines += ["", f"#### Checks that are not the paper's claims ({r.name} profile)", ""]
    for c in r.checks:
        lines.append(f"- **{c.id}** ({c.paper}): **{c.verdict}**, smallest margin {c.model} {c.unit}. {c.note}. "
                     + CHECK_MEANING.get(c.id, ""))
    return lines + [""]


#: What a check that is not one of the paper's claims means physically.
CHECK_MEANING = {
    "X1": "Where it does not hold, the canopy has slowed its system to descent speed before the fill geometry "
          "reaches S_m: the last metres of a constant inflation distance are covered at descent speed, so 'full "
          "inflation' comes seconds after the deceleration is over (the opening force and the forward throw are "
          "unaffected; the full-inflation time is late).",
}

VERDICT_RULE = ("Verdicts (CLAIMS.md, computed by `studies.claims.rule_verdict` from the clauses and magnitudes in "
                "claims.json): **not-reproduced** where a clause (sign, order, crossing) fails; **calibrated** where a "
                "constant was fitted to the claim's number (calibration.json); **reproduced** where every magnitude is "
                "within ±25 % of the paper's; **trend-only** otherwise.")


def report_markdown(results: Sequence[ProfileResult], figs: list[tuple[str, str]], seconds: float) -> str:
    """report.md: the claims (side by side for several profiles), details, calibration, figures, parameter sets."""
    names = [r.name for r in results]
    lines = ["# para-sim reproduce", "",
             f"The paper's claims (CLAIMS.md) regenerated with the {' and '.join(names)} profile"
             f"{'s' if len(names) > 1 else ''}, every case flown in one vectorised run ({seconds:.1f} s).", "",
             "| id | case | paper | " + " | ".join(f"{n} model | {n} verdict" for n in names) + " | unit |",
             "|---|---|---|" + "---|---|" * len(names) + "---|"]
    for k, c in enumerate(results[0].claims):
        cells = " | ".join(f"{_value_text(r.claims[k].model)} | **{r.claims[k].verdict}**" for r in results)
        lines.append(f"| {c.id} | {c.case} | {_value_text(c.paper)} | {cells} | {c.unit} |")
    counts = "; ".join(f"{r.name}: " + ", ".join(f"{v} {sum(c.verdict == v for c in r.claims)}"
                                                 for v in VERDICTS)
                       for r in results)
    lines += ["", f"Verdict counts: {counts}.", "", VERDICT_RULE, ""]
    for r in results:
        lines += [f"## The {r.name} profile", ""] + _claim_details(r) + calibration_markdown(r.calibration)
    lines += ["## Figures", ""]
    for name, caption in figs:
        lines += [f"### {caption}", "", f"![{caption}]({name})", ""]
    lines += ["## Parameter set", "", "| parameter | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for key in sorted(results[0].base.values):
        if key == "model" or key.startswith(("parachute.", "jumper.", "physics.")):
            lines.append(f"| `{key}` | " + " | ".join(str(r.base.values[key]) for r in results) + " |")
    lines += ["", "The profile's constants (`" + "`, `".join(PROFILE_KEYS) + "`) and their sources are in "
              "`physics/profiles.py`; table values per case (speed, altitude, masses, Table 1 canopies) come from the "
              "paper, every source in `config/paper_section3.yaml` and `docs/model.md`."]
    return "\n".join(lines) + "\n"


#: Why a magnitude can differ from the paper's while the sign agrees, by (profile, id); ("", id) for any.
#: Each states a mechanism the run's own numbers show (the notes and checks beside them).
FLAG_REASONS = {
    ("", "S2"): "Deployment (Eq. 1-2) is the same in both profiles; the speed it loses depends on the pilot-chute "
                "and bag mass and on F_LD, which the paper does not give (estimates in config/paper_section3.yaml).",
    ("", "S3"): "The forward throw is made while the canopy fills; its altitude dependence follows the drag-area "
                "history of Eq. 5, whose shape (S1/S_m, (CA)s(S1)/(CA)0) the paper does not publish: estimates here "
                "(physics/profiles.py).",
    ("", "S6"): "The throw gained by the faster exit is made during the fill, whose drag-area history (Eq. 5's "
                "unpublished shape, estimates here) sets how much of the extra speed is carried forward.",
    ("", "S7"): "Every clause has the paper's sign; the horizontal gain depends on how long the heavier system "
                "keeps its speed through the fill, which Eq. 5's unpublished shape (estimates here) sets.",
    ("paper", "S4"): "With a constant inflation distance the canopy slows its system to descent speed before S_m "
                     "(check X1: every Table 2 case), so the end of the fill is flown at the same descent speed from "
                     "60 and from 120 m/s and the inflation times differ less than the paper's -42.7 %.",
    ("fill_time", "V2"): "Knacke's n = 8 is his infinite-mass value: with the fill time n·D0/v_s the C-9 is full "
                         "0.88 s after line stretch (8 × 8.5 m / 77 m/s), before it has slowed as far as the "
                         "experiment's. The profile takes n from the table and fits nothing (the paper profile's n is "
                         "fitted to this number).",
    ("fill_time", "S6"): "With the fill time n·D0/v_s the faster system fills sooner, so the forward throws from 60 "
                         "and 120 m/s differ less than the paper's 15.9 %.",
}


def reproduce(out: Path, *, model: str = DEFAULT_PROFILE, progress: Callable[[float, str], None] | None = None
              ) -> dict[str, list[Claim]]:
    """Run every case of the profile (or both), write figures, claims, calibration and report.md into out.

    One profile: claims.json, checks.json and calibration.json in out; both: the same three in
    out/<profile>/, the figures and the side-by-side report.md in out. Returns the claims by profile.
    """
    import time

    start = time.monotonic()
    configs = config_dir()
    names = list(PROFILES) if model == "both" else [model]
    batch = Batch()
    loaded = []
    for name in names:
        base, v1, v2 = (Scenario.load(configs / f, {"model": name}) for f in
                        ("paper_section3.yaml", "validation_deployment.yaml", "validation_c9.yaml"))
        loaded.append((name, base, v2, build_batch(base, v1, v2, batch=batch)[1]))
    # Expected end: the highest system at its sea-level descent speed.
    v_t = min(float(np.sqrt(2 * s.mass * G0 / (density(0.0) * (s.parachute.drag_area + s.jumper_drag_area))))
              for s in batch.systems)
    t_end = max(s.altitude for s in batch.systems) / v_t

    def tick(t: float, landed: float) -> None:
        if progress is not None:
            progress(min(0.9 * t / t_end, 0.9), f"t = {t:6.1f} s, {100 * landed:3.0f} % landed")

    table3 = [pair for _, _, _, plan in loaded for pair in (*plan.pair_alt.values(), *plan.pair_speed.values(),
                                                            *plan.pair_mass.values(), *plan.pair_long.values())]
    tracker = PairTracker(batch.systems, report_pairs=table3, breach_pairs=[])  # clearances of Table 3
    run = simulate(batch.systems, dt=loaded[0][1].dt, dt_descent=loaded[0][1].dt_descent, progress=tick,
                   observers=[tracker])
    reports = {(r.leader, r.follower): r for r in tracker.reports()}
    results = []
    for name, base, v2, plan in loaded:
        cal = calibration_record(v2, v2=float(run.summary.full_inflation_speed[plan.v2]))  # as claims.json's V2
        pairs = (*plan.pair_alt.values(), *plan.pair_speed.values(), *plan.pair_mass.values(), *plan.pair_long.values())
        mine = [reports[(batch.systems[a].id, batch.systems[b].id)] for a, b in pairs]
        critical = {pair: rep.critical_distance for pair, rep in zip(pairs, mine, strict=True)}
        claims, data = evaluate_claims(run, plan, base, critical=critical, calibrated=cal.consumed_claims)
        data["clearance"] = [(rep.critical_distance, rep.critical_clearance, rep.clearance) for rep in mine]
        results.append(ProfileResult(name, base, plan, cal, claims, [inflation_check(run, plan)], data))
    if progress is not None:
        progress(0.93, "figures")
    safety = safety_distance_eq6(leader=loaded[0][1].parachute, follower=loaded[0][1].parachute)
    figs = _figures(run, results, out, safety)
    seconds = time.monotonic() - start
    for r in results:
        where = out / r.name if model == "both" else out
        atomic_write_text(where / "claims.json", _json([c.__dict__ for c in r.claims]))
        atomic_write_text(where / "checks.json", _json([c.__dict__ for c in r.checks]))
        atomic_write_text(where / "calibration.json", _json(r.calibration.as_json()))
    atomic_write_text(out / "report.md", report_markdown(results, figs, seconds))
    if progress is not None:
        progress(1.0, f"done in {seconds:.1f} s")
    return {r.name: r.claims for r in results}


def _json(payload: Any) -> str:
    """JSON text of claims or a calibration record (numpy scalars as plain numbers)."""
    return json.dumps(payload, indent=2, default=_json_default) + "\n"


def _json_default(v: Any) -> Any:
    """Numpy scalars in claims.json."""
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    if isinstance(v, np.bool_):
        return bool(v)
    raise TypeError(type(v))
