"""What `para-sim montecarlo` reports: montecarlo.json (statistics), the per-run table and the figures."""

from __future__ import annotations

import csv
import json
import math
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from para_sim_ros.cluster import criteria
from para_sim_ros.cluster.montecarlo import Study, widest_halfwidth, wilson
from para_sim_ros.errors import ConfigError
from para_sim_ros.physics.parameters import Scenario

#: Per-run table formats.
TABLE_FORMATS = ("parquet", "csv")

#: Largest fraction of a study's runs that may fail (a state that stopped being finite) for its
#: probabilities to stand: the failed runs are left out, so beyond a few they are a biased sample.
MAX_FAILED_FRACTION = 0.01


#: A JSON document (montecarlo.json): values of many types, read by key as the JSON is.
Document = dict[str, Any]


def _write_table(cols: dict[str, np.ndarray], path: Path, fmt: str) -> None:
    """The per-run table as Parquet (pyarrow) or CSV."""
    if fmt == "parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        pq.write_table(pa.table({k: pa.array(v) for k, v in cols.items()}), path)
        return
    names = list(cols)
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(names)
        for row in zip(*(cols[n].tolist() for n in names), strict=True):
            w.writerow(row)


def write(study: Study, scenario: Scenario, out: Path, *, ids: list[str], safety: list[float],
          table_format: str = "parquet", drop_zone: tuple[float, float] | None = None,
          pairs: Sequence[tuple[int, int]] | None = None,
          aircraft: Sequence[tuple[str, str]] = (), release: Mapping[str, Any] | None = None) -> Document:
    """Write every output into `out` (each file whole or not at all); returns montecarlo.json's content.

    release: where the runs dropped from ({from, point, computed, text}: cli montecarlo's --release-from).
    """
    from para_sim_ros import plots

    result = summarize(study, ids=ids, safety=safety, pairs=pairs, aircraft=aircraft)
    out.mkdir(parents=True, exist_ok=True)  # made only now: a refused study leaves no empty directory
    result["scenario"] = {k: v for k, v in scenario.values.items() if not isinstance(v, np.ndarray)}
    if release is not None:
        result["release"] = dict(release)
    b = study.runs
    ok = ~b.failed
    with tempfile.TemporaryDirectory(dir=out, prefix=".montecarlo-") as scratch:
        tmp = Path(scratch)
        name = "runs.parquet" if table_format == "parquet" else "runs.csv"
        _write_table(table(study, ids=ids, pairs=pairs, aircraft=aircraft), tmp / name, table_format)
        labels = [f"{p['leader']}-{p['follower']}" for p in result["pairs"]]
        plots.histogram_figure([(lab, b.crit[ok, c]) for c, lab in enumerate(labels)], tmp / "critical_distance.png",
                               title=f"critical distance at line stretch, {int(ok.sum())} runs", xlabel="m",
                               lines=[(s, f"Eq. 6 S = {s:.2f} m") for s in sorted(set(np.round(safety, 2)))])
        cross = result.get("aircraft_pairs", [])
        series = [(f"{name}: {label}", [p[key] or 0.0 for p in result["pairs"]],
                   [tuple(p[f"{key}_ci95"]) for p in result["pairs"]]) for name, key, label in PROBABILITIES]
        plots.grouped_probability_figure(labels, series, tmp / "p_breach.png", ylabel="probability over the runs",
                                         title="P(a pair fails each criterion), 95 % Wilson intervals")
        if cross:
            plots.probability_figure([f"{a}×{b}" for a, b in (p["aircraft"] for p in cross)],
                                     [p["p_breach"] or 0.0 for p in cross], [tuple(p["p_breach_ci95"]) for p in cross],
                                     tmp / "p_cross.png", ylabel="probability",
                                     title="P(a cross-stick pair closer than Eq. 6) per pair of aircraft (a×b)")
        ells = [[(np.array(j["mean"]), j[f"ellipse_{lev}"], style) for lev, style in (("50", ":"), ("95", "-"))]
                if "ellipse_95" in j else [] for j in result["landing"]]
        dz = (drop_zone[0], drop_zone[1], scenario.heading) if drop_zone is not None else None
        plots.footprint_figure([(jid, b.landing_x[ok, k], b.landing_y[ok, k]) for k, jid in enumerate(ids)], ells,
                               tmp / "footprint.png", title="landing points, 50 % and 95 % ellipses", drop_zone=dz)
        result["files"] = sorted([name, "montecarlo.json", "critical_distance.png", "p_breach.png", "footprint.png",
                                  *(["p_cross.png"] if cross else [])])
        (tmp / "montecarlo.json").write_text(json.dumps(result, indent=2), encoding="utf-8")
        check_outputs(out)
        for f in tmp.iterdir():
            f.replace(out / f.name)
        for fmt in TABLE_FORMATS:  # an earlier study's table in the other format is not this study's
            if f"runs.{fmt}" != name:
                (out / f"runs.{fmt}").unlink(missing_ok=True)
    return result


