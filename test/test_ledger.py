"""The pair ledger against an independent brute-force oracle (numpy over every pair), and its definitions.

The oracle evaluates every pair at every sample of a recorded trajectory and at every exit
instant between samples (the other jumper placed by the trajectory's own Hermite), and finds
the spans below Eq. 6 by linear crossings between a pair's evaluations: the ledger's rules,
written a second time without its neighbour search, its active window or its compiled code.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from para_sim_ros.cluster.dispersion import Dispersion, Spread, draw
from para_sim_ros.cluster.ledger import Ledger
from para_sim_ros.cluster.montecarlo import fly_batch
from para_sim_ros.cluster.neighbours import close_pairs, near_pairs, safety_distance
from para_sim_ros.cluster.pairs import PairTracker, fly_stick, track
from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.physics.dynamics import ABOARD, LANDED
from para_sim_ros.physics.engine import TIME_TOL
from para_sim_ros.physics.parameters import Scenario
from para_sim_ros.physics.run import simulate


def brute_pairs(positions: np.ndarray, thresholds: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pairs (i < j) of the (n, 3) positions closer than thresholds[i, j]: every pair, by numpy."""
    n = positions.shape[0]
    i, j = np.triu_indices(n, 1)
    d = np.linalg.norm(positions[i] - positions[j], axis=1)
    hit = d < thresholds[i, j]
    return i[hit], j[hit], d[hit]


def oracle_critical(run, *, leader: int, follower: int) -> tuple[float, float]:
    """(t2, distance): the two jumpers' separation at the follower's line stretch, from the trajectory (Hermite)."""
    t2 = float(run.summary.line_stretch_time[follower])
    d = run.path().position_at(leader, t2) - run.path().position_at(follower, t2)
    return t2, float(np.linalg.norm(d))


def oracle_spans(run) -> list[tuple[int, int, float, float, float]]:
    """(leader, follower, start, end, min distance) of every span below Eq. 6, every pair checked."""
    tr = run.trajectory
    n = len(run.systems)
    i, j = np.triu_indices(n, 1)
    d0 = np.array([s.parachute.nominal_diameter for s in run.systems])
    l0 = np.array([s.parachute.system_length for s in run.systems])
    thr = d0[i] / 2.0 + l0[j]
    col = {(a, b): c for c, (a, b) in enumerate(zip(i.tolist(), j.tolist(), strict=True))}
    prev_t, prev_d = np.full(i.size, np.nan), np.full(i.size, np.nan)
    start, low = np.full(i.size, np.nan), np.full(i.size, np.inf)
    spans = []
    events = sorted(tr.events, key=lambda e: e.time)
    exit_at = {}
    own: dict[int, list] = {}  # each jumper's events, time order
    for e in events:
        exit_at.setdefault(e.jumper, e)
        own.setdefault(e.jumper, []).append(e)
    exits = sorted(exit_at.values(), key=lambda e: e.time)
    nxt = 0  # the first exit not yet past

    def evaluate(cols, t, d):
        c, d = np.asarray(cols, dtype=int), np.asarray(d, dtype=float)
        with np.errstate(invalid="ignore"):
            was, now = prev_d[c] < thr[c], d < thr[c]
            up = np.where(d == prev_d[c], prev_t[c], prev_t[c] + (thr[c] - prev_d[c]) * (t - prev_t[c])
                          / (d - prev_d[c]))
        opening, staying, closing = now & ~was, now & was, was & ~now
        start[c[opening]] = np.where(np.isfinite(prev_d[c[opening]]), up[opening], t)
        low[c[opening]] = d[opening]
        low[c[staying]] = np.minimum(low[c[staying]], d[staying])
        ends = np.where(np.isfinite(d[closing]), up[closing], prev_t[c[closing]])
        for cc, e in zip(c[closing], ends, strict=True):
            spans.append((int(i[cc]), int(j[cc]), float(start[cc]), float(e), float(low[cc])))
        prev_t[c], prev_d[c] = t, d

    for k, t in enumerate(tr.t):
        while nxt < len(exits) and exits[nxt].time <= (tr.t[k - 1] if k else -np.inf):
            nxt += 1
        if k:
            for e in exits[nxt:]:
                if e.time >= t - TIME_TOL:
                    break
                if tr.t[k - 1] < e.time:
                    others, ds = [], []
                    for o in range(n):
                        if o == e.jumper:
                            continue
                        ph = max([int(tr.phase[k - 1, o])] + [int(x.phase) for x in own.get(o, [])
                                                                 if x.time <= e.time])
                        if ABOARD < ph < LANDED:
                            others.append(col[(min(o, e.jumper), max(o, e.jumper))])
                            ds.append(float(np.linalg.norm(tr.position_at(o, e.time) - np.array(e.position))))
                    # the exit instant comes before the sample: evaluate there first
                    evaluate(others, e.time, ds)
        air = (tr.phase[k] > ABOARD) & (tr.phase[k] < LANDED)
        both = air[i] & air[j]
        d = np.sqrt((tr.x[k, i] - tr.x[k, j]) ** 2 + (tr.y[k, i] - tr.y[k, j]) ** 2 + (tr.z[k, i] - tr.z[k, j]) ** 2)
        d = np.where(both, d, np.nan)
        live = np.flatnonzero(both | np.isfinite(prev_d))  # a pair out of the air now and before: nothing to do
        evaluate(live, float(t), d[live])
    for c in np.flatnonzero(prev_d < thr):
        spans.append((int(i[c]), int(j[c]), float(start[c]), float(tr.t[-1]), float(low[c])))
    return sorted(spans, key=lambda s: (s[2], s[0], s[1]))


