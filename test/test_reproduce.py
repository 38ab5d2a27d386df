"""`para-sim reproduce`: every claim id, the paper's signs, files written whole."""

import json
import os

import pytest
from conftest import run_cli

CLAIM_IDS = ["V1", "V2", "S1", "S2", "S3", "S4", "S5", "S6", "S7", "C1", "C2", "C3", "C4", "C5"]
PROFILES = ("paper", "fill_time")


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    # --model both, into a directory that does not exist yet (it is made once the input is good)
    out = tmp_path_factory.mktemp("reproduce") / "new" / "dir"
    r = run_cli("reproduce", "--model", "both", "--out", str(out))
    assert r.returncode == 0, r.stderr
    claims = {p: {c["id"]: c for c in json.loads((out / p / "claims.json").read_text())} for p in PROFILES}
    return out, claims, r


def test_every_claim_has_an_entry_with_the_required_fields(reproduced):
    out, by_profile, _ = reproduced
    for claims in by_profile.values():
        assert list(claims) == CLAIM_IDS
        for c in claims.values():
            assert {"paper", "model", "unit", "definition", "verdict", "clauses", "magnitudes"} <= set(c)
            assert c["verdict"] in {"reproduced", "calibrated", "trend-only", "not-reproduced"}
            assert c["definition"]


def test_every_verdict_is_the_rule_applied_to_the_numbers_in_claims_json(reproduced):
    # Re-derived here from CLAIMS.md's rule, independently of studies.claims: a failed clause is
    # not-reproduced; a claim calibration.json says was consumed is calibrated; then every
    # magnitude within 25 % of the paper's is reproduced, else trend-only.
    out, by_profile, _ = reproduced
    for profile, claims in by_profile.items():
        consumed = set(json.loads((out / profile / "calibration.json").read_text())["consumed_claims"])
        for cid, c in claims.items():
            if not all(c["clauses"].values()):
                want = "not-reproduced"
            elif cid in consumed:
                want = "calibrated"
            elif all(abs(m - p) <= 0.25 * abs(p) for _, p, m in c["magnitudes"]):
                want = "reproduced"
            else:
                want = "trend-only"
            assert c["verdict"] == want, (profile, cid)
    assert set(json.loads((out / "paper" / "calibration.json").read_text())["consumed_claims"]) == {"V2"}
    assert json.loads((out / "fill_time" / "calibration.json").read_text())["consumed_claims"] == []


def test_the_paper_profile_shows_what_issue_18_asks(reproduced):
    _, by_profile, _ = reproduced
    c = by_profile["paper"]
    assert abs(c["V2"]["model"] / 22.9 - 1.0) < 0.078  # the paper's own error
    assert 100.0 < c["C3"]["model"] <= 120.0  # the 13.85 m crossing between the flown 100 and 120 m/s
    assert "extrapolated" not in c["C3"]["note"]
    for key in ("C1", "C2", "C4", "C5", "S1", "V1", "S5"):
        assert c[key]["verdict"] == "reproduced", key
    assert c["V2"]["verdict"] == "calibrated"
    assert all(abs(t - 0.3) <= 0.075 for t in c["S1"]["model"].values())  # line stretch 0.3 ± 0.075 s, 1-4 km
    assert c["C1"]["model"] == 13.85
    # every clause of S7 holds, the reversal among them
    assert all(c["S7"]["clauses"].values()) and c["S7"]["model"]["order_reverses_at_s"] > 0


def test_signs_as_in_the_paper_in_both_profiles(reproduced):
    _, by_profile, _ = reproduced
    for c in by_profile.values():
        assert c["S2"]["model"] > 0 and c["S3"]["model"] > 0  # higher is faster and further
        assert c["S4"]["model"]["deployment"] < 0 and c["S4"]["model"]["inflation"] < 0
        assert c["S6"]["model"] > 0
        assert c["C2"]["model"] > 0  # critical distance grows as altitude falls
        assert c["C4"]["model"]["d_crit/d_leader_mass"] < 0 < c["C4"]["model"]["d_crit/d_follower_mass"]
        c5 = c["C5"]["model"]
        assert c5["70->145"] > c5["145->70"] and c5["145->70 at 0.5 s"] > c5["145->70 at 0.4 s"]
        assert all(v["verdict"] != "not-reproduced" for v in c.values())
    # The time law's inflation time scales as 1/v_s: S4 moves only with the line-stretch speeds.
    assert by_profile["fill_time"]["S4"]["model"]["inflation"] == pytest.approx(-50.0, abs=1.0)


def test_report_figures_and_checks(reproduced):
    out, claims, r = reproduced
    report = (out / "report.md").read_text()
    for cid in CLAIM_IDS:
        assert f"| {cid} |" in report
    assert "| paper model | paper verdict | fill_time model | fill_time verdict |" in report
    figs = sorted(p.name for p in out.glob("fig*.png"))
    assert [f[:5] for f in figs] == ["fig03", "fig04", "fig05", "fig06", "fig07", "fig08", "fig09", "fig10",
                                     "fig12", "fig13", "fig14", "fig15"]
    for f in figs:
        assert f"]({f})" in report
        assert (out / f).read_bytes()[:4] == b"\x89PNG"
    assert "Eq. 6" in report and "parachute.fill_constant" in report
    assert "### Calibration (paper profile)" in report and "Nothing fitted" in report
    for p in PROFILES:  # X1 is reported apart from the claims, with what it means
        checks = json.loads((out / p / "checks.json").read_text())
        assert [c["id"] for c in checks] == ["X1"] and checks[0]["verdict"] in {"holds", "does not hold"}
    assert "Checks that are not the paper's claims" in report
    assert "paper profile:" in r.stdout and "fill_time profile:" in r.stdout
    assert "reproduce [" in r.stderr and "100.0 %" in r.stderr  # progress bar
    assert not [p for p in out.iterdir() if p.name.startswith(".")]


def test_one_profile_writes_its_files_in_the_output_dir(tmp_path):
    for p in PROFILES:  # an earlier --model both's files: not left beside this run's as if they were its
        (tmp_path / p).mkdir()
        (tmp_path / p / "claims.json").write_text("[]")
    r = run_cli("reproduce", "--model", "fill_time", "--out", str(tmp_path))
    assert not any((tmp_path / p).exists() for p in PROFILES)
    assert r.returncode == 0, r.stderr
    claims = json.loads((tmp_path / "claims.json").read_text())
    assert [c["id"] for c in claims] == CLAIM_IDS
    assert json.loads((tmp_path / "calibration.json").read_text())["profile"] == "fill_time"
    assert "| fill_time model | fill_time verdict |" in (tmp_path / "report.md").read_text()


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


def test_reproduce_unknown_model_exits_2():
    r = run_cli("reproduce", "--model", "exact")
    assert r.returncode == 2 and "--model" in r.stderr and len(r.stderr.strip().splitlines()) == 1
