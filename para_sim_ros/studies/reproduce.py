"""`para-sim reproduce`: Table 1-3 cases in one vectorised run, the claims, figures and report.

Every case shares one parameter set (config/paper_section3.yaml, whose canopy constants
were calibrated on V2 only); only the paper's own table values change between cases.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from para_sim_ros.cluster.pairs import critical_distance, safety_distance_eq6
from para_sim_ros.fileio import atomic_write_text
from para_sim_ros.physics.atmosphere import G0, density
from para_sim_ros.physics.parameters import Scenario
from para_sim_ros.physics.run import Run, simulate
from para_sim_ros.physics.systems import System
from para_sim_ros.resources import config_dir
from para_sim_ros.studies.calibration import C9_EXPERIMENT_SPEED, C9_PAPER_MODEL_SPEED

#: A magnitude further than this from the paper's (relative) is flagged (CLAIMS.md).
MAGNITUDE_FLAG = 0.5

ALTITUDES = (1000.0, 2000.0, 3000.0, 4000.0)    # m, Tables 2 and 3
SPEEDS = (60.0, 80.0, 100.0, 120.0)             # m/s, Tables 2 and 3
MASSES_T2 = (70.0, 95.0, 110.0, 130.0)          # kg, Table 2
MASSES_T3 = (70.0, 90.0, 120.0, 145.0)          # kg, Table 3
V1_SPEEDS = tuple(float(v) for v in range(40, 121, 10))  # m/s, Fig. 3 sweep (our range)
INTERVAL = 0.4                                   # s, paper §4.2
LONGER_INTERVAL = 0.5                            # s, C5's "longer interval after a heavy system"


@dataclass
class Batch:
    """All systems of every case, flown together; cases keep indices into the one run."""

    systems: list[System] = field(default_factory=list)

    def add(self, system: System) -> int:
        """Add a system with a unique id; return its index."""
        self.systems.append(replace(system, id=f"s{len(self.systems):03d}"))
        return len(self.systems) - 1


def _system(sc: Scenario, *, mass: float, speed: float, altitude: float, exit_time: float = 0.0,
            y: float = 0.0, start_phase: str = "deploying") -> System:
    """A system with the scenario's canopy at the given conditions."""
    return System(id="", mass=mass, parachute=sc.parachute, jumper_drag_area=sc.jumper_drag_area,
                  exit_time=exit_time, lateral_offset=y, speed=speed, altitude=altitude,
                  elevation=sc.elevation, start_phase=start_phase)


@dataclass
class Plan:
    """Indices of every case in the batch."""

    v1: dict[float, int] = field(default_factory=dict)
    v2: int = -1
    alt: dict[float, int] = field(default_factory=dict)
    speed: dict[float, int] = field(default_factory=dict)
    mass: dict[float, int] = field(default_factory=dict)
    pair_alt: dict[float, tuple[int, int]] = field(default_factory=dict)
    pair_speed: dict[float, tuple[int, int]] = field(default_factory=dict)
    pair_mass: dict[tuple[float, float], tuple[int, int]] = field(default_factory=dict)
    pair_long: dict[tuple[float, float], tuple[int, int]] = field(default_factory=dict)


