"""cluster/sleepers.py: the compiled flight's sleepers change no result (flown with and without them, to the bit).

The ledger's own tests (test_ledger.py) fly sticks whose canopies part once open; these fly
sticks whose settled canopies meet again, which is when a sleeper must wake.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_ledger import _random_scenario

from para_sim_ros.cluster.flight import fly
from para_sim_ros.cluster.ledger import Ledger
from para_sim_ros.cluster.pairs import PairTracker
from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.physics.engine import Engine
from para_sim_ros.physics.parameters import Scenario
from para_sim_ros.physics.run import simulate


def _drifting_stick(seed: int, n: int) -> tuple[list, tuple, np.ndarray]:
    # A stick whose canopies meet again in steady descent: every other jumper flies in a wind of
    # its own (a crossing wind on two heights), so settled pairs drift into each other's Eq. 6
    # distance long after opening and out again: the compiled flight's sleepers must wake for them.
    rng = np.random.default_rng(seed)
    sc = _random_scenario(rng, n)
    heading = np.radians(sc.heading)  # from north, clockwise: the track (east, north) is (sin, cos)
    back = -rng.uniform(2.0, 5.0)  # m/s along the track: back towards the jumper who left before
    heights = np.array([0.0, 1000.0])
    east = np.array([[0.0, 0.0], [back * np.sin(heading)] * 2])
    north = np.array([[0.0, 0.0], [back * np.cos(heading)] * 2])
    return build_stick(sc), (heights, east, north), (np.arange(n) % 2).astype(np.int64)


@pytest.mark.parametrize("seed", [31, 32, 33])
def test_sleepers_wake_for_canopies_that_meet_in_steady_descent(seed):
    stick, wind, rows = _drifting_stick(seed, 40)
    want = PairTracker(stick)
    simulate(stick, trajectory=False, observers=[want], wind=wind, wind_index=rows)
    got = PairTracker(stick)
    fly(got.ledger, Engine(stick, wind=wind, wind_index=rows), t_max=36_000.0, sleep_from=1)
    late = [b for b in want.breaches() if b.start > 25.0]
    assert late  # pairs that met again long after every canopy had opened
    assert got.breaches() == want.breaches()
    assert [r.as_dict() for r in got.reports()] == [r.as_dict() for r in want.reports()]


def test_sleepers_wake_for_a_report_pair_that_passes_closer_than_it_ever_was():
    # Two doors 20 m apart, 0.8 s between exits: neighbours never come within Eq. 6, but every
    # other jumper drifts back along the track and passes its leader 20 m abeam, far closer than
    # at any earlier sample: only the report pair's closest approach can wake them (the search
    # for Eq. 6 pairs never sees them).
    sc = Scenario.from_values({"stick.masses": [90.0] * 12, "stick.queues": 2, "stick.exit_width": 20.0,
                               "stick.interval": 0.8, "aircraft.speed": 100.0, "aircraft.altitude": 400.0,
                               "aircraft.heading": 0.0})
    stick = build_stick(sc)
    wind = (np.array([0.0, 1000.0]), np.zeros((2, 2)), np.array([[0.0, 0.0], [-4.0, -4.0]]))
    rows = (np.arange(12) % 2).astype(np.int64)
    want = PairTracker(stick)
    simulate(stick, trajectory=False, observers=[want], wind=wind, wind_index=rows)
    got = PairTracker(stick)
    fly(got.ledger, Engine(stick, wind=wind, wind_index=rows), t_max=36_000.0, sleep_from=1)
    assert not want.breaches()
    assert any(r.min_distance < 25.0 and r.min_distance_time > 15.0 for r in want.reports())
    assert got.breaches() == want.breaches()
    assert [r.as_dict() for r in got.reports()] == [r.as_dict() for r in want.reports()]


def test_a_batch_flies_the_same_with_and_without_sleepers():
    # Three drifting sticks side by side in one engine and ledger (runs = 3, each run's sleepers
    # swept on their own): every number the same as with every jumper looked at.
    sticks, east, north, rows = [], [], [], []
    for q, seed in enumerate((31, 32, 33)):
        stick, (heights, e, nn), r = _drifting_stick(seed, 20)
        sticks += stick
        east += list(e)
        north += list(nn)
        rows += list(r + 2 * q)
    wind = (heights, np.array(east), np.array(north))
    report = np.array([(q * 20 + k, q * 20 + k + 1) for q in range(3) for k in range(19)])
    flown = []
    for sleep_from in (1, 10**9):
        led = Ledger(sticks, runs=3, report=report)
        fly(led, Engine(sticks, wind=wind, wind_index=np.array(rows)), t_max=36_000.0, sleep_from=sleep_from)
        flown.append((led.spans(), led.crit.copy(), led.dmin.copy(), led.tmin.copy(), led.cl.copy(), led.cl_t.copy()))
    assert flown[0][0] == flown[1][0] and any(s.start > 25.0 for s in flown[1][0])
    for a, b in zip(flown[0][1:], flown[1][1:], strict=True):
        assert np.array_equal(a, b, equal_nan=True)


def _sweep_round(state, rng, far):
    """One sample's wake() over R = 1 run of jumpers on a line (probes, bounds, asleep and fresh as given)."""
    from para_sim_ros.cluster.sleepers import wake
    from para_sim_ros.physics.dynamics import DESCENDING

    big_j = state["probe"].shape[0]
    asleep, fresh = state["asleep"], state["fresh"]
    awake = np.flatnonzero(~asleep)
    fresh_list = np.flatnonzero(fresh & asleep)
    out = np.empty(big_j, dtype=np.int64)
    count = wake(1.0, 1e-12, big_j, np.ones(1, dtype=np.bool_), np.arange(big_j), awake, fresh_list, asleep,
                 state["rho"], fresh, np.array([int(asleep.sum())]), np.array([state["rho"][asleep].max()]),
                 np.zeros(big_j), state["pos"], np.full(big_j, DESCENDING), np.zeros(big_j), np.zeros(big_j),
                 np.zeros((big_j, 4, 12)), np.empty((0, 2), dtype=np.int64), 0, np.zeros(1), np.array([far]),
                 np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int64), np.zeros(big_j + 1, dtype=np.int64),
                 np.empty(0, dtype=np.int64), np.empty(0), np.empty(0), np.empty(0), np.zeros(1), state["probe"],
                 state["axes"],
                 state["sl_key"], state["sl_idx"], state["sl_count"], state["sl_axis"], out)
    fresh[fresh_list] = False  # as the flight does once the sweep has looked at them
    return out[:count], awake, fresh_list


