"""One safety answer on two crafted sticks: each criterion says what it should, live and offline, counted apart.

A stick safe by the paper's criterion that breaches at the door, and one whose follower deploys
into its leader: `jump`, the live monitor (real nodes, real DDS) and `analyze` of the recording.
(The helpers are safety.py's; a module of its own, so the suite runs it beside test_safety_answer.)
"""

from conftest import write_params
from safety import FAST, agree, three_ways


def test_a_stick_safe_at_line_stretch_that_breaches_at_the_door(tmp_path):
    cfg = write_params(tmp_path / "door_only.yaml", **FAST, **{"stick.masses": [70.0, 145.0], "stick.interval": 0.4})
    jump, analysis, monitor, summary, _ = three_ways(cfg, tmp_path / "out")
    agree(jump, analysis, monitor)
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
    jump, analysis, monitor, summary, _ = three_ways(cfg, tmp_path / "out")
    agree(jump, analysis, monitor)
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