def build_batch(base: Scenario, v1: Scenario, v2: Scenario) -> tuple[Batch, Plan]:
    """Every case of Table 1, Table 2 and Table 3 as one list of systems."""
    b, p = Batch(), Plan()
    v1_chute = v1.parachute
    for v in V1_SPEEDS:
        s = _system(v1, mass=v1.masses[0], speed=v, altitude=v1.altitude)
        p.v1[v] = b.add(replace(s, parachute=v1_chute))
    p.v2 = b.add(replace(_system(v2, mass=v2.masses[0], speed=v2.speed, altitude=v2.altitude,
                                 start_phase="inflating"), parachute=v2.parachute))
    for h in ALTITUDES:
        p.alt[h] = b.add(_system(base, mass=95.0, speed=100.0, altitude=h))
    for v in SPEEDS:
        p.speed[v] = b.add(_system(base, mass=95.0, speed=v, altitude=1000.0))
    for m in MASSES_T2:
        p.mass[m] = b.add(_system(base, mass=m, speed=100.0, altitude=1000.0))
    half = base.exit_width / 2.0

    def pair(m1: float, m2: float, v: float, h: float, gap: float) -> tuple[int, int]:
        a = b.add(_system(base, mass=m1, speed=v, altitude=h, y=half))
        f = b.add(_system(base, mass=m2, speed=v, altitude=h, exit_time=gap, y=-half))
        return a, f

    for h in ALTITUDES:
        p.pair_alt[h] = pair(90.0, 90.0, 100.0, h, INTERVAL)
    for v in SPEEDS:
        p.pair_speed[v] = pair(90.0, 90.0, v, 1000.0, INTERVAL)
    for m1 in MASSES_T3:
        for m2 in MASSES_T3:
            p.pair_mass[(m1, m2)] = pair(m1, m2, 100.0, 1000.0, INTERVAL)
    for m2 in (70.0, 90.0):
        p.pair_long[(145.0, m2)] = pair(145.0, m2, 100.0, 1000.0, LONGER_INTERVAL)
    return b, p


# -- claim helpers ---------------------------------------------------------------------
def pct(new: float, old: float) -> float:
    """Relative change new vs old, %."""
    return 100.0 * (new / old - 1.0)


def r_squared(x: np.ndarray, y: np.ndarray) -> float:
    """Coefficient of determination of a straight-line fit."""
    slope, icpt = np.polyfit(x, y, 1)
    resid = y - (slope * x + icpt)
    return float(1.0 - np.sum(resid**2) / np.sum((y - y.mean()) ** 2))


def verdict(sign_ok: bool, paper: float | None = None, model: float | None = None) -> str:
    """Reproduced / trend-only / not-reproduced (CLAIMS.md rules)."""
    if not sign_ok:
        return "not-reproduced"
    if paper is not None and model is not None and paper != 0:
        if abs(model / paper - 1.0) > MAGNITUDE_FLAG:
            return "trend-only"
    return "reproduced"


def crossing_time(run: Run, a: int, b: int, *, after: float) -> float:
    """First time since exit (s) after `after` at which speed b drops below speed a (same exit)."""
    tr = run.trajectory
    t = tr.t - run.summary.exit_time[a]
    k = np.flatnonzero((t > after) & (tr.speed[:, b] < tr.speed[:, a]))
    return float(t[k[0]]) if k.size else float("nan")


def horizontal_throw(run: Run, j: int) -> float:
    """Horizontal distance from the exit point to the landing point, m."""
    return float(run.summary.landing_x[j] - run.systems[j].speed * run.summary.exit_time[j])


@dataclass(frozen=True)
class Claim:
    """One row of claims.json."""

    id: str
    case: str
    paper: Any
    model: Any
    unit: str
    definition: str
    verdict: str
    note: str = ""