def test_the_sweep_wakes_every_sleeper_an_awake_or_fresh_jumper_may_reach_with_or_without_its_index():
    # wake()'s guarantee, checked pair by pair over 80 samples of 300 jumpers on a line: a sleeper
    # with a pair of an awake or a fresh jumper that may be within far (each at its probe, within
    # its bound) is woken. The awake move 3-5 m a sample through the sleepers, some fall asleep,
    # some sleepers step: the index (sleepers.py: _sweep_known) carries the sleepers between full
    # sweeps while few are fresh, and most wakes are its.
    rng = np.random.default_rng(7)
    big_j, far = 300, 14.0
    pos = np.zeros((big_j, 3))
    pos[:, 0] = np.sort(rng.uniform(0.0, 20_000.0, big_j))
    pos[:, 1] = rng.uniform(-5.0, 5.0, big_j)
    state = {"pos": pos, "probe": pos.copy(), "rho": rng.uniform(0.5, 3.0, big_j),
             "asleep": rng.random(big_j) < 0.9, "fresh": np.ones(big_j, dtype=np.bool_),
             "axes": np.zeros(1, dtype=np.int64), "sl_key": np.empty(big_j), "sl_idx": np.empty(big_j, dtype=np.int64),
             "sl_count": np.zeros(1, dtype=np.int64), "sl_axis": np.full(1, -1, dtype=np.int64)}
    by_index = 0  # wakes at samples the index served (it grew by exactly the fresh: no full sweep)
    for _ in range(80):
        before = state["asleep"].copy()
        looked = ~before | (state["fresh"] & before)
        probe0 = np.where(before[:, None], state["probe"], state["pos"])  # the awake where they are
        rho0 = np.where(before, state["rho"], 0.0)
        count_was = int(state["sl_count"][0])
        woken, _, fresh_list = _sweep_round(state, rng, far)
        assert set(woken.tolist()) == set(np.flatnonzero(before & ~state["asleep"]).tolist())
        if int(state["sl_count"][0]) == count_was + fresh_list.size:
            by_index += woken.size
        gap = np.linalg.norm(probe0[:, None, :] - probe0[None, :, :], axis=2) - rho0[:, None] - rho0[None, :]
        near = (gap < far) & (looked[:, None] | looked[None, :]) & (before[:, None] | before[None, :])
        np.fill_diagonal(near, False)
        a, b = np.nonzero(near)
        assert not state["asleep"][a].any() and not state["asleep"][b].any()
        # the next sample: the awake move on, a few fall asleep (fresh at their next sample), a few
        # sleepers step (fresh: a new probe and bound)
        awake = np.flatnonzero(~state["asleep"])
        state["pos"][awake, 0] += rng.uniform(3.0, 5.0, awake.size)
        falls = awake[rng.random(awake.size) < 0.02]
        state["asleep"][falls] = True
        state["probe"][falls] = state["pos"][falls]
        state["rho"][falls] = rng.uniform(0.5, 3.0, falls.size)
        state["fresh"][falls] = True
        steps = np.flatnonzero(state["asleep"] & (rng.random(big_j) < 0.005))
        state["probe"][steps, 0] += rng.uniform(-2.0, 2.0, steps.size)
        state["fresh"][steps] = True
        state["pos"][state["asleep"]] = state["probe"][state["asleep"]]
    assert by_index > 100, by_index  # 398 with this seed


def test_sleepers_only_in_long_runs_that_report_few_pairs():
    # flight.sleepy: a 60-jumper stick reporting its neighbours sleeps; the same stick following
    # every pair (a formation's cross-stick pairs, 59 partners a jumper) does not, nor a short stick
    from para_sim_ros.cluster.flight import SLEEP_FROM, SLEEP_PARTNERS, sleepy

    sc = Scenario.from_values({"stick.masses": [90.0] * 60})
    stick = build_stick(sc)
    every = np.array([(a, b) for a in range(60) for b in range(a + 1, 60)])
    assert SLEEP_FROM <= 60 and SLEEP_PARTNERS < 59
    assert sleepy(PairTracker(stick).ledger)
    assert not sleepy(Ledger(stick, report=every))
    assert not sleepy(PairTracker(stick[:SLEEP_FROM - 1]).ledger)
    assert sleepy(PairTracker(stick[:SLEEP_FROM - 1]).ledger, sleep_from=1)
    two = Ledger(stick + stick, runs=2, report=np.array([(k, k + 1) for r in (0, 60) for k in range(r, r + 59)]))
    assert sleepy(two)