#: Every file a study writes into its --out.
OUTPUTS = ("montecarlo.json", "runs.parquet", "runs.csv", "critical_distance.png", "p_breach.png", "p_cross.png",
           "footprint.png")
#: The per-pair probabilities of the study, one per criterion (cluster.criteria), the paper's first:
#: (criterion, montecarlo.json key, what it counts).
PROBABILITIES = ((criteria.CRITICAL_DISTANCE, "p_critical_below_eq6", "critical distance < Eq. 6"),
                 (criteria.DEPLOYED_SEPARATION, "p_deployed_below_eq6", "below Eq. 6 from line stretch on"),
                 (criteria.ANY_MOMENT, "p_breach", "below Eq. 6 at any moment"),
                 (criteria.NEAR_CONTACT, "p_contact", "parts in contact"))


def verdict_line(result: Document) -> str:
    """The study's verdict by the paper's criterion: the pair most likely to fail it, and P(any pair fails it)."""
    v = result["verdict"]
    if v["worst_pair"] is None:
        return f"{v['criterion']} (the paper's criterion): no run to judge"
    lo, hi = v["p_worst_ci95"]
    alo, ahi = v["p_any_pair_ci95"]
    return (f"by {v['criterion']} (the paper's criterion): worst pair {v['worst_pair'][0]}-{v['worst_pair'][1]} "
            f"P(critical distance < Eq. 6) = {v['p_worst']:.4f} [{lo:.4f}, {hi:.4f}]; P(any adjacent pair) = "
            f"{v['p_any_pair']:.4f} [{alo:.4f}, {ahi:.4f}] over {result['runs']} runs")


def check_outputs(out: Path) -> None:
    """Refuse an --out where an output's name is taken by something other than a file (it would be half-replaced)."""
    for name in OUTPUTS:
        target = out / name
        if target.exists() and not target.is_file():
            raise ConfigError("--out", f"{target} exists and is not a file: the study's {name} cannot replace it")


def format_summary(result: Document) -> str:
    """The readable summary `para-sim montecarlo` prints."""
    lines = [f"{result['runs']} runs (seed {result['seed']}; {result['failed_runs']} failed)"
             + (", stopped early at the requested half-width" if result["stopped_early"] else "")
             + (", INTERRUPTED: the runs completed so far" if result["interrupted"] else "")
             + (f", {str(result['lost']).upper()}: the runs completed so far" if result.get("lost") else "")
             + ("" if result.get("valid", True) else
                f", NOT VALID: more than {100 * MAX_FAILED_FRACTION:g} % of the runs failed")
             + f" in {result['seconds']:.1f} s"]
    lines.append(verdict_line(result))
    lines.append(f"{'pair':<9} {'Eq.6 m':>7} {'P(crit<S)':>10} {'95 % interval':>17} {'P(dep<S)':>9} "
                 f"{'P(any<S)':>9} {'P(contact)':>10} {'crit 5/50/95 % m':>20}")
    def num(v: object, fmt: str) -> str:  # a probability of no run (every run failed) is shown as "-"
        return "-" if v is None else format(v, fmt)

    for p in result["pairs"]:
        q = p["critical_distance"]
        qs = "/".join("-" if q[k] is None else f"{q[k]:.1f}" for k in ("5", "50", "95"))
        lo, hi = p["p_critical_below_eq6_ci95"]
        lines.append(f"{p['leader']}-{p['follower']:<5} {p['safety_distance']:7.2f} "
                     f"{num(p['p_critical_below_eq6'], '10.4f'):>10} [{lo:.4f}, {hi:.4f}] "
                     f"{num(p['p_deployed_below_eq6'], '9.4f'):>9} {num(p['p_breach'], '9.4f'):>9} "
                     f"{num(p['p_contact'], '10.4f'):>10} {qs:>20}")
    lo, hi = result["p_any_breach_ci95"]
    lines.append(f"P(any pair closer than Eq. 6 at any moment, exit included) = {num(result['p_any_breach'], '.4f')} "
                 f"[{lo:.4f}, {hi:.4f}]")
    for q in result.get("aircraft_pairs", []):
        lo, hi = q["p_breach_ci95"]
        lines.append(f"  across aircraft {q['aircraft'][0]} and {q['aircraft'][1]}: P(a pair closer than Eq. 6) = "
                     f"{num(q['p_breach'], '.4f')} [{lo:.4f}, {hi:.4f}]")
    for j in result["landing"]:
        if "ellipse_95" in j:
            e = j["ellipse_95"]
            lines.append(f"  {j['id']} lands at E {j['mean'][0]:8.1f} N {j['mean'][1]:8.1f} m; 95 % ellipse "
                         f"{e['semi_major']:.1f} × {e['semi_minor']:.1f} m at {e['orientation_deg']:.0f} deg from east")
    return "\n".join(lines)


