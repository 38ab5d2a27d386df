"""Every CLAIMS.md id evaluated on the one run of all cases, with its definition and verdict."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from para_sim_ros.cluster.pairs import critical_distance, safety_distance_eq6
from para_sim_ros.physics.atmosphere import G0, density
from para_sim_ros.physics.parameters import Scenario
from para_sim_ros.physics.run import Run
from para_sim_ros.studies.calibration import C9_EXPERIMENT_SPEED, C9_PAPER_MODEL_SPEED
from para_sim_ros.studies.cases import (
    ALTITUDES,
    INTERVAL,
    LONGER_INTERVAL,
    SPEEDS,
    V1_SPEEDS,
    Plan,
)

#: A magnitude further than this from the paper's (relative) is trend-only (CLAIMS.md: 25 %).
MAGNITUDE_FLAG = 0.25
#: Claims the Eq. 5 parameters were fitted to (studies/calibration.py): their verdict is "calibrated".
CALIBRATION_TARGETS = ("V2", "S4", "S5")


def pct(new: float, old: float) -> float:
    """Relative change new vs old, %."""
    return 100.0 * (new / old - 1.0)


def r_squared(x: np.ndarray, y: np.ndarray) -> float:
    """Coefficient of determination of a straight-line fit."""
    slope, icpt = np.polyfit(x, y, 1)
    resid = y - (slope * x + icpt)
    return float(1.0 - np.sum(resid**2) / np.sum((y - y.mean()) ** 2))


def verdict(sign_ok: bool, paper: float | None = None, model: float | None = None) -> str:
    """Reproduced (sign right, magnitude within 25 %) / trend-only / not-reproduced (CLAIMS.md rules)."""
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
                        "a target of the Eq. 5 calibration (with S4, S5 and Knacke's n)"))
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
    slope_v, icpt_v = np.polyfit(xs, ys, 1)
    inside = rising and ys[0] < safety < ys[-1]
    crossing = float(np.interp(safety, ys, xs)) if inside else (
        float((safety - icpt_v) / slope_v) if rising and slope_v > 0 else float("nan"))
    claims.append(Claim("C3", "Table 3, 90-90 kg, 1000 m, 60-120 m/s", 100.0,
                        round(crossing, 1) if np.isfinite(crossing) else None, "m/s",
                        "deplaning speed at which the critical distance reaches 13.85 m (the pair is safe above it)",
                        verdict(rising and np.isfinite(crossing), 100.0, crossing if np.isfinite(crossing) else None),
                        ("" if inside else "crossing extrapolated from the straight-line fit (beyond 120 m/s); ")
                        + f"linear fit R² {r2v:.4f}; " + ", ".join(f"{v:g} m/s: {c:.2f} m" for v, c in c_v.items())))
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
    claims.append(_inflation_before_steady(run, p))
    return [_mark_calibrated(c) for c in claims], data


#: Why S5 misses the paper by more than 25 % with the calibrated constants (docs/model.md).
S5_REASON = ("the constraint that the lightest and slowest Table 2 canopies fill before their steady descent "
             "holds n near 15 (full inflation n·D0/v_s after line stretch), which moves the crossing to about 1.5 s")


def _mark_calibrated(c: Claim) -> Claim:
    """A claim the Eq. 5 constants were fitted to is 'calibrated' (its residual and any miss in the note)."""
    if c.id not in CALIBRATION_TARGETS or c.verdict == "not-reproduced":
        return c
    note = f"{c.note}; " if c.note else ""
    miss = c.verdict != "reproduced"
    extra = f"beyond 25 % of the paper: {S5_REASON}" if (miss and c.id == "S5") else (
        "beyond 25 % of the paper" if miss else "within 25 % of the paper")
    return replace(c, verdict="calibrated", note=f"{note}a calibration target, {extra}")


def _inflation_before_steady(run: Run, p: Plan) -> Claim:
    """Check X1: every Table 2 canopy is fully inflated while its system is faster than its steady descent."""
    s, tr = run.summary, run.trajectory
    margins = {}
    for key, cases in (("h", p.alt), ("v", p.speed), ("m", p.mass)):
        for k, j in cases.items():
            sys_ = run.systems[j]
            c = sys_.parachute
            z = float(np.interp(s.full_inflation_time[j], tr.t, tr.z[:, j]))
            v_t = float(np.sqrt(2 * sys_.mass * G0 / (density(z + sys_.elevation)
                                                     * (c.drag_area + c.pilot_drag_area + sys_.jumper_drag_area))))
            margins[f"{key}={k:g}"] = round(100.0 * (float(s.full_inflation_speed[j]) / v_t - 1.0), 1)
    ok = all(m > 0 for m in margins.values())
    return Claim("X1", "Table 2, every case", "full inflation before steady descent", min(margins.values()), "%",
                 "speed at full inflation above the steady descent speed at that height, smallest margin",
                 "reproduced" if ok else "not-reproduced",
                 "margins: " + ", ".join(f"{k} {v:+.1f} %" for k, v in margins.items()))
