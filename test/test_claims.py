"""CLAIMS.md's verdict rule at its edges (studies.claims.rule_verdict), without running a case."""

import math

import pytest

from para_sim_ros.studies.claims import MAGNITUDE_WINDOW, claim, rule_verdict, within_window


def _verdict(*, clauses=None, magnitudes=(), calibrated=False):
    return rule_verdict(clauses=clauses or {}, magnitudes=magnitudes, calibrated=calibrated)


@pytest.mark.parametrize(("model", "inside"), [(0.225, True), (0.375, True), (0.3, True), (0.2249, False),
                                               (0.3751, False), (0.21, False), (float("nan"), False)])
def test_the_window_is_25_percent_around_the_papers_number(model, inside):
    # S1's "about 0.3 s" means 0.225-0.375 s: 0.21 s (a ±33 % window) is outside.
    assert within_window(0.3, model) is inside
    assert _verdict(magnitudes=[("t", 0.3, model)]) == ("reproduced" if inside else "trend-only")


def test_negative_papers_numbers_use_their_magnitude():
    assert MAGNITUDE_WINDOW == 0.25
    assert within_window(-42.7, -42.7 * 1.25) and within_window(-42.7, -42.7 * 0.75)
    assert not within_window(-42.7, -19.5) and not within_window(-42.7, 10.0)


def test_a_failed_clause_is_not_reproduced_whatever_the_magnitudes_or_calibration():
    ok = [("x", 1.0, 1.0)]
    assert _verdict(clauses={"sign": False}, magnitudes=ok) == "not-reproduced"
    assert _verdict(clauses={"sign": True, "reverses order": False}, magnitudes=ok, calibrated=True) == "not-reproduced"


def test_calibrated_only_where_a_constant_was_fitted_to_the_claim():
    far = [("v", 22.9, 40.0)]
    assert _verdict(clauses={"grows": True}, magnitudes=far, calibrated=True) == "calibrated"
    assert _verdict(clauses={"grows": True}, magnitudes=far) == "trend-only"
    # every magnitude of a claim counts: one outside makes it trend-only
    assert _verdict(magnitudes=[("a", -53.3, -51.2), ("b", -42.7, -19.5)]) == "trend-only"
    assert _verdict(magnitudes=[("a", -53.3, -51.2), ("b", -42.7, -50.0)]) == "reproduced"


def test_a_claim_with_only_clauses_is_reproduced_when_they_hold():
    assert _verdict(clauses={"falls": True, "rises": True}) == "reproduced"


def test_claim_carries_the_evidence_its_verdict_came_from():
    c = claim("S5", "Table 2", 1.0, 0.84, "s", "reversal", clauses={"reverses": True},
              magnitudes=[("reversal time", 1.0, 0.84)], calibrated=("V2",))
    assert c.verdict == "reproduced" and c.clauses == {"reverses": True}
    assert c.magnitudes == [("reversal time", 1.0, 0.84)]
    v2 = claim("V2", "C-9", 22.9, 22.9, "m/s", "full", clauses={"grows": True},
               magnitudes=[("v", 22.9, 22.9)], calibrated=("V2",))
    assert v2.verdict == "calibrated"
    assert math.isclose(v2.magnitudes[0][2], 22.9)