def ellipse(cov: np.ndarray, p: float) -> dict[str, float]:
    """The probability-p ellipse of a bivariate normal with covariance cov (m²): semi-axes m, orientation.

    r² = −2·ln(1 − p) is the chi-square quantile with two degrees of freedom; orientation_deg is
    the major axis, degrees counter-clockwise from east (REP 103).
    """
    w, v = np.linalg.eigh(cov)
    r2 = -2.0 * math.log(1.0 - p)
    major = v[:, 1]
    return {"semi_major": float(math.sqrt(max(w[1], 0.0) * r2)), "semi_minor": float(math.sqrt(max(w[0], 0.0) * r2)),
            "orientation_deg": float(math.degrees(math.atan2(major[1], major[0])) % 180.0)}


def _quantiles(x: np.ndarray) -> dict[str, float | None]:
    x = x[np.isfinite(x)]
    if not x.size:
        return {"5": None, "50": None, "95": None}
    q = np.percentile(x, [5, 50, 95])
    return {"5": float(q[0]), "50": float(q[1]), "95": float(q[2])}


def summarize(study: Study, *, ids: Sequence[str], safety: Sequence[float], margin: float = 1.0,
              pairs: Sequence[tuple[int, int]] | None = None,
              aircraft: Sequence[tuple[str, str]] = ()) -> Document:
    """montecarlo.json (DESIGN §8 fields) of a study.

    p_breach counts the runs whose pair came closer than margin × its Eq. 6 distance (the
    planner's check asks for its own margin; the study itself for 1). A run in which a pair has
    no value for a criterion (a follower that never stretched its lines, parts never both up) is
    not judged by it, and a run not judged never passes: it counts with the failing ones, and
    each pair says how many there were (``not_judged_runs``). pairs: the report pairs'
    indices into ids (default: adjacent); aircraft: a formation's pairs of aircraft, whose
    P(any cross-stick pair closer than Eq. 6) is ``aircraft_pairs``.
    """
    pairs = [(k, k + 1) for k in range(len(ids) - 1)] if pairs is None else list(pairs)
    b = study.runs
    ok = ~b.failed
    n = int(ok.sum())
    with np.errstate(invalid="ignore"):  # NaN: not judged, so not passed
        below = ~(b.dmin >= margin * b.threshold)
        below_deployed = ~(b.dsep >= margin * b.threshold)
        contact = ~(b.clearance > criteria.CONTACT_MARGIN)
        crit_below = ~(b.crit >= np.asarray(safety, dtype=float)[None, :])
    rows = []
    crit_counts: list[int] = []
    for c, (i, j) in enumerate(pairs):
        k = int(below[ok, c].sum())
        kc = int(crit_below[ok, c].sum())
        kd, kn = int(below_deployed[ok, c].sum()), int(contact[ok, c].sum())
        crit_counts.append(kc)
        rows.append({"leader": ids[i], "follower": ids[j], "safety_distance": float(safety[c]),
                      "p_breach": k / n if n else None, "p_breach_ci95": list(wilson(k, n)),
                      "p_critical_below_eq6": kc / n if n else None, "p_critical_below_eq6_ci95": list(wilson(kc, n)),
                      "critical_distance": _quantiles(b.crit[ok, c]), "min_distance": _quantiles(b.dmin[ok, c]),
                      "clearance": _quantiles(b.clearance[ok, c]),
                      "p_deployed_below_eq6": kd / n if n else None, "p_deployed_below_eq6_ci95": list(wilson(kd, n)),
                      "p_contact": kn / n if n else None, "p_contact_ci95": list(wilson(kn, n)),
                      "order_swapped_runs": int(b.swapped[ok, c].sum()),
                      "not_judged_runs": {name: int(np.isnan(v[ok, c]).sum()) for name, v in (
                          (criteria.CRITICAL_DISTANCE, b.crit), (criteria.DEPLOYED_SEPARATION, b.dsep),
                          (criteria.ANY_MOMENT, b.dmin), (criteria.NEAR_CONTACT, b.clearance))}})
    k_any = int(b.any_breach[ok].sum())
    k_crit = int(crit_below[ok].any(axis=1).sum()) if rows else 0
    p_crit = [kc_ / n if n else 0.0 for kc_ in crit_counts]
    worst = rows[int(np.argmax(p_crit))] if rows else None
    verdict = {"criterion": criteria.CRITICAL_DISTANCE,
               "worst_pair": None if worst is None or not n else [worst["leader"], worst["follower"]],
               "p_worst": None if worst is None else worst["p_critical_below_eq6"],
               "p_worst_ci95": [0.0, 1.0] if worst is None else worst["p_critical_below_eq6_ci95"],
               "p_any_pair": k_crit / n if n else None, "p_any_pair_ci95": list(wilson(k_crit, n))}
    cross = []
    for q, key in enumerate(aircraft):
        kq = int(b.cross_breach[ok, q].sum())
        cross.append({"aircraft": list(key), "p_breach": kq / n if n else None, "p_breach_ci95": list(wilson(kq, n))})
    landing = []
    for j, jid in enumerate(ids):
        xy = np.column_stack([b.landing_x[ok, j], b.landing_y[ok, j]])
        xy = xy[np.isfinite(xy).all(axis=1)]
        entry: Document = {"id": jid, "runs": int(xy.shape[0])}
        if xy.shape[0] >= 3:
            cov = np.cov(xy.T)
            entry.update(mean=xy.mean(axis=0).tolist(), covariance=cov.tolist(),
                         ellipse_50=ellipse(cov, 0.5), ellipse_95=ellipse(cov, 0.95))
        elif xy.shape[0]:
            entry.update(mean=xy.mean(axis=0).tolist())
        landing.append(entry)
    failed = int(b.failed.sum())
    return {"runs": n, "requested_runs": study.requested, "failed_runs": failed, "seed": study.seed,
            "valid": failed <= MAX_FAILED_FRACTION * max(b.size, 1),
            "stopped_early": study.stopped_early, "interrupted": study.interrupted, "lost": study.lost,
            "seconds": study.seconds, "workers": study.workers, "batch": study.batch,
            "verdict": verdict, "pairs": rows, "p_any_breach": k_any / n if n else None,
            "p_any_breach_ci95": list(wilson(k_any, n)),
            **({"aircraft_pairs": cross} if aircraft else {}),
            "widest_halfwidth": widest_halfwidth(b) if n else None, "landing": landing}