def _random_scenario(rng: np.random.Generator, n: int) -> Scenario:
    values: dict[str, object] = {
        "stick.masses": rng.choice([70.0, 90.0, 120.0, 145.0], size=n).tolist(),
        "stick.queues": int(rng.integers(1, 3)), "stick.interval": float(rng.uniform(0.25, 0.8)),
        "aircraft.speed": float(rng.uniform(60.0, 110.0)), "aircraft.altitude": float(rng.uniform(120.0, 250.0)),
        "aircraft.heading": float(rng.uniform(0.0, 360.0)),
    }
    if rng.random() < 0.6:
        values.update({"wind.profile": "power", "wind.speed": float(rng.uniform(2.0, 9.0)),
                       "wind.direction": float(rng.uniform(0.0, 360.0))})
    if rng.random() < 0.5:  # mixed parachutes: Eq. 6 differs by pair
        values.update({"stick.nominal_diameters": rng.choice([11.7, 8.5], size=n).tolist(),
                       "stick.system_lengths": rng.choice([8.0, 6.0], size=n).tolist()})
    return Scenario.from_values(values)


@pytest.mark.parametrize(("n", "seed"), [(2, 1), (3, 2), (9, 3), (40, 4), (120, 5), (300, 6)])
def test_the_ledger_agrees_with_the_brute_force_oracle(n, seed):
    sc = _random_scenario(np.random.default_rng(seed), n)
    run = simulate(build_stick(sc), dt=sc.dt, dt_descent=sc.dt_descent, wind=sc.wind)
    tracker = track(run)
    got = [(int(b.leader[1:]) - 1, int(b.follower[1:]) - 1, b.start, b.end, b.min_distance)
           for b in tracker.breaches()]
    want = oracle_spans(run)
    assert [g[:2] for g in got] == [w[:2] for w in want]
    assert np.allclose([g[2:] for g in got], [w[2:] for w in want], rtol=0.0, atol=1e-9) if want else not got
    for rep, k in zip(tracker.reports(), range(n - 1), strict=True):
        t2, d = oracle_critical(run, leader=k, follower=k + 1)
        assert rep.critical_time == t2
        assert rep.critical_distance == pytest.approx(d, abs=1e-9)
        assert rep.safety_distance == safety_distance(run.systems[k].parachute.nominal_diameter,
                                                      run.systems[k + 1].parachute.system_length)


def test_streamed_and_replayed_ledgers_agree():
    # Flown with the ledger as an observer (the engine's parts: clearances) and replayed from the
    # trajectory: the same spans and critical distances.
    sc = _random_scenario(np.random.default_rng(11), 25)
    run, live = fly_stick(build_stick(sc), dt=sc.dt, dt_descent=sc.dt_descent, wind=sc.wind, trajectory=True)
    replay = track(run)
    assert live.breaches() == replay.breaches()
    for a, b in zip(live.reports(), replay.reports(), strict=True):
        assert a.critical_distance == b.critical_distance and a.min_distance == b.min_distance
        assert np.isfinite(a.clearance) and np.isnan(b.clearance)  # a trajectory without parts has none


