"""ros/missed_ticks.py: the monitor's coverage of the ticks the simulator announced."""

from __future__ import annotations

from para_sim_ros.ros.missed_ticks import MissedTicks


def test_ticks_passed_over_are_missed_in_spans_and_evaluated_ones_are_not():
    m = MissedTicks()
    for stamp in (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6):
        m.announce(stamp)
    assert m.account(0.0) == 0  # evaluated: not missed
    assert m.account(0.3) == 2  # 0.1 and 0.2 never evaluated: one span
    assert m.account(0.4) == 0
    assert m.account(0.6 + 1e-12) == 1  # 0.5 missed; 0.6 is the same tick within a nanosecond
    assert m.missed_spans == [[0.1, 0.2], [0.5, 0.5]]
    assert m.spans() == ["0.100-0.200", "0.500-0.500"] and m.spans_text() == "0.100-0.200,0.500-0.500"
    assert not m.announced


def test_at_the_end_every_tick_still_announced_is_missed_and_joins_a_span_in_progress():
    m = MissedTicks()
    for stamp in (1.0, 1.1, 1.2):
        m.announce(stamp)
    assert m.account(1.1) == 1 and m.missed_spans == [[1.0, 1.0]]
    m.announce(1.3)
    assert m.account(None) == 2  # the drop ended (or went back in time): 1.2 and 1.3 never evaluated
    assert m.missed_spans == [[1.0, 1.0], [1.2, 1.3]]
    assert m.account(None) == 0 and m.spans_text() == "1.000-1.000,1.200-1.300"
    assert MissedTicks().spans_text() == ""