def evaluate_claims(run: Run, p: Plan, base: Scenario) -> tuple[list[Claim], dict[str, Any]]:
    """Every CLAIMS.md id from the one run; also the numbers behind the figures."""
    s = run.summary
    safety = safety_distance_eq6(leader=base.parachute, follower=base.parachute)

    def crit(pair: tuple[int, int]) -> float:
        return critical_distance(run, leader=pair[0], follower=pair[1])[1]

    def dep_time(j: int) -> float:
        return float(s.line_stretch_time[j] - s.exit_time[j])

    def inf_time(j: int) -> float:
        return float(s.full_inflation_time[j] - s.line_stretch_time[j])

    claims: list[Claim] = []
    data: dict[str, Any] = {}

    # V1
    v1x = np.array(V1_SPEEDS)
    v1y = np.array([s.line_stretch_speed[p.v1[v]] for v in V1_SPEEDS])
    r2 = r_squared(v1x, v1y)
    slope = float(np.polyfit(v1x, v1y, 1)[0])
    data["v1"] = (v1x.tolist(), v1y.tolist())
    claims.append(Claim("V1", "Table 1 deployment case", "linear rise (within 7.5 % of literature data)",
                        {"r_squared": round(r2, 5), "slope": round(slope, 4)}, "-",
                        f"line-stretch (deployed) speed vs deplaning speed {V1_SPEEDS[0]:g}-{V1_SPEEDS[-1]:g} m/s, "
                        "straight-line fit", verdict(r2 >= 0.99 and slope > 0),
                        "the literature data of Fig. 3 are not tabulated in the paper, so only linearity is checked"))
    # V2
    v2 = float(s.full_inflation_speed[p.v2])
    err = abs(v2 - C9_EXPERIMENT_SPEED) / C9_EXPERIMENT_SPEED
    claims.append(Claim("V2", "Table 1 C-9 inflation case", {"experiment": C9_EXPERIMENT_SPEED, "paper_model": C9_PAPER_MODEL_SPEED},
                        round(v2, 3), "m/s", "speed at full inflation (S = S_m) from line stretch at 77 m/s",
                        verdict(err < 0.078), f"error vs experiment {100 * err:.2f} % (paper's model 7.8 %); "
                        "fill_constant calibrated on this case only"))
    # S1
    t_dep = {h: dep_time(p.alt[h]) for h in ALTITUDES}
    drop = {h: h - float(np.interp(s.line_stretch_time[p.alt[h]], run.trajectory.t, run.trajectory.z[:, p.alt[h]]))
            for h in ALTITUDES}
    ok = all(0.2 <= t <= 0.4 for t in t_dep.values()) and all(d < 1.0 for d in drop.values())
    claims.append(Claim("S1", "Table 2, 100 m/s, 95 kg, 1000-4000 m", 0.3,
                        {f"{h:g} m": round(t, 3) for h, t in t_dep.items()}, "s",
                        "time from exit to line stretch; 'flat' = height lost before line stretch < 1 m",
                        verdict(ok), "height lost before line stretch: " +
                        ", ".join(f"{h:g} m: {d:.2f} m" for h, d in drop.items())))
    # S2
    v_ls = {h: float(s.line_stretch_speed[p.alt[h]]) for h in ALTITUDES}
    s2 = pct(v_ls[4000.0], v_ls[1000.0])
    claims.append(Claim("S2", "Table 2 altitudes", 4.7, round(s2, 2), "%",
                        "speed at the start of inflation (line stretch), 4000 m vs 1000 m", verdict(s2 > 0, 4.7, s2)))
    # S3
    throw = {h: horizontal_throw(run, p.alt[h]) for h in ALTITUDES}
    s3 = pct(throw[4000.0], throw[1000.0])
    claims.append(Claim("S3", "Table 2 altitudes", 6.1, round(s3, 2), "%",
                        "horizontal distance from exit to landing (no wind: the forward throw), 4000 m vs 1000 m",
                        verdict(s3 > 0, 6.1, s3)))
    data["throw_alt"] = throw
    # S4
    d_dep = pct(dep_time(p.speed[120.0]), dep_time(p.speed[60.0]))
    d_inf = pct(inf_time(p.speed[120.0]), inf_time(p.speed[60.0]))
    v4 = "reproduced" if verdict(d_dep < 0, -53.3, d_dep) == verdict(d_inf < 0, -42.7, d_inf) == "reproduced" else (
        "not-reproduced" if not (d_dep < 0 and d_inf < 0) else "trend-only")
    claims.append(Claim("S4", "Table 2 speeds", {"deployment": -53.3, "inflation": -42.7},
                        {"deployment": round(d_dep, 2), "inflation": round(d_inf, 2)}, "%",
                        "deployment time = exit to line stretch; inflation time = line stretch to S = S_m; 120 vs 60 m/s",
                        v4, f"deployment {dep_time(p.speed[60.0]):.3f} -> {dep_time(p.speed[120.0]):.3f} s, "
                        f"inflation {inf_time(p.speed[60.0]):.2f} -> {inf_time(p.speed[120.0]):.2f} s"))
    # S5
    t5 = crossing_time(run, p.speed[60.0], p.speed[120.0], after=0.0)
    claims.append(Claim("S5", "Table 2 speeds", 1.0, round(t5, 3), "s",
                        "first time since exit at which the 120 m/s system is slower than the 60 m/s one",
                        verdict(np.isfinite(t5), 1.0, t5)))
    # S6
    throw_v = {v: horizontal_throw(run, p.speed[v]) for v in SPEEDS}
    s6 = pct(throw_v[120.0], throw_v[60.0])
    claims.append(Claim("S6", "Table 2 speeds", 15.9, round(s6, 2), "%",
                        "horizontal distance exit to landing, 120 vs 60 m/s", verdict(s6 > 0, 15.9, s6)))
    data["throw_speed"] = throw_v
    # S7
    lo, hi = p.mass[70.0], p.mass[130.0]
    faster = bool(s.line_stretch_speed[hi] > s.line_stretch_speed[lo])
    sooner = bool(s.full_inflation_time[hi] < s.full_inflation_time[lo])
    t7 = crossing_time(run, lo, hi, after=float(s.line_stretch_time[hi]))
    steady = bool(s.landing_speed[hi] > s.landing_speed[lo])
    s7 = pct(horizontal_throw(run, hi), horizontal_throw(run, lo))
    # A heavier system is faster at first, so a *reversal* means it becomes slower later:
    # here the order reverses back (heavier faster in steady descent); report both facts.
    signs = faster and sooner and steady and s7 > 0
    claims.append(Claim("S7", "Table 2 masses", {"horizontal": 8.0},
                        {"faster_before_inflation": faster, "inflates_sooner": sooner,
                         "order_reverses_at_s": None if not np.isfinite(t7) else round(t7, 3),
                         "higher_steady_speed": steady, "horizontal": round(s7, 2)}, "%",
                        "130 vs 70 kg: line-stretch speed, full-inflation time from exit, speed crossing after "
                        "line stretch, landing speed, horizontal distance exit to landing",
                        verdict(signs, 8.0, s7),
                        f"steady (landing) speeds {s.landing_speed[lo]:.2f} and {s.landing_speed[hi]:.2f} m/s"))
    # C1
    claims.append(Claim("C1", "Section 4 parachute", 13.85, round(safety, 4), "m", "Eq. 6 safety distance D0/2 + L0 = 11.7/2 + 8.0",
                        verdict(abs(safety - 13.85) < 1e-9)))
    # C2
    c_alt = {h: crit(p.pair_alt[h]) for h in ALTITUDES}
    c2 = pct(c_alt[1000.0], c_alt[4000.0])
    r2a = r_squared(np.array(ALTITUDES), np.array(list(c_alt.values())))
    decreasing = all(np.diff(list(c_alt.values())) < 0)
    risk = all(c < safety for c in c_alt.values())
    claims.append(Claim("C2", "Table 3, 90-90 kg, 100 m/s, 1000-4000 m", 16.4, round(c2, 2), "%",
                        "critical distance at the follower's line stretch, 1000 m vs 4000 m",
                        verdict(decreasing and c2 > 0, 16.4, c2),
                        f"linear fit R² {r2a:.4f}; all below 13.85 m: {risk}; "
                        + ", ".join(f"{h:g} m: {c:.2f} m" for h, c in c_alt.items())))
    data["crit_alt"] = c_alt
    # C3
    c_v = {v: crit(p.pair_speed[v]) for v in SPEEDS}
    r2v = r_squared(np.array(SPEEDS), np.array(list(c_v.values())))
    rising = all(np.diff(list(c_v.values())) > 0)
    xs, ys = np.array(SPEEDS), np.array(list(c_v.values()))
    crossing = float(np.interp(safety, ys, xs)) if rising and ys[0] < safety < ys[-1] else float("nan")
    claims.append(Claim("C3", "Table 3, 90-90 kg, 1000 m, 60-120 m/s", 100.0,
                        round(crossing, 1) if np.isfinite(crossing) else None, "m/s",
                        "deplaning speed at which the critical distance reaches 13.85 m (the pair is safe above it)",
                        verdict(rising and np.isfinite(crossing), 100.0, crossing if np.isfinite(crossing) else None),
                        f"linear fit R² {r2v:.4f}; " + ", ".join(f"{v:g} m/s: {c:.2f} m" for v, c in c_v.items())))
    data["crit_speed"] = c_v
    # C4
    grid = {(m1, m2): crit(pair) for (m1, m2), pair in p.pair_mass.items()}
    a = np.array([[1.0, m1, m2] for m1, m2 in grid])
    coef = np.linalg.lstsq(a, np.array(list(grid.values())), rcond=None)[0]
    c4 = bool(coef[1] < 0 < coef[2] and abs(coef[2]) < abs(coef[1]))
    claims.append(Claim("C4", "Table 3 mass pairs (70, 90, 120, 145 kg), 1000 m, 100 m/s",
                        "falls with leader mass, rises weakly with follower mass",
                        {"d_crit/d_leader_mass": round(float(coef[1]), 4), "d_crit/d_follower_mass": round(float(coef[2]), 4)},
                        "m/kg", "least-squares plane crit = a + b·m_leader + c·m_follower over the 16 ordered pairs",
                        verdict(c4)))
    data["crit_mass"] = grid
    # C5
    light_first = grid[(70.0, 145.0)]
    heavy_first = grid[(145.0, 70.0)]
    longer = {m2: crit(p.pair_long[(145.0, m2)]) for m2 in (70.0, 90.0)}
    c5 = light_first > heavy_first and all(longer[m2] > grid[(145.0, m2)] for m2 in longer)
    claims.append(Claim("C5", "Table 3 mass pairs", "postponing heavy systems, or a longer gap after one, increases the critical distance",
                        {"70->145": round(light_first, 2), "145->70": round(heavy_first, 2),
                         **{f"145->{m2:g} at {LONGER_INTERVAL:g} s": round(c, 2) for m2, c in longer.items()},
                         **{f"145->{m2:g} at {INTERVAL:g} s": round(grid[(145.0, m2)], 2) for m2 in longer}},
                        "m", "critical distances of the orders and intervals compared", verdict(c5)))
    return claims, data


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
    return figs


