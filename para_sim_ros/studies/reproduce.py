"""`para-sim reproduce`: Table 1-3 cases in one vectorised run, the claims, figures and report.

Every case shares one parameter set (config/paper_section3.yaml, whose Eq. 5 constants come
from the multi-target calibration of studies/calibration.py); only the paper's own table values
change between cases.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from para_sim_ros.cluster.pairs import PairTracker, safety_distance_eq6
from para_sim_ros.fileio import atomic_write_text
from para_sim_ros.physics.atmosphere import G0, density
from para_sim_ros.physics.parameters import Scenario
from para_sim_ros.physics.run import Run, simulate
from para_sim_ros.resources import config_dir
from para_sim_ros.studies.calibration import C9_EXPERIMENT_SPEED, C9_PAPER_MODEL_SPEED, TARGETS, Fit, evaluate
from para_sim_ros.studies.cases import MASSES_T3, Plan, build_batch
from para_sim_ros.studies.claims import Claim, evaluate_claims


def _figures(run: Run, p: Plan, data: dict[str, Any], out: Path, safety: float) -> list[tuple[str, str]]:
    """Figures in the manner of Figs. 3-10 and 12-14; returns (file, caption)."""
    from para_sim_ros import plots

    figs: list[tuple[str, str]] = []

    def add(name: str, caption: str) -> Path:
        figs.append((name, caption))
        return out / name

    v1x, v1y = data["v1"]
    fit = np.polyfit(v1x, v1y, 1)
    plots.xy_figure([("model (line stretch)", v1x, v1y), ("straight-line fit", v1x, np.polyval(fit, v1x))],
                    add("fig03_deployed_velocity.png", "Fig. 3: deployed (line-stretch) velocity vs deplaning velocity, Table 1 deployment case"),
                    title="Fig. 3 - deployed velocity", xlabel="deplaning velocity (m/s)", ylabel="deployed velocity (m/s)")
    s = run.summary
    t_fi = float(s.full_inflation_time[p.v2])
    plots.xy_figure(
        [("model", run.trajectory.t[run.trajectory.t <= 3.0], run.trajectory.speed[run.trajectory.t <= 3.0, p.v2])],
        add("fig04_c9_inflation.png", "Fig. 4: C-9 velocity during inflation from line stretch at 77 m/s; squares: full inflation"),
        title="Fig. 4 - C-9 inflation", xlabel="time since line stretch t (s)", ylabel="speed v (m/s)",
        marks=[(t_fi, C9_EXPERIMENT_SPEED, "experiment at full inflation (22.9 m/s)"),
               (t_fi, C9_PAPER_MODEL_SPEED, "paper's model (24.7 m/s)"),
               (t_fi, float(s.full_inflation_speed[p.v2]), "this model at full inflation")])
    for num, key, fmt in ((5, "alt", "{:g} m"), (7, "speed", "{:g} m/s"), (9, "mass", "{:g} kg")):
        cases = getattr(p, key)
        curves = [(fmt.format(k), run, j) for k, j in cases.items()]
        what = {"alt": "altitudes", "speed": "deplaning velocities", "mass": "masses"}[key]
        plots.velocity_figure(curves, add(f"fig{num:02d}_velocity_{key}.png", f"Fig. {num}: velocity at different {what}"),
                              title=f"Fig. {num} - velocity, {what}", t_end=5.0)
        plots.trajectory_figure(curves, add(f"fig{num + 1:02d}_trajectory_{key}.png",
                                            f"Fig. {num + 1}: trajectories at different {what} (first 20 s)"),
                                title=f"Fig. {num + 1} - trajectory, {what}", t_end=20.0)
    line = (safety, f"safety distance {safety:.2f} m (Eq. 6)")
    alt = data["crit_alt"]
    plots.xy_figure([("90-90 kg, 100 m/s, 0.4 s", list(alt), list(alt.values()))],
                    add("fig12_critical_altitude.png", "Fig. 12: critical distance vs altitude"),
                    title="Fig. 12 - critical distance, altitude", xlabel="airborne altitude (m)",
                    ylabel="critical distance (m)", hline=line)
    sp = data["crit_speed"]
    plots.xy_figure([("90-90 kg, 1000 m, 0.4 s", list(sp), list(sp.values()))],
                    add("fig13_critical_speed.png", "Fig. 13: critical distance vs deplaning velocity"),
                    title="Fig. 13 - critical distance, velocity", xlabel="deplaning velocity (m/s)",
                    ylabel="critical distance (m)", hline=line)
    grid = data["crit_mass"]
    series = [(f"follower {m2:g} kg", list(MASSES_T3), [grid[(m1, m2)] for m1 in MASSES_T3]) for m2 in MASSES_T3]
    plots.xy_figure(series, add("fig14_critical_mass.png", "Fig. 14: critical distance vs leader mass, one line per follower mass"),
                    title="Fig. 14 - critical distance, masses", xlabel="leader (first system) mass (kg)",
                    ylabel="critical distance (m)", hline=line)
    crit, at_t2, least = (np.array(c) for c in zip(*data["clearance"], strict=True))
    plots.xy_figure([("clearance at the follower's line stretch", crit, at_t2),
                     ("least clearance over the descent", crit, least), ("clearance = critical distance", crit, crit)],
                    add("fig15_clearance.png", "Clearance (nearest parts: jumper, lines, canopy disc) against the "
                        "paper's critical distance, every Table 3 pair"),
                    title="Clearance vs critical distance, Table 3 pairs", xlabel="critical distance (m)",
                    ylabel="clearance (m)", hline=(0.0, "contact"), scatter=True)
    return figs


def _value_text(v: Any) -> str:
    """A claims value as table text."""
    if isinstance(v, dict):
        return "; ".join(f"{k}: {_value_text(x)}" for k, x in v.items())
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def calibration_markdown(fit: Fit) -> list[str]:
    """The Eq. 5 calibration: objective, weights (scales), targets, the model and the residuals."""
    lines = ["## Calibration of Eq. 5 (studies/calibration.py)", "",
             f"`parachute.inflation_law` time; n = {fit.fill_constant:g}, S1/S_m = {fit.initial_fill_fraction:g}, "
             f"(CA)s(S1)/(CA)0 = {fit.initial_drag_fraction:g}. Objective Σ((model − target)/scale)² "
             f"+ late-fill penalty = {fit.objective:.2f}; Table 2 cases filling late: {fit.late_cases}.", "",
             "| target | value | scale | model | residual (scales) |", "|---|---|---|---|---|"]
    for key, (target, scale) in TARGETS.items():
        lines.append(f"| {key} | {target:g} | {scale:g} | {fit.model[key]:.3f} | {fit.residuals[key]:+.2f} |")
    return lines + [""]


def report_markdown(claims: list[Claim], figs: list[tuple[str, str]], base: Scenario, seconds: float,
                    fit: Fit | None = None) -> str:
    """report.md: claims table, definitions, flagged magnitudes, calibration, figures and the parameter set."""
    lines = ["# para-sim reproduce", "",
             "The paper's claims (CLAIMS.md) regenerated by this model with one parameter set, "
             f"all cases flown in one vectorised run ({seconds:.1f} s).", "",
             "| id | case | paper | model | unit | verdict |", "|---|---|---|---|---|---|"]
    for c in claims:
        lines.append(f"| {c.id} | {c.case} | {_value_text(c.paper)} | {_value_text(c.model)} | {c.unit} | **{c.verdict}** |")
    lines += ["", "## Definitions and notes", ""]
    for c in claims:
        lines.append(f"- **{c.id}**: {c.definition}." + (f" {c.note}." if c.note else ""))
    flagged = [c for c in claims if c.verdict == "trend-only"]
    lines += ["", "Verdicts (CLAIMS.md): **reproduced** where the sign is right and the magnitude within 25 % of "
              "the paper's; **calibrated** for a claim the Eq. 5 constants were fitted to; **trend-only** where "
              "the sign holds and the magnitude does not; **not-reproduced** otherwise.", "",
              "## Magnitudes more than 25 % off the paper's", ""]
    if not flagged:
        lines.append("None.")
    for c in flagged:
        lines.append(f"- **{c.id}**: paper {_value_text(c.paper)}, model {_value_text(c.model)} {c.unit}. "
                     + FLAG_REASONS.get(c.id, "The sign agrees; the magnitude depends on constants the paper does not give."))
    lines += [""] + (calibration_markdown(fit) if fit is not None else []) + ["## Figures", ""]
    for name, caption in figs:
        lines += [f"### {caption}", "", f"![{caption}]({name})", ""]
    lines += ["## Parameter set", "", "| parameter | value |", "|---|---|"]
    for k, v in sorted(base.values.items()):
        if k.startswith(("parachute.", "jumper.", "physics.")):
            lines.append(f"| `{k}` | {v} |")
    lines += ["", "Table values per case (speed, altitude, masses, Table 1 canopies) come from the paper; "
              "every source is in `config/paper_section3.yaml` and `docs/model.md`."]
    return "\n".join(lines) + "\n"


#: Why a magnitude can differ from the paper's while the sign agrees.
FLAG_REASONS = {
    "S2": "The speed lost during deployment depends on the bag and pilot-chute masses, which the paper does not give.",
    "S3": "The forward throw is made during the fill; its altitude dependence follows the fill time n·D0/v_s, "
          "and v_s (line-stretch speed) rises with altitude faster in this model than in the paper's (see S2).",
    "S6": "With the fill time n·D0/v_s the faster system fills sooner, so the forward throws of 60 and 120 m/s "
          "differ less than the paper's 15.9 %.",
    "S7": "Every sub-claim has the paper's sign; the horizontal gain is larger because the heavier system keeps its "
          "speed through more of the fill, where most of the throw is made.",
    "C3": "The deployed length (lines and canopy, 13.85 m) delays each follower's line stretch to 0.31 s, so at "
          "0.4 s intervals the pairs are closer than in the paper: 13.85 m is reached only beyond 120 m/s.",
}


def reproduce(out: Path, *, progress: Callable[[float, str], None] | None = None) -> list[Claim]:
    """Run every case, write figures, claims.json and report.md into out; return the claims."""
    import time

    start = time.monotonic()
    configs = config_dir()
    base = Scenario.load(configs / "paper_section3.yaml")
    v1 = Scenario.load(configs / "validation_deployment.yaml")
    v2 = Scenario.load(configs / "validation_c9.yaml")
    batch, plan = build_batch(base, v1, v2)
    # Expected end: the highest system at its sea-level descent speed.
    v_t = min(np.sqrt(2 * s.mass * G0 / (density(0.0) * (s.parachute.drag_area + s.jumper_drag_area)))
              for s in batch.systems)
    t_end = max(s.altitude for s in batch.systems) / v_t

    def tick(t: float, landed: float) -> None:
        if progress is not None:
            progress(min(0.95 * t / t_end, 0.95), f"t = {t:6.1f} s, {100 * landed:3.0f} % landed")

    table3 = [*plan.pair_alt.values(), *plan.pair_speed.values(), *plan.pair_mass.values(),
              *plan.pair_long.values()]
    tracker = PairTracker(batch.systems, report_pairs=table3, breach_pairs=[])  # clearances of Table 3
    run = simulate(batch.systems, dt=base.dt, dt_descent=base.dt_descent, progress=tick, observers=[tracker])
    claims, data = evaluate_claims(run, plan, base)
    data["clearance"] = [(r.critical_distance, r.critical_clearance, r.clearance) for r in tracker.reports()]
    if progress is not None:
        progress(0.96, "figures")
    safety = safety_distance_eq6(leader=base.parachute, follower=base.parachute)
    figs = _figures(run, plan, data, out, safety)
    seconds = time.monotonic() - start
    payload = [{k: v for k, v in c.__dict__.items()} for c in claims]
    atomic_write_text(out / "claims.json", json.dumps(payload, indent=2, default=_json_default) + "\n")
    fit = evaluate(base, v2, (base.parachute.fill_constant, base.parachute.initial_fill_fraction,
                              base.parachute.initial_drag_fraction))
    atomic_write_text(out / "calibration.json", json.dumps(fit.__dict__, indent=2) + "\n")
    atomic_write_text(out / "report.md", report_markdown(claims, figs, base, seconds, fit))
    if progress is not None:
        progress(1.0, f"done in {seconds:.1f} s")
    return claims


def _json_default(v: Any) -> Any:
    """Numpy scalars in claims.json."""
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    if isinstance(v, np.bool_):
        return bool(v)
    raise TypeError(type(v))
