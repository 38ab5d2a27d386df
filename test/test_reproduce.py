"""`para-sim reproduce`: every claim id, the paper's signs, files written whole."""

import json
import os

import pytest
from conftest import run_cli

CLAIM_IDS = ["V1", "V2", "S1", "S2", "S3", "S4", "S5", "S6", "S7", "C1", "C2", "C3", "C4", "C5"]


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
        assert c["verdict"] in {"reproduced", "trend-only", "not-reproduced"}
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
    assert 90.0 < c["C3"]["model"] < 120.0  # safe above about 100 m/s
    assert c["C4"]["model"]["d_crit/d_leader_mass"] < 0 < c["C4"]["model"]["d_crit/d_follower_mass"]
    c5 = c["C5"]["model"]
    assert c5["70->145"] > c5["145->70"] and c5["145->70 at 0.5 s"] > c5["145->70 at 0.4 s"]
    for key in ("V1", "V2", "S1", "C1", "C2", "C3", "C4", "C5"):
        assert c[key]["verdict"] == "reproduced", key
    assert all(v["verdict"] != "not-reproduced" for v in c.values())


def test_report_and_figures(reproduced):
    out, claims, r = reproduced
    report = (out / "report.md").read_text()
    for cid in CLAIM_IDS:
        assert f"| {cid} |" in report
    figs = sorted(p.name for p in out.glob("fig*.png"))
    assert [f[:5] for f in figs] == ["fig03", "fig04", "fig05", "fig06", "fig07", "fig08", "fig09", "fig10",
                                     "fig12", "fig13", "fig14"]
    for f in figs:
        assert f"]({f})" in report
        assert (out / f).read_bytes()[:4] == b"\x89PNG"
    assert "Eq. 6" in report and "parachute.fill_constant" in report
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
