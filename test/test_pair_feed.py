"""ros/pair_feed.py: the monitor's ticks fed to the ledger once whole, as the replay of a recording feeds it."""

import numpy as np
import pytest

from para_sim_ros.analysis.playback import recorded_parts
from para_sim_ros.cluster import criteria
from para_sim_ros.cluster.pairs import PairTracker, stick_pairs
from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.physics.engine import Engine
from para_sim_ros.physics.parameters import Scenario
from para_sim_ros.physics.run import Sample
from para_sim_ros.ros.pair_feed import PairFeed


@pytest.fixture(scope="module")
def flown():
    """A three-jumper stick stepped as the simulator steps it: its ticks as it publishes them."""
    sc = Scenario.load(None, {"aircraft.speed": 100.0, "aircraft.altitude": 120.0, "stick.masses": [90.0, 120.0, 70.0],
                              "stick.queues": 2, "stick.interval": 0.4})
    systems = build_stick(sc)
    engine = Engine(systems, dt=sc.dt, dt_descent=sc.dt_descent)
    lines = np.array([s.parachute.system_length for s in systems])
    ticks, cursor, k = [], 0, 0
    while not engine.done:
        t = round(0.05 * k, 9)
        if k:
            engine.advance_to(t)
        parts = engine.parts()
        phase = engine.phase.copy()
        pos, vel, direction = engine.position().T.copy(), engine.velocity().T.copy(), engine.path_direction().T.copy()
        drawn = recorded_parts(lines, pos, direction, phase, parts.segment, parts.radius)
        ticks.append((t, pos, direction, phase, vel, drawn, list(engine.events[cursor:])))
        cursor, k = len(engine.events), k + 1
    return systems, ticks


def _reference(systems, ticks):
    """The ledger fed every tick directly, in order (what the replay of a whole recording does)."""
    tracker = PairTracker(systems, report_pairs=stick_pairs(systems), breach_pairs=[])
    for t, pos, _, phase, vel, parts, events in ticks:
        tracker.update(Sample(t, pos, vel, phase, tuple(sorted(events, key=lambda e: e.time)), parts))
    return [p.as_dict() for p in tracker.reports()]


def _feed(systems, ticks, *, lose_twist_at=None, miss=()):
    feed = PairFeed(systems)
    for k, (t, pos, direction, phase, vel, parts, events) in enumerate(ticks):
        feed.add_events(events)  # the tick's events come first (they are stamped with it)
        if k in miss:
            continue  # never evaluated: the next evaluated tick follows a gap
        feed.add_deployment(t, parts.segment, parts.radius)  # may come before the tick is evaluated
        feed.add_tick(t, pos, direction, phase, after_gap=(k - 1) in miss)
        if k != lose_twist_at:
            feed.add_twists(t, vel)
        feed.feed()
    return feed


def test_whole_ticks_give_the_numbers_of_the_ledger_fed_in_order(flown):
    systems, ticks = flown
    feed = _feed(systems, ticks)
    replay = _reference(systems, ticks)
    got = feed.pairs()
    assert len(got) == 2 and feed.dropped == 0 and not feed.gaps
    for a, b in zip(got, replay, strict=True):
        for key in ("critical_distance", "critical_time", "deployed_min_distance", "min_distance", "clearance"):
            assert a[key] == b[key], key
        assert a["critical_distance"] is not None and a["clearance"] > 0.0
    assert criteria.verdict(got) == criteria.verdict(criteria.with_criteria(replay))
    assert not feed.twists and not feed.parts and not feed.waiting  # nothing left behind


def test_a_lost_twist_is_dropped_once_a_later_tick_is_whole_and_nothing_unseen_passes(flown):
    systems, ticks = flown
    feed = _feed(systems, ticks, lose_twist_at=len(ticks) // 2)
    assert feed.dropped == 1 and len(feed.gaps) == 1 and not feed.waiting
    for p in feed.pairs():
        assert p[criteria.UNSEEN] is True
        assert all(v is not False for v in p["fails"].values())  # a pass over moments unseen is no pass
    assert criteria.verdict(feed.pairs())["safe"] is not True


def test_a_critical_instant_among_missed_ticks_is_not_judged(flown):
    systems, ticks = flown
    times = np.array([tk[0] for tk in ticks])
    t2 = next(e.time for tk in ticks for e in tk[6] if e.jumper == 1 and int(e.phase) == 2)  # j02's line stretch
    k = int(np.searchsorted(times, t2))  # the first tick at or after it
    feed = _feed(systems, ticks, miss={k - 1, k})
    first = feed.pairs()[0]
    assert first["critical_distance"] is None and first["fails"]["critical_distance"] is None
    row = feed.critical(0)
    assert row["unjudged"] and row["critical_time"] == pytest.approx(t2)
    assert feed.critical(1)["unjudged"] is False  # j02-j03's line stretch was seen