@pytest.mark.parametrize("seed", [12, 13])
def test_the_compiled_flight_is_the_python_loop_to_the_bit(seed):
    # The compiled flight (cluster.flight: the view's parts kept between a jumper's steps, the
    # reach bounded before its square root) and run.simulate's loop with the ledger as an
    # observer (the engine's parts taken anew at every sample): every number the same.
    sc = _random_scenario(np.random.default_rng(seed), 60)
    stick = build_stick(sc)
    _, compiled_ = fly_stick(stick, dt=sc.dt, dt_descent=sc.dt_descent, wind=sc.wind)
    _, python_ = fly_stick(stick, dt=sc.dt, dt_descent=sc.dt_descent, wind=sc.wind, trajectory=True)
    assert compiled_.breaches() == python_.breaches()
    got, want = [r.as_dict() for r in compiled_.reports()], [r.as_dict() for r in python_.reports()]
    assert got == want
    assert all(r["clearance"] is not None for r in got)  # the parts were used


def test_one_tick_search_is_the_brute_force_search():
    rng = np.random.default_rng(3)
    for n in (2, 10, 200, 1000):
        pos = rng.uniform(-60.0, 60.0, size=(n, 3)) * np.array([8.0, 1.0, 0.5])
        d0 = rng.choice([11.7, 8.5], size=n)
        l0 = rng.choice([8.0, 6.0], size=n)
        thr = d0[:, None] / 2.0 + l0[None, :]
        bi, bj, bd = brute_pairs(pos, thr)
        ci, cj, cd = close_pairs(pos, d0=d0, l0=l0)
        order = np.lexsort((cj, ci))
        assert np.array_equal(ci[order], bi) and np.array_equal(cj[order], bj)
        assert np.allclose(cd[order], bd, rtol=0.0, atol=1e-12)
        ni, nj, _ = near_pairs(pos, within=5.0)
        i, j = np.triu_indices(n, 1)
        assert len(ni) == int(np.sum(np.linalg.norm(pos[i] - pos[j], axis=1) <= 5.0))


def sweep_by_mergesort(pos, idx, reach):
    """The sweep as it was before its insertion sort: np.argsort's stable mergesort, then the same scan."""
    spread = [np.ptp(pos[idx, c]) if idx.size else 0.0 for c in range(3)]
    key = pos[idx, int(np.argmax(spread))]
    order = np.argsort(key, kind="mergesort")
    out = []
    for u in range(idx.size):
        for w in range(u + 1, idx.size):
            if key[order[w]] - key[order[u]] > reach:
                break
            a, b = idx[order[u]], idx[order[w]]
            d2 = float(np.sum((pos[a] - pos[b]) ** 2))
            if d2 <= reach * reach:
                out.append((min(a, b), max(a, b), np.sqrt(d2)))
    return out


@pytest.mark.parametrize("layout", ["along-track", "shuffled", "ties"])
def test_the_sweep_finds_its_pairs_in_the_mergesorts_order(layout):
    """neighbours.sweep sorts by insertion while the order is nearly sorted, else by the mergesort: the same pairs in the same order."""
    from para_sim_ros.cluster.neighbours import sweep

    rng = np.random.default_rng(11)
    for n in (3, 31, 33, 200, 600):
        pos = np.column_stack([np.arange(n) * 20.0 + rng.normal(0.0, 6.0, n), rng.normal(0.0, 3.0, n),
                               rng.uniform(0.0, 20.0, n)])
        if layout == "ties":
            pos[:, 0] = np.round(pos[:, 0] / 40.0) * 40.0  # whole groups at one key: the order among them must hold
        idx = np.arange(n, dtype=np.int64)
        if layout == "shuffled":
            idx = rng.permutation(idx)
        i, j, d = sweep(pos, idx, 14.0)
        want = sweep_by_mergesort(pos, idx, 14.0)
        assert list(zip(i.tolist(), j.tolist(), strict=True)) == [(a, b) for a, b, _ in want]
        assert np.array_equal(d, np.array([x for _, _, x in want]))


