"""`para-sim reproduce`: every claim id, the paper's signs, files written whole."""

import json
import os

import pytest
from conftest import run_cli

CLAIM_IDS = ["V1", "V2", "S1", "S2", "S3", "S4", "S5", "S6", "S7", "C1", "C2", "C3", "C4", "C5", "X1"]


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    r = run_cli("reproduce", "--out", str(out))
    assert r.returncode == 0, r.stderr
    return out, {c["id"]: c for c in json.loads((out / "claims.json").read_text())}, r


def test_every_claim_has_an_entry_with_the_required_fields(reproduced):
    _, claims, _ = reproduced
    assert list(claims) == CLAIM_IDS
    for c in claims.values():
        assert {"paper", "model", "unit", "definition", "verdict"} <= set(c)
        assert c["verdict"] in {"reproduced", "calibrated", "trend-only", "not-reproduced"}
        assert c["definition"]


def test_c1_exact_and_signs_as_in_the_paper(reproduced):
    _, c, _ = reproduced
    assert c["C1"]["model"] == 13.85
    assert c["S2"]["model"] > 0 and c["S3"]["model"] > 0  # higher is faster and further
    assert c["S4"]["model"]["deployment"] < 0 and c["S4"]["model"]["inflation"] < 0
    assert c["S5"]["model"] is not None and 0.3 < c["S5"]["model"] < 3.0
    assert c["S6"]["model"] > 0
    s7 = c["S7"]["model"]
    assert s7["faster_before_inflation"] and s7["inflates_sooner"] and s7["higher_steady_speed"] and s7["horizontal"] > 0
    assert c["C2"]["model"] > 0  # critical distance grows as altitude falls
    # The paper: safe above about 100 m/s; with the 13.85 m deployed length the crossing is past
    # 120 m/s (extrapolated from the straight line): the sign holds, the magnitude is 26 % off.
    assert 100.0 < c["C3"]["model"] < 140.0 and "extrapolated" in c["C3"]["note"]
    assert c["C4"]["model"]["d_crit/d_leader_mass"] < 0 < c["C4"]["model"]["d_crit/d_follower_mass"]
    c5 = c["C5"]["model"]
    assert c5["70->145"] > c5["145->70"] and c5["145->70 at 0.5 s"] > c5["145->70 at 0.4 s"]
    for key in ("V1", "S1", "C1", "C2", "C4", "C5", "X1"):
        assert c[key]["verdict"] == "reproduced", key
    for key in ("V2", "S4", "S5"):  # the Eq. 5 calibration's targets
        assert c[key]["verdict"] == "calibrated", key
    assert all(v["verdict"] != "not-reproduced" for v in c.values())
    # issue 9: S1 within 0.3 ± 0.05 s at every altitude; S4 within 25 % of the paper; V2 within 7.8 %.
    assert all(abs(t - 0.3) <= 0.05 for t in c["S1"]["model"].values())
    assert abs(c["S4"]["model"]["inflation"] / -42.7 - 1.0) < 0.25
    assert abs(c["V2"]["model"] / 22.9 - 1.0) < 0.078
    assert c["X1"]["model"] > 0.0  # every Table 2 canopy full before its system's steady descent
    assert "beyond 25 %" in c["S5"]["note"] and "steady descent" in c["S5"]["note"]  # the reason, stated


def test_report_and_figures(reproduced):
    out, claims, r = reproduced
    report = (out / "report.md").read_text()
    for cid in CLAIM_IDS:
        assert f"| {cid} |" in report
    figs = sorted(p.name for p in out.glob("fig*.png"))
    assert [f[:5] for f in figs] == ["fig03", "fig04", "fig05", "fig06", "fig07", "fig08", "fig09", "fig10",
                                     "fig12", "fig13", "fig14", "fig15"]
    for f in figs:
        assert f"]({f})" in report
        assert (out / f).read_bytes()[:4] == b"\x89PNG"
    assert "Eq. 6" in report and "parachute.fill_constant" in report
    assert "## Calibration of Eq. 5" in report and "| V2 | 22.9 |" in report
    fit = json.loads((out / "calibration.json").read_text())
    assert set(fit["residuals"]) == {"V2", "S4", "S5", "n"} and fit["late_cases"] == 0
    assert "calibration residuals" in r.stdout
    assert "reproduce [" in r.stderr and "100.0 %" in r.stderr  # progress bar
    assert not [p for p in out.iterdir() if p.name.startswith(".")]


def test_unwritable_output_dir_exits_2_before_running(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    os.chmod(locked, 0o500)
    try:
        target = locked / "sub"
        r = run_cli("reproduce", "--out", str(target))
        if os.geteuid() == 0:  # root writes anywhere; use a path under a file instead
            blocker = tmp_path / "file"
            blocker.write_text("x")
            r = run_cli("reproduce", "--out", str(blocker / "sub"))
        assert r.returncode == 2 and "--out" in r.stderr
        assert len(r.stderr.strip().splitlines()) == 1
    finally:
        os.chmod(locked, 0o700)


def test_reproduce_unknown_option_exits_2():
    r = run_cli("reproduce", "--fast")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
