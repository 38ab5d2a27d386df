"""Helpers of the one-safety-answer tests (test_safety_answer, test_safety_sticks): a stick three ways, compared."""

import json

import pytest
from conftest import run_cli

#: Short drops of two jumpers (150 m up, 4 × real time at 50 Hz: 0.08 s of sim a tick).
FAST = {"aircraft.speed": 100.0, "aircraft.altitude": 150.0, "stick.queues": 1, "publish_rate_hz": 50.0,
        "real_time_factor": 4.0}


def three_ways(config, out):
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


def agree(jump, analysis, monitor):
    """Live and offline give one object; jump's (the engine's finer samples) the same statement.

    Its worst pair's number to 0.01 m (0.1 m for the nearest parts); each adjacent pair's critical
    distance to 0.01 m and clearance to 0.1 m; the monitor's numbers are analyze's exactly.
    """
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
