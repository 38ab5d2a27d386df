"""`para-sim reproduce`: the paper's validation and parametric studies, figures, claims and report."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from para_sim_ros.errors import ConfigError


def cmd_reproduce(args: argparse.Namespace) -> int:
    """`para-sim reproduce`: the paper's validation and studies, figures, claims.json, report.md."""
    import tempfile

    from para_sim_ros.fileio import check_writable_dir
    from para_sim_ros.progress import Progress
    from para_sim_ros.studies.reproduce import reproduce

    out = check_writable_dir(args.out, field="--out")
    try:
        out.mkdir(parents=True, exist_ok=True)  # nothing to refuse after this: reproduce takes no other input
    except OSError as exc:
        raise ConfigError("--out", f"output directory {out} cannot be made ({exc.strerror})") from None
    # Everything is written into a scratch folder and moved in at the end: nothing half-written.
    with tempfile.TemporaryDirectory(dir=out, prefix=".reproduce-") as scratch:
        by_profile = reproduce(Path(scratch), model=args.model, progress=Progress("reproduce"))
        _remove_other_layout(out, both=args.model == "both")
        for f in Path(scratch).iterdir():
            if f.is_dir() and (out / f.name).is_dir():
                for g in f.iterdir():
                    g.replace(out / f.name / g.name)
            else:
                f.replace(out / f.name)
    for name, claims in by_profile.items():
        print(f"{name} profile:")
        width = max(len(c.id) for c in claims)
        for c in claims:
            print(f"  {c.id:<{width}}  {c.verdict:<15} paper {c.paper}  model {c.model} {c.unit}")
        where = out / name if len(by_profile) > 1 else out
        fit = json.loads((where / "calibration.json").read_text())
        print(f"  calibration: {', '.join(fit['consumed_claims']) or 'nothing'} consumed; "
              + (", ".join(f"{k} = {v:g}" for k, v in fit["fitted"].items()) or "no constant fitted"))
    print(f"wrote {out / 'report.md'}, the claims, checks and calibration JSON and the figures")
    return 0


#: The files `reproduce` writes per profile (in --out for one profile, in --out/<profile>/ for both).
REPRODUCE_FILES = ("claims.json", "checks.json", "calibration.json")


def _remove_other_layout(out: Path, *, both: bool) -> None:
    """An earlier run's files of the other layout, which would sit beside this run's as if they were its."""
    from para_sim_ros.physics.profiles import PROFILES

    dirs = [out] if both else [out / p for p in PROFILES]
    for d in dirs:
        for name in REPRODUCE_FILES:
            if (d / name).is_file():
                (d / name).unlink()
        if d != out and d.is_dir() and not any(d.iterdir()):
            d.rmdir()
