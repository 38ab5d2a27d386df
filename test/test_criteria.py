"""The safety criteria (cluster/criteria.py): each judged from the ledger's numbers, one verdict, one line."""

import math

import numpy as np
import pytest

from para_sim_ros.cli import jump_result
from para_sim_ros.cluster import criteria
from para_sim_ros.physics.parameters import Scenario

EQ6 = 13.85


def pair(**values):
    row = {"leader": "j01", "follower": "j02", "critical_distance": 15.0, "safety_distance": EQ6,
           "deployed_min_distance": 15.0, "min_distance": 4.0, "clearance": 2.5}
    row.update(values)
    return row


def test_each_criterion_reads_its_own_number_against_its_own_threshold():
    p = pair()
    assert criteria.pair_criteria(p) == {"critical_distance": False, "deployed_separation": False,
                                         "any_moment_separation": True, "near_contact": False}
    assert criteria.judge(pair(critical_distance=EQ6), "critical_distance") is False  # at Eq. 6 is not below it
    assert criteria.judge(pair(critical_distance=math.nextafter(EQ6, 0.0)), "critical_distance") is True
    assert criteria.judge(pair(clearance=0.0), "near_contact") is True  # contact: at the margin
    assert criteria.judge(pair(clearance=0.4), "near_contact", margin=0.5) is True
    assert criteria.judge(pair(critical_distance=None), "critical_distance") is None  # never stretched
    assert criteria.judge(pair(critical_distance=float("nan")), "critical_distance") is None


def test_the_verdict_counts_the_failing_pairs_and_names_the_deepest():
    pairs = [pair(leader="a", follower="b", critical_distance=12.0),
             pair(leader="b", follower="c", critical_distance=9.0),
             pair(leader="c", follower="d", critical_distance=20.0)]
    v = criteria.verdict(pairs)
    assert v == {"criterion": "critical_distance", "safe": False, "pairs": 3, "judged": 3, "failing": 2,
                 "failing_pairs": [["a", "b"], ["b", "c"]], "margin": None,
                 "worst": {"leader": "b", "follower": "c", "value": 9.0, "threshold": EQ6}}
    assert criteria.headline(v) == ("UNSAFE by critical_distance (the paper's criterion): 2 of 3 adjacent pairs "
                                    "fail; worst b-c 9.00 m < 13.85 m")
    safe = criteria.verdict(pairs[2:])
    assert safe["safe"] is True and safe["failing"] == 0 and safe["worst"]["value"] == 20.0
    assert criteria.headline(safe) == ("SAFE by critical_distance (the paper's criterion): all 1 adjacent pairs pass; "
                                       "nearest c-d 20.00 m >= 13.85 m")
    close = criteria.verdict([pair(critical_distance=13.8499)])
    assert criteria.headline(close).endswith("worst j01-j02 13.8499 m < 13.8500 m")


def test_a_pair_that_cannot_be_judged_leaves_no_all_clear():
    v = criteria.verdict([pair(critical_distance=20.0), pair(follower="j03", critical_distance=None)])
    assert v["safe"] is None and v["judged"] == 1 and v["failing"] == 0
    assert criteria.headline(v).startswith("NOT JUDGED")
    assert criteria.verdict([pair(critical_distance=None), pair(critical_distance=5.0)])["safe"] is False
    empty = criteria.verdict([])
    assert empty["safe"] is True and empty["worst"] is None  # one jumper: no pair to fail


def test_moments_unseen_leave_a_pass_unjudged_and_a_failure_standing():
    seen = pair(critical_distance=20.0, deployed_min_distance=9.0)
    unseen = {**seen, criteria.UNSEEN: True}
    assert criteria.pair_criteria(seen)["critical_distance"] is False
    assert criteria.pair_criteria(unseen) == {"critical_distance": None, "deployed_separation": True,
                                              "any_moment_separation": True, "near_contact": None}
    assert criteria.verdict([unseen])["safe"] is None and criteria.verdict([unseen], criterion="near_contact")[
        "safe"] is None
    assert criteria.judge(pair(critical_distance=np.float32(20.0)), "critical_distance") is False  # numpy numbers


def test_every_criterion_is_named_once_with_its_source():
    assert list(criteria.CRITERIA) == ["critical_distance", "deployed_separation", "any_moment_separation",
                                       "near_contact"]
    assert criteria.PRIMARY == "critical_distance" and "§4" in criteria.CRITERIA["critical_distance"].source
    assert all(c.value in criteria.with_criteria([pair()])[0] for c in criteria.CRITERIA.values())


@pytest.mark.parametrize(("masses", "interval", "expected"), [
    # light leader, heavy follower, 0.4 s: safe at line stretch, inside Eq. 6 at the door only
    ([70.0, 145.0], 0.4, {"critical_distance": True, "deployed_separation": True, "any_moment_separation": False,
                          "near_contact": True}),
    # heavy leader, light follower, 0.2 s: the follower deploys into the leader (contact)
    ([145.0, 70.0], 0.2, {"critical_distance": False, "deployed_separation": False, "any_moment_separation": False,
                          "near_contact": False}),
])
def test_jump_judges_a_stick_safe_at_line_stretch_and_one_deploying_into_its_leader(masses, interval, expected):
    sc = Scenario.load(None, {"aircraft.speed": 100.0, "aircraft.altitude": 150.0, "stick.masses": masses,
                              "stick.interval": interval, "stick.queues": 1})
    result, _ = jump_result(sc)
    assert {k: v["safe"] for k, v in result["criteria"].items()} == expected
    assert result["verdict"] == result["criteria"]["critical_distance"]
    p = result["pairs"][0]
    assert p["fails"] == {k: not v for k, v in expected.items()}
    # the deployed separation includes the critical instant: never above the critical distance
    assert p["deployed_min_distance"] <= p["critical_distance"] + 1e-12
    assert p["min_distance"] <= p["deployed_min_distance"] + 1e-12
    if not expected["near_contact"]:
        assert p["deployed_min_distance"] < p["critical_distance"] - 0.1  # still closing after line stretch
