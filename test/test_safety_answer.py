"""One safety answer: `jump`, `analyze` and the live monitor judge a stick the same, by criteria named alike.

Real nodes over real DDS (`para-sim live`), the recording analysed by `para-sim analyze`, the
same stick flown by `para-sim jump`: the critical distance of each adjacent pair to 0.01 m, its
clearance to 0.1 m, the verdict as the same object; summary.md and analysis.md open with it.
"""

import json

import pytest
from conftest import ROOT, run_cli, write_params

DEMO = ROOT / "config" / "two_queue_stick.yaml"
#: Short drops of two jumpers (150 m up, 4 × real time at 50 Hz: 0.08 s of sim a tick).
FAST = {"aircraft.speed": 100.0, "aircraft.altitude": 150.0, "stick.queues": 1, "publish_rate_hz": 50.0,
        "real_time_factor": 4.0}


def _three_ways(config, out):
    """(jump --json, analysis.json, the monitor's status at exit, summary.md, analysis.md) of one stick."""
    r = run_cli("jump", "--config", str(config), "--json")
    assert r.returncode == 0, r.stderr
    jump = json.loads(r.stdout)
    r = run_cli("live", "--config", str(config), "--out", str(out))
    assert r.returncode == 0, r.stdout + r.stderr
    bag = out / config.stem
    r = run_cli("analyze", str(bag), "--out", str(out / "analysis"))
    assert r.returncode == 0, r.stdout + r.stderr
    analysis = json.loads((out / "analysis" / "analysis.json").read_text())
    monitor = json.loads((out / "logs" / "monitor.json").read_text())
    return jump, analysis, monitor, (out / "summary.md").read_text(), (out / "analysis" / "analysis.md").read_text()


def _agree(jump, analysis, monitor):
    # live and offline: one object; jump's (on the engine's finer samples) the same statement, its worst
    # pair's number to 0.01 m (0.1 m for the nearest parts)
    assert analysis["verdict"] == monitor["verdict"] and analysis["criteria"] == monitor["criteria"]
    assert jump["verdict"] == jump["criteria"]["critical_distance"]
    for name, v in jump["criteria"].items():
        w = analysis["criteria"][name]
        assert {**v, "worst": None} == {**w, "worst": None}, name
        assert (v["worst"]["leader"], v["worst"]["follower"]) == (w["worst"]["leader"], w["worst"]["follower"])
        assert v["worst"]["threshold"] == w["worst"]["threshold"]
        assert v["worst"]["value"] == pytest.approx(w["worst"]["value"], abs=0.1 if name == "near_contact" else 0.01)
    assert len(jump["pairs"]) == len(analysis["pairs"]) == len(monitor["pairs"])
    for j, a, m in zip(jump["pairs"], analysis["pairs"], monitor["pairs"], strict=True):
        assert (j["leader"], j["follower"]) == (a["leader"], a["follower"]) == (m["leader"], m["follower"])
        assert a["critical_distance"] == pytest.approx(j["critical_distance"], abs=0.01)
        assert a["clearance"] == pytest.approx(j["clearance"], abs=0.1)
        # live and offline read the same messages into the same ledger: the same numbers
        for key in ("critical_distance", "critical_time", "deployed_min_distance", "min_distance", "clearance"):
            assert m[key] == a[key], key
        assert j["fails"] == a["fails"] == m["fails"]


def test_the_demo_stick_gets_one_answer_from_jump_analyze_and_the_live_monitor(tmp_path):
    jump, analysis, monitor, summary, page = _three_ways(DEMO, tmp_path / "out")
    _agree(jump, analysis, monitor)
    v = jump["verdict"]
    assert v["criterion"] == "critical_distance" and v["safe"] is False and v["failing"] == 4
    assert ["j03", "j04"] not in v["failing_pairs"]  # 15.19 m at line stretch: safe by the paper
    first = next(line for line in summary.splitlines()[1:] if line.strip())
    assert first.startswith("**UNSAFE by critical_distance") and "4 of 5 adjacent pairs fail" in first
    assert page.splitlines()[2].startswith("**UNSAFE by critical_distance")
    # the parts as the simulator had them: never the deploying segment drawn at full length
    assert analysis["parts"] == "recorded"
    assert min(p["clearance"] for p in analysis["pairs"]) > 2.5


def test_a_stick_safe_at_line_stretch_that_breaches_at_the_door(tmp_path):
    cfg = write_params(tmp_path / "door_only.yaml", **FAST, **{"stick.masses": [70.0, 145.0], "stick.interval": 0.4})
    jump, analysis, monitor, summary, _ = _three_ways(cfg, tmp_path / "out")
    _agree(jump, analysis, monitor)
    assert {k: v["safe"] for k, v in jump["criteria"].items()} == {
        "critical_distance": True, "deployed_separation": True, "any_moment_separation": False, "near_contact": True}
    assert summary.splitlines()[2].startswith("**SAFE by critical_distance")
    kinds = _kinds(summary)
    assert kinds["critical_distance"]["failing"] == "0 of 1" and kinds["critical_distance"]["live"].startswith("0 of 1")
    assert kinds["deployed_separation"]["live"].startswith("0 ticks")  # inside Eq. 6 only before line stretch
    assert kinds["any_moment_separation"]["failing"] == "1 of 1"
    assert not kinds["any_moment_separation"]["live"].startswith("0 ticks")
    assert kinds["near_contact"]["live"] == "0 pairs"
    assert monitor["stats"]["critical_unsafe"] == 0 and monitor["stats"]["critical_safe"] == 1


def test_a_follower_deploying_into_its_leader_fails_every_criterion_live_and_offline(tmp_path):
    cfg = write_params(tmp_path / "into_leader.yaml", **FAST, **{"stick.masses": [145.0, 70.0],
                                                                 "stick.interval": 0.2})
    jump, analysis, monitor, summary, _ = _three_ways(cfg, tmp_path / "out")
    _agree(jump, analysis, monitor)
    assert all(v["safe"] is False for v in jump["criteria"].values())
    assert summary.splitlines()[2].startswith("**UNSAFE by critical_distance")
    kinds = _kinds(summary)
    assert kinds["critical_distance"]["live"].startswith("1 of 1")
    assert not kinds["deployed_separation"]["live"].startswith("0 ticks")  # still closing with its lines out
    assert kinds["near_contact"]["failing"] == "1 of 1" and kinds["near_contact"]["live"] == "1 pairs"
    assert monitor["stats"]["critical_unsafe"] == 1 and monitor["stats"]["clearance_warnings"] >= 1


def _kinds(summary):
    """summary.md's warnings by kind: {criterion: {failing, live}}."""
    out = {}
    for line in summary.splitlines():
        if line.startswith("| ") and "(`" in line and line.count("|") == 5:
            cells = [c.strip() for c in line.strip("|").split("|")]
            name = cells[0].split("(`")[1].split("`)")[0]
            out[name] = {"level": cells[1], "failing": cells[2], "live": cells[3]}
    return out