def table(study: Study, *, ids: Sequence[str], pairs: Sequence[tuple[int, int]] | None = None,
          aircraft: Sequence[tuple[str, str]] = ()) -> dict[str, np.ndarray]:
    """The per-run table: one row per run, inputs drawn and results (columns named by jumper and pair)."""
    b = study.runs
    cols: dict[str, np.ndarray] = {"run": np.arange(b.start, b.start + b.size), "failed": b.failed,
                                   "any_breach": b.any_breach, "closest_m": b.closest}
    for q, (first, second) in enumerate(aircraft):
        cols[f"breach_{first}_{second}"] = b.cross_breach[:, q]
    pairs = [(k, k + 1) for k in range(len(ids) - 1)] if pairs is None else list(pairs)
    for c, (i, j) in enumerate(pairs):
        tag = f"{ids[i]}_{ids[j]}"
        cols[f"crit_{tag}"], cols[f"dmin_{tag}"], cols[f"breach_{tag}"] = b.crit[:, c], b.dmin[:, c], b.breach[:, c]
        cols[f"clearance_{tag}"], cols[f"swapped_{tag}"] = b.clearance[:, c], b.swapped[:, c]
    for j, jid in enumerate(ids):
        cols[f"exit_{jid}"], cols[f"mass_{jid}"] = b.exit_time[:, j], b.mass[:, j]
        cols[f"x_{jid}"], cols[f"y_{jid}"] = b.landing_x[:, j], b.landing_y[:, j]
        cols[f"tland_{jid}"] = b.landing_time[:, j]
    return cols
