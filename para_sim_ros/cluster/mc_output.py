"""The files of `para-sim montecarlo`: montecarlo.json, the per-run table and the figures."""

from __future__ import annotations

import csv
import json
import tempfile
from pathlib import Path

import numpy as np

from para_sim_ros.cluster.montecarlo import Study, summarize, table
from para_sim_ros.physics.parameters import Scenario

#: Per-run table formats.
TABLE_FORMATS = ("parquet", "csv")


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
          table_format: str = "parquet", drop_zone: tuple[float, float] | None = None) -> dict[str, object]:
    """Write every output into `out` (each file whole or not at all); returns montecarlo.json's content."""
    from para_sim_ros import plots

    result = summarize(study, ids=ids, safety=safety)
    result["scenario"] = {k: v for k, v in scenario.values.items() if not isinstance(v, np.ndarray)}
    b = study.runs
    ok = ~b.failed
    with tempfile.TemporaryDirectory(dir=out, prefix=".montecarlo-") as scratch:
        tmp = Path(scratch)
        name = "runs.parquet" if table_format == "parquet" else "runs.csv"
        _write_table(table(study, ids=ids), tmp / name, table_format)
        labels = [f"{p['leader']}-{p['follower']}" for p in result["pairs"]]
        plots.histogram_figure([(lab, b.crit[ok, c]) for c, lab in enumerate(labels)], tmp / "critical_distance.png",
                               title=f"critical distance at line stretch, {int(ok.sum())} runs", xlabel="m",
                               lines=[(s, f"Eq. 6 S = {s:.2f} m") for s in sorted(set(np.round(safety, 2)))])
        probs = [p["p_breach"] or 0.0 for p in result["pairs"]] + [result["p_any_breach"] or 0.0]
        cis = [tuple(p["p_breach_ci95"]) for p in result["pairs"]] + [tuple(result["p_any_breach_ci95"])]
        plots.probability_figure(labels + ["any"], probs, cis,
                                 tmp / "p_breach.png", title="P(closer than Eq. 6) per adjacent pair",
                                 ylabel="probability")
        ells = [[(np.array(j["mean"]), j[f"ellipse_{lev}"], style) for lev, style in (("50", ":"), ("95", "-"))]
                if "ellipse_95" in j else [] for j in result["landing"]]
        dz = (drop_zone[0], drop_zone[1], scenario.heading) if drop_zone is not None else None
        plots.footprint_figure([(jid, b.landing_x[ok, k], b.landing_y[ok, k]) for k, jid in enumerate(ids)], ells,
                               tmp / "footprint.png", title="landing points, 50 % and 95 % ellipses", drop_zone=dz)
        result["files"] = sorted([name, "montecarlo.json", "critical_distance.png", "p_breach.png", "footprint.png"])
        (tmp / "montecarlo.json").write_text(json.dumps(result, indent=2), encoding="utf-8")
        for f in tmp.iterdir():
            f.replace(out / f.name)
    return result


def format_summary(result: dict[str, object]) -> str:
    """The readable summary `para-sim montecarlo` prints."""
    lines = [f"{result['runs']} runs (seed {result['seed']}; {result['failed_runs']} failed)"
             + (", stopped early at the requested half-width" if result["stopped_early"] else "")
             + (", INTERRUPTED: the runs completed so far" if result["interrupted"] else "")
             + f" in {result['seconds']:.1f} s"]
    lines.append(f"{'pair':<9} {'Eq.6 m':>7} {'P(breach)':>10} {'95 % interval':>17} {'P(crit<S)':>10} "
                 f"{'crit 5/50/95 % m':>20}")
    for p in result["pairs"]:
        q = p["critical_distance"]
        qs = "/".join("-" if q[k] is None else f"{q[k]:.1f}" for k in ("5", "50", "95"))
        lo, hi = p["p_breach_ci95"]
        lines.append(f"{p['leader']}-{p['follower']:<5} {p['safety_distance']:7.2f} {p['p_breach']:10.4f} "
                     f"[{lo:.4f}, {hi:.4f}] {p['p_critical_below_eq6']:10.4f} {qs:>20}")
    lo, hi = result["p_any_breach_ci95"]
    lines.append(f"P(any pair closer than Eq. 6) = {result['p_any_breach']:.4f} [{lo:.4f}, {hi:.4f}]")
    for j in result["landing"]:
        if "ellipse_95" in j:
            e = j["ellipse_95"]
            lines.append(f"  {j['id']} lands at E {j['mean'][0]:8.1f} N {j['mean'][1]:8.1f} m; 95 % ellipse "
                         f"{e['semi_major']:.1f} × {e['semi_minor']:.1f} m at {e['orientation_deg']:.0f} deg from east")
    return "\n".join(lines)
