"""Every CLAIMS.md id evaluated on the one run of all cases, with its definition and verdict."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from para_sim_ros.cluster.pairs import safety_distance_eq6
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
MAGNITUDE_WINDOW = 0.25
#: A trend the paper calls linear ("almost linearly"): straight-line fit R² at least this.
LINEAR_R2 = 0.95
#: Verdicts of the rule (CLAIMS.md).
VERDICTS = ("reproduced", "calibrated", "trend-only", "not-reproduced")


def pct(new: float, old: float) -> float:
    """Relative change new vs old, %."""
    return 100.0 * (new / old - 1.0)


def r_squared(x: np.ndarray, y: np.ndarray) -> float:
    """Coefficient of determination of a straight-line fit."""
    slope, icpt = np.polyfit(x, y, 1)
    resid = y - (slope * x + icpt)
    return float(1.0 - np.sum(resid**2) / np.sum((y - y.mean()) ** 2))


def within_window(paper: float, model: float) -> bool:
    """The model's magnitude within ±25 % of the paper's own number (CLAIMS.md); the edge is inside."""
    return bool(np.isfinite(model)) and abs(model - paper) <= MAGNITUDE_WINDOW * abs(paper) * (1.0 + 1e-12)


def rule_verdict(*, clauses: Mapping[str, bool], magnitudes: Sequence[Sequence[Any]], calibrated: bool) -> str:
    """CLAIMS.md's rule, the one place every verdict comes from.

    not-reproduced: a clause (a sign, an order, a crossing) fails; calibrated: every clause holds
    and a constant was fitted to this claim's number; reproduced: every clause holds and every
    magnitude (what, paper, model) lies within ±25 % of the paper's; trend-only otherwise.
    """
    if not all(clauses.values()):
        return "not-reproduced"
    if calibrated:
        return "calibrated"
    if all(within_window(float(paper), float(model)) for _, paper, model in magnitudes):
        return "reproduced"
    return "trend-only"


def crossing_time(run: Run, a: int, b: int, *, after: float) -> float:
    """First time since exit (s) after `after` at which speed b drops below speed a (same exit)."""
    tr = run.path()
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
    clauses: dict[str, bool] = field(default_factory=dict)
    magnitudes: list[tuple[str, float, float]] = field(default_factory=list)


def claim(cid: str, case: str, paper: Any, model: Any, unit: str, definition: str, *, clauses: Mapping[str, bool],
          magnitudes: Sequence[tuple[str, float, float]] = (), calibrated: Sequence[str] = (), note: str = "") -> Claim:
    """A Claim with its verdict computed by rule_verdict from the clauses and magnitudes it carries."""
    mags = [(what, float(p), float(m)) for what, p, m in magnitudes]
    cl = {k: bool(v) for k, v in clauses.items()}
    return Claim(cid, case, paper, model, unit, definition,
                 rule_verdict(clauses=cl, magnitudes=mags, calibrated=cid in calibrated), note, cl, mags)


def deceleration_grows(run: Run, j: int) -> tuple[bool, float, float]:
    """V2's clause: the mean deceleration over the second half of the fill (time) exceeds the first half's.

    Returns (holds, first half m/s², second half m/s²) from the trajectory's speeds.
    """
    s, tr = run.summary, run.path()
    t2, tf = float(s.line_stretch_time[j]), float(s.full_inflation_time[j])
    mid = 0.5 * (t2 + tf)
    v0, vm, v1 = (float(np.interp(t, tr.t, tr.speed[:, j])) for t in (t2, mid, tf))
    first, second = (v0 - vm) / (mid - t2), (vm - v1) / (tf - mid)
    return second > first, first, second


def evaluate_claims(run: Run, p: Plan, base: Scenario, *, critical: Mapping[tuple[int, int], float],
                    calibrated: Sequence[str] = ()) -> tuple[list[Claim], dict[str, Any]]:
    """Every CLAIMS.md id from the one run, each verdict by rule_verdict; also the numbers behind the figures.

    critical: the pair ledger's critical distance (m) of each of the plan's pairs (leader, follower
    indices), as `jump` measures it; calibrated: the ids a constant of this profile was fitted to
    (calibration.json's consumed claims).
    """
    s = run.summary
    safety = safety_distance_eq6(leader=base.parachute, follower=base.parachute)

    def crit(pair: tuple[int, int]) -> float:
        return float(critical[pair])

    def dep_time(j: int) -> float:
        return float(s.line_stretch_time[j] - s.exit_time[j])

    def inf_time(j: int) -> float:
        return float(s.full_inflation_time[j] - s.line_stretch_time[j])

    def add(*args: Any, **kw: Any) -> None:
        claims.append(claim(*args, calibrated=calibrated, **kw))

    claims: list[Claim] = []
    data: dict[str, Any] = {}

    # V1
    v1x = np.array(V1_SPEEDS)
    v1y = np.array([s.line_stretch_speed[p.v1[v]] for v in V1_SPEEDS])
    r2 = r_squared(v1x, v1y)
    slope = float(np.polyfit(v1x, v1y, 1)[0])
    data["v1"] = (v1x.tolist(), v1y.tolist())
    add("V1", "Table 1 deployment case", "linear rise (within 7.5 % of literature data)",
        {"r_squared": round(r2, 5), "slope": round(slope, 4)}, "-",
        f"line-stretch (deployed) speed vs deplaning speed {V1_SPEEDS[0]:g}-{V1_SPEEDS[-1]:g} m/s, straight-line fit",
        clauses={"rises": slope > 0, "linear (R² ≥ 0.99)": r2 >= 0.99},
        note="the literature data of Fig. 3 are not tabulated in the paper, so the magnitude cannot be checked")
    # V2
    v2 = float(s.full_inflation_speed[p.v2])
    grows, d_first, d_second = deceleration_grows(run, p.v2)
    err = abs(v2 - C9_EXPERIMENT_SPEED) / C9_EXPERIMENT_SPEED
    add("V2", "Table 1 C-9 inflation case", {"experiment": C9_EXPERIMENT_SPEED, "paper_model": C9_PAPER_MODEL_SPEED},
        round(v2, 3), "m/s", "speed at full inflation (S = S_m) from line stretch at 77 m/s; the deceleration "
        "growing = the mean deceleration over the fill's second half above its first half's",
        clauses={"deceleration grows as the canopy inflates": grows},
        magnitudes=[("speed at full inflation vs the experiment", C9_EXPERIMENT_SPEED, v2)],
        note=f"error vs experiment {100 * err:.2f} % (the paper's model 7.8 %); mean deceleration "
             f"{d_first:.1f} then {d_second:.1f} m/s² over the two halves of the fill")
    # S1
    t_dep = {h: dep_time(p.alt[h]) for h in ALTITUDES}
    drop = {h: h - float(np.interp(s.line_stretch_time[p.alt[h]], run.path().t, run.path().z[:, p.alt[h]]))
            for h in ALTITUDES}
    add("S1", "Table 2, 100 m/s, 95 kg, 1000-4000 m", 0.3, {f"{h:g} m": round(t, 3) for h, t in t_dep.items()}, "s",
        "time from exit to line stretch; 'flat' = height lost before line stretch < 1 m",
        clauses={"flat before full deployment": all(d < 1.0 for d in drop.values())},
        magnitudes=[(f"deployment time at {h:g} m", 0.3, t) for h, t in t_dep.items()],
        note="height lost before line stretch: " + ", ".join(f"{h:g} m: {d:.2f} m" for h, d in drop.items()))
    # S2
    v_ls = {h: float(s.line_stretch_speed[p.alt[h]]) for h in ALTITUDES}
    s2 = pct(v_ls[4000.0], v_ls[1000.0])
    add("S2", "Table 2 altitudes", 4.7, round(s2, 2), "%",
        "speed at the start of inflation (line stretch), 4000 m vs 1000 m",
        clauses={"higher at 4000 m": s2 > 0}, magnitudes=[("inflation speed gain", 4.7, s2)])
    # S3
    throw = {h: horizontal_throw(run, p.alt[h]) for h in ALTITUDES}
    s3 = pct(throw[4000.0], throw[1000.0])
    add("S3", "Table 2 altitudes", 6.1, round(s3, 2), "%",
        "horizontal distance from exit to landing (no wind: the forward throw), 4000 m vs 1000 m",
        clauses={"further at 4000 m": s3 > 0}, magnitudes=[("horizontal distance gain", 6.1, s3)])
    data["throw_alt"] = throw
    # S4
    d_dep = pct(dep_time(p.speed[120.0]), dep_time(p.speed[60.0]))
    d_inf = pct(inf_time(p.speed[120.0]), inf_time(p.speed[60.0]))
    add("S4", "Table 2 speeds", {"deployment": -53.3, "inflation": -42.7},
        {"deployment": round(d_dep, 2), "inflation": round(d_inf, 2)}, "%",
        "deployment time = exit to line stretch; inflation time = line stretch to S = S_m; 120 vs 60 m/s",
        clauses={"deployment shorter": d_dep < 0, "inflation shorter": d_inf < 0},
        magnitudes=[("deployment time change", -53.3, d_dep), ("inflation time change", -42.7, d_inf)],
        note=f"deployment {dep_time(p.speed[60.0]):.3f} -> {dep_time(p.speed[120.0]):.3f} s, "
             f"inflation {inf_time(p.speed[60.0]):.2f} -> {inf_time(p.speed[120.0]):.2f} s")
    # S5
    t5 = crossing_time(run, p.speed[60.0], p.speed[120.0], after=0.0)
    add("S5", "Table 2 speeds", 1.0, round(t5, 3) if np.isfinite(t5) else None, "s",
        "first time since exit at which the 120 m/s system is slower than the 60 m/s one",
        clauses={"the order of velocities reverses": bool(np.isfinite(t5))},
        magnitudes=[("reversal time", 1.0, t5)] if np.isfinite(t5) else [])
    # S6
    throw_v = {v: horizontal_throw(run, p.speed[v]) for v in SPEEDS}
    s6 = pct(throw_v[120.0], throw_v[60.0])
    add("S6", "Table 2 speeds", 15.9, round(s6, 2), "%", "horizontal distance exit to landing, 120 vs 60 m/s",
        clauses={"further at 120 m/s": s6 > 0}, magnitudes=[("horizontal distance gain", 15.9, s6)])
    data["throw_speed"] = throw_v
    # S7
    lo, hi = p.mass[70.0], p.mass[130.0]
    t7 = crossing_time(run, lo, hi, after=float(s.line_stretch_time[hi]))
    s7 = pct(horizontal_throw(run, hi), horizontal_throw(run, lo))
    s7_clauses = {"faster before inflation": s.line_stretch_speed[hi] > s.line_stretch_speed[lo],
                  "inflates sooner": s.full_inflation_time[hi] < s.full_inflation_time[lo],
                  "reverses order (slower than the 70 kg system after its line stretch)": bool(np.isfinite(t7)),
                  "higher steady speed": s.landing_speed[hi] > s.landing_speed[lo],
                  "further horizontally": s7 > 0}
    add("S7", "Table 2 masses", {"horizontal": 8.0},
        {"faster_before_inflation": bool(s7_clauses["faster before inflation"]),
         "inflates_sooner": bool(s7_clauses["inflates sooner"]),
         "order_reverses_at_s": None if not np.isfinite(t7) else round(t7, 3),
         "higher_steady_speed": bool(s7_clauses["higher steady speed"]), "horizontal": round(s7, 2)}, "%",
        "130 vs 70 kg: line-stretch speed, full-inflation time from exit, first time after the heavier's line "
        "stretch at which it is the slower, landing speed, horizontal distance exit to landing",
        clauses=s7_clauses, magnitudes=[("horizontal distance gain", 8.0, s7)],
        note=f"steady (landing) speeds {s.landing_speed[lo]:.2f} and {s.landing_speed[hi]:.2f} m/s")
    # C1
    add("C1", "Section 4 parachute", 13.85, round(safety, 4), "m", "Eq. 6 safety distance D0/2 + L0 = 11.7/2 + 8.0",
        clauses={}, magnitudes=[("safety distance", 13.85, safety)])
    # C2
    c_alt = {h: crit(p.pair_alt[h]) for h in ALTITUDES}
    c2 = pct(c_alt[1000.0], c_alt[4000.0])
    r2a = r_squared(np.array(ALTITUDES), np.array(list(c_alt.values())))
    add("C2", "Table 3, 90-90 kg, 100 m/s, 1000-4000 m", 16.4, round(c2, 2), "%",
        "critical distance at the follower's line stretch, 1000 m vs 4000 m",
        clauses={"grows as altitude falls": all(np.diff(list(c_alt.values())) < 0),
                 f"almost linearly (R² ≥ {LINEAR_R2:g})": r2a >= LINEAR_R2,
                 "still in the risk region (< 13.85 m)": all(c < safety for c in c_alt.values())},
        magnitudes=[("critical distance gain", 16.4, c2)],
        note=f"linear fit R² {r2a:.4f}; " + ", ".join(f"{h:g} m: {c:.2f} m" for h, c in c_alt.items()))
    data["crit_alt"] = c_alt
    # C3
    c_v = {v: crit(p.pair_speed[v]) for v in SPEEDS}
    xs, ys = np.array(SPEEDS), np.array(list(c_v.values()))
    r2v = r_squared(xs, ys)
    rising = bool(np.all(np.diff(ys) > 0))
    inside = rising and ys[0] < safety < ys[-1]
    slope_v, icpt_v = np.polyfit(xs, ys, 1)
    crossing = float(np.interp(safety, ys, xs)) if inside else (
        float((safety - icpt_v) / slope_v) if rising and slope_v > 0 else float("nan"))
    add("C3", "Table 3, 90-90 kg, 1000 m, 60-120 m/s", 100.0, round(crossing, 1) if np.isfinite(crossing) else None,
        "m/s", "deplaning speed at which the critical distance reaches 13.85 m (the pair is safe above it)",
        clauses={"grows with deplaning velocity": rising, f"almost linearly (R² ≥ {LINEAR_R2:g})": r2v >= LINEAR_R2,
                 "the 13.85 m crossing between 100 and 120 m/s (CLAIMS.md)": c_v[100.0] < safety < c_v[120.0]},
        magnitudes=[("crossing speed", 100.0, crossing)],
        note=("" if inside else "crossing extrapolated from the straight-line fit (beyond the flown speeds); ")
        + f"linear fit R² {r2v:.4f}; " + ", ".join(f"{v:g} m/s: {c:.2f} m" for v, c in c_v.items()))
    data["crit_speed"] = c_v
    # C4
    grid = {(m1, m2): crit(pair) for (m1, m2), pair in p.pair_mass.items()}
    a = np.array([[1.0, m1, m2] for m1, m2 in grid])
    coef = np.linalg.lstsq(a, np.array(list(grid.values())), rcond=None)[0]
    add("C4", "Table 3 mass pairs (70, 90, 120, 145 kg), 1000 m, 100 m/s",
        "falls with leader mass, rises weakly with follower mass",
        {"d_crit/d_leader_mass": round(float(coef[1]), 4), "d_crit/d_follower_mass": round(float(coef[2]), 4)},
        "m/kg", "least-squares plane crit = a + b·m_leader + c·m_follower over the 16 ordered pairs",
        clauses={"falls with the leader's mass": coef[1] < 0, "rises with the follower's mass": coef[2] > 0,
                 "weakly (|c| < |b|)": abs(coef[2]) < abs(coef[1])})
    data["crit_mass"] = grid
    # C5
    light_first, heavy_first = grid[(70.0, 145.0)], grid[(145.0, 70.0)]
    longer = {m2: crit(p.pair_long[(145.0, m2)]) for m2 in (70.0, 90.0)}
    add("C5", "Table 3 mass pairs", "postponing heavy systems, or a longer gap after one, increases the critical distance",
        {"70->145": round(light_first, 2), "145->70": round(heavy_first, 2),
         **{f"145->{m2:g} at {LONGER_INTERVAL:g} s": round(c, 2) for m2, c in longer.items()},
         **{f"145->{m2:g} at {INTERVAL:g} s": round(grid[(145.0, m2)], 2) for m2 in longer}},
        "m", "critical distances of the orders and intervals compared",
        clauses={"heavy last is further apart": light_first > heavy_first,
                 **{f"a longer gap after 145 kg (follower {m2:g} kg)": longer[m2] > grid[(145.0, m2)]
                    for m2 in longer}})
    return claims, data


def inflation_check(run: Run, p: Plan) -> Claim:
    """Check X1 (not a claim of the paper): every Table 2 canopy full while its system is faster than descent.

    Where it fails, the last part of the fill happens at descent speed: a
    constant inflation distance (the paper's law) then takes seconds of falling to cover the rest of
    S_m, and "full inflation" marks the end of the fill geometry, not of the deceleration.
    """
    s, tr = run.summary, run.path()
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
    late = [k for k, m in margins.items() if m <= 0]
    return Claim("X1", "Table 2, every case", "full inflation before steady descent", min(margins.values()), "%",
                 "speed at full inflation above the steady descent speed at that height, smallest margin",
                 "holds" if ok else "does not hold",
                 ("margins: " if ok else f"{len(late)} of {len(margins)} cases finish the fill at descent speed; "
                  "margins: ") + ", ".join(f"{k} {v:+.1f} %" for k, v in margins.items()),
                 {"every case full before steady descent": ok}, [])