def _value_text(v: Any) -> str:
    """A claims value as table text."""
    if isinstance(v, dict):
        return "; ".join(f"{k}: {_value_text(x)}" for k, x in v.items())
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def report_markdown(claims: list[Claim], figs: list[tuple[str, str]], base: Scenario, seconds: float) -> str:
    """report.md: claims table, definitions, flagged magnitudes, figures and the parameter set."""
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
    lines += ["", "## Magnitudes more than 50 % off the paper's", ""]
    if not flagged:
        lines.append("None.")
    for c in flagged:
        lines.append(f"- **{c.id}**: paper {_value_text(c.paper)}, model {_value_text(c.model)} {c.unit}. "
                     + FLAG_REASONS.get(c.id, "The sign agrees; the magnitude depends on constants the paper does not give."))
    lines += ["", "## Figures", ""]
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
    "S4": "The constant inflation distance makes the inflation time ≈ S_m/v only while the canopy is heavily "
          "loaded; the Section 3 canopy (90 m² for 95 kg) slows the system to near its 4.3 m/s descent speed "
          "before S = S_m, so the slow tail of the fill dominates and depends little on the deplaning speed.",
    "S5": "The crossing time follows from the same fill behaviour (see S4).",
    "S2": "The speed lost during deployment depends on the bag and pilot-chute masses, which the paper does not give.",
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

    run = simulate(batch.systems, dt=base.dt, dt_descent=base.dt_descent, progress=tick)
    claims, data = evaluate_claims(run, plan, base)
    if progress is not None:
        progress(0.96, "figures")
    safety = safety_distance_eq6(leader=base.parachute, follower=base.parachute)
    figs = _figures(run, plan, data, out, safety)
    seconds = time.monotonic() - start
    payload = [{k: v for k, v in c.__dict__.items()} for c in claims]
    atomic_write_text(out / "claims.json", json.dumps(payload, indent=2, default=_json_default) + "\n")
    atomic_write_text(out / "report.md", report_markdown(claims, figs, base, seconds))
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