def test_a_batch_ledger_is_each_run_alone():
    # Three different sticks side by side in one ledger (runs = 3) give each stick's own answer.
    scs = [_random_scenario(np.random.default_rng(s), 6) for s in (21, 22, 23)]
    scs = [replace(sc, wind=None) for sc in scs]
    runs = [simulate(build_stick(sc), dt=sc.dt, dt_descent=sc.dt_descent) for sc in scs]
    alone = [track(r) for r in runs]
    systems = [s for r in runs for s in r.systems]
    report = np.array([(q * 6 + k, q * 6 + k + 1) for q in range(3) for k in range(5)])
    led = Ledger(systems, runs=3, report=report)
    grids = [r.trajectory for r in runs]
    times = sorted(set().union(*(set(g.t.tolist()) for g in grids)))
    cursor = [0, 0, 0]
    events = [sorted(g.events, key=lambda e: e.time) for g in grids]
    pos, vel, ph = np.zeros((18, 3)), np.zeros((18, 3)), np.zeros(18, dtype=np.int64)
    for t in times:
        due = np.zeros(3, dtype=bool)
        evs = []
        for q, g in enumerate(grids):
            k = int(np.searchsorted(g.t, t))
            if k < g.t.size and g.t[k] == t:
                due[q] = True
                sl = slice(q * 6, q * 6 + 6)
                pos[sl] = np.stack([g.x[k], g.y[k], g.z[k]], axis=1)
                vel[sl] = np.stack([g.vx[k], g.vy[k], g.vz[k]], axis=1)
                ph[sl] = g.phase[k]
                last = k == g.t.size - 1
                take = [e for e in events[q][cursor[q]:] if last or e.time <= t]
                cursor[q] += len(take)
                evs += [replace(e, jumper=e.jumper + q * 6) for e in take]
        led.update(t=t, position=pos, velocity=vel, phase=ph, events=sorted(evs, key=lambda e: e.time), parts=None,
                   due=due)
    for q in range(3):
        reps = alone[q].reports()
        assert led.crit[q * 5:(q + 1) * 5] == pytest.approx([r.critical_distance for r in reps], abs=1e-12)
        assert led.minimum()[0][q * 5:(q + 1) * 5] == pytest.approx([r.min_distance for r in reps], abs=1e-12)
        assert bool(led.any_breach()[q]) == (bool(alone[q].breaches()) or any(not r.safe for r in reps))
    mine = sorted((s.leader // 6, s.leader % 6, s.follower % 6, s.start, s.end) for s in led.spans())
    theirs = sorted((q, int(b.leader[1:]) - 1, int(b.follower[1:]) - 1, b.start, b.end)
                    for q, r in enumerate(alone) for b in r.breaches())
    assert [m[:3] for m in mine] == [x[:3] for x in theirs]
    assert np.allclose([m[3:] for m in mine], [x[3:] for x in theirs], rtol=0.0, atol=1e-12)


def test_a_swapped_exit_order_is_measured_in_the_order_they_left():
    # Exit jitter (uniform ±0.6 s on a 0.4 s interval) swaps pairs: the critical distance is then
    # taken at the line stretch of the one that left later, to the one that left first (never to a
    # jumper aboard), exactly as a stick flown in that order gives it.
    sc = Scenario.from_values({"stick.masses": [90.0, 90.0, 90.0, 90.0], "stick.queues": 1,
                               "aircraft.altitude": 300.0})
    disp = Dispersion(spreads={"exit_time": Spread("uniform", 0.6)})
    b = fly_batch(sc, disp, seed=4, start=0, stop=24)
    assert b.swapped.any() and not b.swapped.all()
    compared = 0
    for r, c in zip(*np.nonzero(b.swapped), strict=True):
        d = draw(sc, disp, seed=4, index=int(r))
        ordered = sorted(d.systems, key=lambda s: s.exit_time)
        _, tr = fly_stick(ordered, dt=sc.dt, dt_descent=sc.dt_descent, wind=d.wind)
        slot = [s.id for s in ordered]
        k = slot.index(d.systems[c + 1].id)  # the follower slot left first
        if slot[k + 1] != d.systems[c].id:
            continue  # a third jumper came between them: not an adjacent pair of the flown order
        rep = tr.reports()[k]
        assert b.crit[r, c] == pytest.approx(rep.critical_distance, abs=1e-9)
        assert b.crit_time[r, c] > b.exit_time[r, c]  # the line stretch of slot c, which left second
        compared += 1
    assert compared > 0
    assert PairTracker(build_stick(sc)).ledger.search == 1


def test_a_later_exit_does_not_count_the_leader_aboard():
    # The same stick without jitter never swaps.
    sc = Scenario.from_values({"stick.masses": [90.0, 120.0, 70.0], "aircraft.altitude": 200.0})
    b = fly_batch(sc, Dispersion(), seed=1, start=0, stop=2)
    assert not b.swapped.any()
    assert np.all(b.crit_time > 0.0)
    # each critical instant is the follower's line stretch, after the follower's own exit
    assert np.all(b.crit_time > b.exit_time[:, 1:]) and np.all(b.crit_time < b.exit_time[:, 1:] + 1.0)


def test_a_tick_is_evaluated_as_every_pair_would_be():
    # The monitor's evaluation (no DDS): Eq. 6 breaches and touching parts of a real drop's tick
    # against every pair by numpy and every pair's clearance.
    from para_sim_ros.cluster import clearance
    from para_sim_ros.cluster.neighbours import evaluate_tick, near_contacts
    from para_sim_ros.physics.engine import Engine

    sc = Scenario.from_values({"stick.masses": [90.0, 120.0, 70.0, 145.0] * 10, "stick.interval": 0.15,
                               "aircraft.altitude": 200.0, "stick.nominal_diameters": [11.7, 8.5] * 20,
                               "stick.system_lengths": [8.0, 6.0, 8.0, 7.0] * 10})
    stick = build_stick(sc)
    engine = Engine(stick, dt=sc.dt, dt_descent=sc.dt_descent)
    stretch = {}
    seen_any = 0
    for t in np.arange(0.5, 12.0, 0.5):
        for ev in engine.advance_to(t):
            if int(ev.phase) == 2:
                stretch[ev.jumper] = (ev.time, ev.speed)
        air = np.flatnonzero((engine.phase > ABOARD) & (engine.phase < LANDED))
        pos, direction = engine.position().T[air], engine.path_direction().T[air]
        chutes = [stick[k].parachute for k in air]
        local = {q: stretch[k] for q, k in enumerate(air) if k in stretch}
        v = evaluate_tick(position=pos, direction=direction, parachutes=chutes, phase=engine.phase[air], t=engine.t,
                          stretch=local)
        d0 = np.array([c.nominal_diameter for c in chutes])
        l0 = np.array([c.system_length for c in chutes])
        bi, bj, bd = brute_pairs(pos, d0[:, None] / 2.0 + l0[None, :])
        order = np.lexsort((v.j, v.i))
        assert np.array_equal(v.i[order], bi) and np.array_equal(v.j[order], bj)
        assert np.allclose(v.distance[order], bd, atol=1e-12)
        seg, disc, rad = clearance.observed_parts(parachutes=chutes, phase=engine.phase[air][None],
                                                  t=np.array([engine.t]), stretch=local)
        geo = clearance.parts(position=pos, direction=direction, segment=seg[0], disc_at=disc[0], radius=rad[0])
        i, j = np.triu_indices(len(air), 1)
        every = clearance.clearance(geo.take(i), geo.take(j)) if i.size else np.zeros(0)
        want = {(a, b) for a, b, c in zip(i.tolist(), j.tolist(), every.tolist(), strict=True) if c <= 1.0}
        ni, nj, nc = near_contacts(position=pos, direction=direction, segment=seg[0], disc_at=disc[0], radius=rad[0],
                                   limit=1.0)
        assert set(zip(ni.tolist(), nj.tolist(), strict=True)) == want
        by_pair = {(a, b): c for a, b, c in zip(i.tolist(), j.tolist(), every.tolist(), strict=True)}
        assert np.allclose(nc, [by_pair[k] for k in zip(ni.tolist(), nj.tolist(), strict=True)], atol=1e-9)
        assert np.allclose(v.clearance, [by_pair[k] for k in zip(v.i.tolist(), v.j.tolist(), strict=True)],
                           atol=1e-9)
        seen_any += len(bi)
    assert seen_any > 0
