"""A formation of aircraft (issue 19): known answers, invariance, the nine-ship case, and bad input."""

import json

import numpy as np
import pytest
from conftest import run_cli

from para_sim_ros.cli import jump_result
from para_sim_ros.cluster.carp import compute_carp
from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.errors import ConfigError
from para_sim_ros.physics.formation import pattern_offsets
from para_sim_ros.physics.parameters import Scenario

STICK = {"stick.masses": [90.0, 120.0, 70.0, 145.0], "aircraft.altitude": 400.0}
FIELDS = ("exit_time", "line_stretch_time", "line_stretch_speed", "full_inflation_time", "peak_snatch_force",
          "landing_time", "landing_x", "landing_y")


def test_without_a_formation_the_stick_is_what_it_was():
    sc = Scenario.from_values(STICK)
    assert sc.formation == () and sc.systems == 4
    assert [s.id for s in build_stick(sc)] == ["j01", "j02", "j03", "j04"]
    assert all(s.aircraft == "" for s in build_stick(sc))


def test_two_one_door_aircraft_side_by_side_are_the_two_queue_stick_to_the_last_bit():
    # A two-queue stick alternates the doors at ±w/2, one interval apart. Two one-queue aircraft
    # at +w/2 and -w/2 (no time in trail), each exiting every other interval, the second one
    # interval late, fly the same four systems: every number agrees, every breach span too.
    one, _ = jump_result(Scenario.from_values({**STICK, "stick.queues": 2, "stick.interval": 0.4}))
    two, _ = jump_result(Scenario.from_values({
        **STICK, "stick.masses": [90.0, 70.0, 120.0, 145.0], "stick.queues": 1, "stick.interval": 0.8,
        "aircraft.release": [0.0, 1.25], "formation.offsets": [0.0, 0.0, 0.0, 0.0, -2.5, 0.0],
        "formation.sticks": [2, 2], "formation.delays": [0.0, 0.4]}))
    ids = {"j01": "a1j01", "j02": "a2j01", "j03": "a1j02", "j04": "a2j02"}
    got = {j["id"]: j for j in two["jumpers"]}
    for j in one["jumpers"]:
        for f in FIELDS:
            assert got[ids[j["id"]]][f] == pytest.approx(j[f], abs=1e-9), (j["id"], f)
    spans = lambda r, m: sorted((m(b["leader"]), m(b["follower"]), round(b["start"], 9), round(b["min_distance"], 9))  # noqa: E731
                                for b in r["breaches"])
    assert spans(one, ids.get) == spans(two, str) and one["breaches"]
    assert [a["green_light"] for a in two["formation"]["aircraft"]] == [0.0, 0.4]


def test_aircraft_far_apart_across_the_track_never_come_closer_than_their_offset():
    offset = 2000.0
    r, _ = jump_result(Scenario.from_values({**STICK, "formation.offsets": [0, 0, 0, 0, offset, 0]}))
    (row,) = r["formation"]["aircraft_pairs"]
    assert row["aircraft"] == ["a1", "a2"] and row["pairs"] == 16 and row["breaching_pairs"] == 0
    c = row["closest"]
    # calm air: each aircraft's stick flies the same paths, 2,000 m apart, the doors 2.5 m apart
    assert offset - 2.5 <= c["distance"] <= offset + 2.5
    # nearest parts (canopy discs, lines): nearer than the jumpers, by no more than two systems' reach
    assert offset - 2 * (13.85 + 11.7) < c["clearance"] <= c["distance"]
    assert {c["leader_phase"], c["follower_phase"]} <= {"deploying", "inflating", "descending"}
    assert len(r["pairs"]) == 6  # three adjacent pairs per stick, none across


@pytest.mark.parametrize("move", [
    {"aircraft.release": [350.0, -1200.0]},               # the whole formation moved
    {"aircraft.heading": 200.0, "wind.direction": 20.0},  # turned by 110°, the tailwind with it
])
def test_moving_the_formation_or_turning_it_with_the_wind_changes_no_separation(move):
    base = {**STICK, "wind.speed": 6.0, "wind.direction": 270.0, "aircraft.heading": 90.0,
            "formation.pattern.elements": 2, "formation.pattern.ships": 2, "formation.pattern.in_trail": 60.0,
            "formation.pattern.lateral": 20.0, "formation.pattern.stagger": 10.0, "formation.pattern.step_up": 15.0}
    a, _ = jump_result(Scenario.from_values(base))
    b, _ = jump_result(Scenario.from_values({**base, **move}))

    def key(r):
        return [(p["aircraft"], p["closest"]["leader"], p["closest"]["follower"], p["breaching_pairs"])
                for p in r["formation"]["aircraft_pairs"]]

    assert key(a) == key(b)
    for pa, pb in zip(a["formation"]["aircraft_pairs"], b["formation"]["aircraft_pairs"], strict=True):
        assert pb["closest"]["distance"] == pytest.approx(pa["closest"]["distance"], abs=1e-6)
    for pa, pb in zip(a["pairs"], b["pairs"], strict=True):
        assert pb["critical_distance"] == pytest.approx(pa["critical_distance"], abs=1e-6)
        assert pb["min_distance"] == pytest.approx(pa["min_distance"], abs=1e-6)
    assert [x["min_distance"] for x in b["breaches"]] == pytest.approx([x["min_distance"] for x in a["breaches"]],
                                                                          abs=1e-6)


def test_a_pattern_is_vs_in_trail_stepped_up():
    rows = pattern_offsets(elements=2, ships=3, in_trail=305.0, lateral=30.0, stagger=30.0, step_up=30.0)
    assert rows == [(0.0, 0.0, 0.0), (-30.0, -30.0, 0.0), (-30.0, 30.0, 0.0),
                    (-305.0, 0.0, 30.0), (-335.0, -30.0, 30.0), (-335.0, 30.0, 30.0)]
    sc = Scenario.from_values({**STICK, "formation.pattern.elements": 2, "formation.pattern.step_up": 30.0})
    stick = build_stick(sc)
    assert len(stick) == 24 and stick[1].id == "a2j01" and stick[-1].id == "a6j04"
    # the green light comes as each aircraft reaches the lead's release point: -along / speed
    assert [s.exit_time for s in stick if s.id.endswith("j01")] == pytest.approx(
        [0.0, 0.3, 0.3, 3.05, 3.35, 3.35])
    assert {s.altitude for s in stick if s.aircraft == "a5"} == {430.0}


def test_the_nine_ship_formation_through_jump_and_carp(config_dir, tmp_path):
    sc = Scenario.load(config_dir / "formation_nine_ship.yaml")
    assert len(sc.formation) == 9 and sc.systems == 162
    png = tmp_path / "nine.png"
    r = run_cli("jump", "--config", str(config_dir / "formation_nine_ship.yaml"), "--json", "--plot", str(png))
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert len(out["jumpers"]) == 162 and len(out["pairs"]) == 9 * 17
    rows = out["formation"]["aircraft_pairs"]
    assert len(rows) == 36 and sum(p["pairs"] for p in rows) == 162 * 161 // 2 - 9 * 18 * 17 // 2
    # the closest pair of two aircraft is within the formation's spacing, never inside Eq. 6 here
    assert all(p["closest"]["distance"] > p["closest"]["safety_distance"] for p in rows)
    assert min(p["closest"]["distance"] for p in rows) < 30.0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    c = compute_carp(Scenario.load(config_dir / "formation_nine_ship.yaml", {"wind.speed": 5.0}), dz_length=2000.0)
    land = np.array([[e, n] for _, e, n in c.landings])
    assert np.abs(land.mean(axis=0)).max() < 1e-6  # the whole formation's footprint on the target
    assert [a["id"] for a in c.aircraft] == [f"a{k}" for k in range(1, 10)]
    lead = c.aircraft[0]
    assert lead["release"] == pytest.approx(list(c.release), abs=1e-9) and lead["green_light"] == 0.0
    assert c.aircraft[3]["green_light"] == pytest.approx(305.0 / 67.0)


@pytest.mark.parametrize(("values", "field"), [
    ({"formation.offsets": [0, 0, 0, 0, 0.5, 0]}, "formation.offsets[1]"),                 # overlapping aircraft
    ({"formation.pattern.elements": 2, "formation.pattern.in_trail": -10.0}, "formation.pattern.in_trail"),
    ({"formation.offsets": [5, 0, 0, 0, 30, 0]}, "formation.offsets[0]"),                  # the lead is the origin
    ({"formation.pattern.elements": 100, "formation.pattern.ships": 9, "stick.masses": [90.0] * 12},
     "formation.pattern"),                                                                   # 900 aircraft
    ({"formation.pattern.elements": 20, "stick.masses": [90.0] * 170}, "formation"),        # 10,500 systems
    ({"formation.offsets": [0, 0, 0, 0, 30, 0], "formation.sticks": [3, 2]}, "formation.sticks"),
    ({"formation.offsets": [0, 0, 0, 0, 30, 0], "formation.delays": [0.0]}, "formation.delays"),
    ({"formation.delays": [0.0, 1.0]}, "formation.delays"),                                 # no aircraft listed
    ({"formation.offsets": [0, 0, 0, 0, 30]}, "formation.offsets"),                         # rows of three
    ({"formation.offsets": [0, 0, 0, 0, 30, 0], "formation.pattern.elements": 1}, "formation.pattern.elements"),
    ({"formation.pattern.elements": 2, "formation.pattern.step_up": -400.0}, "formation: aircraft a4"),
    ({"formation.bogus": 1}, "formation.bogus"),
])
def test_bad_formation_input_names_the_field(values, field):
    with pytest.raises(ConfigError) as err:
        Scenario.from_values({**STICK, **values})
    assert err.value.name == field, str(err.value)


def test_bad_formation_input_on_the_command_line_exits_2_without_a_traceback():
    r = run_cli("jump", "--set", "formation.offsets=[0, 0, 0, 0, 0, 0]")
    assert r.returncode == 2 and "formation.offsets[1]" in r.stderr and "Traceback" not in r.stderr
    r = run_cli("jump", "--set", "formation.pattern.in_trial=30")
    assert r.returncode == 2 and "did you mean formation.pattern.in_trail" in r.stderr


def test_a_formation_flies_live_and_the_monitor_agrees_with_its_recording(tmp_path):
    # Two aircraft in a stepped echelon, three jumpers each, over real DDS: the simulator flies
    # all six (ids a1j01 ... a2j03, a tf frame per aircraft), the monitor checks every pair, the
    # recorder keeps every message, and analyze finds the monitor's breaching pairs offline.
    from conftest import write_params
    from rosbags.highlevel import AnyReader

    values = {"aircraft.speed": 60.0, "aircraft.altitude": 80.0, "stick.masses": [90.0, 120.0, 70.0],
              "stick.queues": 2, "stick.interval": 0.4, "publish_rate_hz": 50.0, "real_time_factor": 4.0,
              "formation.offsets": [0.0, 0.0, 0.0, -20.0, 12.0, 6.0]}
    cfg = write_params(tmp_path / "echelon.yaml", **values)
    r = run_cli("live", "--config", str(cfg), "--out", str(tmp_path / "out"))
    assert r.returncode == 0, r.stdout + r.stderr
    bag = tmp_path / "out" / "echelon"
    with AnyReader([bag]) as reader:
        tf = [c for c in reader.connections if c.topic == "/tf"]
        frames = [[t.child_frame_id for t in reader.deserialize(raw, c.msgtype).transforms]
                  for c, _, raw in reader.messages(connections=tf)]
    # the systems in exit order across the two sticks (a2's green light 20 m / 60 m/s after a1's)
    assert frames and all(f == ["aircraft_a1", "aircraft_a2", "a1j01", "a2j01", "a1j02", "a2j02", "a1j03", "a2j03"]
                          for f in frames)
    r = run_cli("analyze", str(bag), "--out", str(tmp_path / "an"), "--json")
    assert r.returncode == 0, r.stderr
    result = json.loads(r.stdout)
    assert result["breaching_pairs_offline"] == result["breaching_pairs_monitor"] != []
    assert all(w["agree"] for w in result["warnings"])


def test_a_formations_monte_carlo_scatters_each_aircraft_and_counts_breaches_per_pair_of_aircraft():
    from para_sim_ros.cluster import dispersion as disp
    from para_sim_ros.cluster.mc_output import summarize
    from para_sim_ros.cluster.montecarlo import aircraft_pairs, run_study
    from para_sim_ros.cluster.pairs import stick_pairs

    sc = Scenario.from_values({**STICK, "stick.masses": [90.0, 120.0, 70.0], "aircraft.altitude": 150.0,
                               "formation.offsets": [0.0, 0.0, 0.0, -15.0, 14.0, 0.0]})
    d = disp.parse({"release": {"along": {"dist": "normal", "sigma": 10.0},
                                "across": {"dist": "normal", "sigma": 6.0}, "time": {"dist": "uniform", "half_width": 0.3}}})
    a = run_study(sc, d, runs=24, seed=7, batch=24, workers=0)
    b = run_study(sc, d, runs=24, seed=7, batch=5, workers=0)
    assert np.array_equal(a.runs.cross_breach, b.runs.cross_breach) and np.array_equal(a.runs.landing_x,
                                                                                         b.runs.landing_x)
    stick = build_stick(sc)
    assert aircraft_pairs(stick) == [("a1", "a2")] and a.runs.cross_breach.shape == (24, 1)
    assert 0 < a.runs.cross_breach.sum() < 24  # 14 m across, scattered: some drops put two canopies inside Eq. 6
    assert not np.any(a.runs.cross_breach[:, 0] & ~a.runs.any_breach)
    # each aircraft's draw moves its whole stick: within a stick the doors keep their spacing
    x = a.runs.landing_x
    ids = [s.id for s in stick]
    a1j01, a1j02, a2j01 = (ids.index(i) for i in ("a1j01", "a1j02", "a2j01"))
    assert np.ptp(x[:, a1j02] - x[:, a1j01]) < np.ptp(x[:, a2j01] - x[:, a1j01])
    within = stick_pairs(stick)
    r = summarize(a, ids=[s.id for s in stick], safety=[13.85] * len(within), pairs=within,
                  aircraft=aircraft_pairs(stick))
    assert [p["leader"] for p in r["pairs"]] == ["a1j01", "a1j02", "a2j01", "a2j02"]
    assert r["aircraft_pairs"][0]["p_breach"] == a.runs.cross_breach.mean()


def test_plan_formation_finds_the_smallest_in_trail_spacing_that_keeps_the_sticks_apart(tmp_path):
    from conftest import write_params

    from para_sim_ros.cluster.formation_plan import deterministic_check, smallest_spacing, with_spacing

    values = {**STICK, "stick.masses": [90.0, 120.0, 70.0], "aircraft.altitude": 150.0,
              "formation.pattern.elements": 2, "formation.pattern.ships": 1, "formation.pattern.in_trail": 300.0}
    sc = Scenario.from_values(values)
    check = deterministic_check(sc, margin=1.2)
    plan = smallest_spacing(sc, spacing="in_trail", high=600.0, check=check)
    assert plan.value is not None and 0.0 < plan.value < 600.0
    # checked apart from the search: safe at the answer and above, unsafe a metre below it
    for v, want in ((plan.value, True), (plan.value + 20.0, True), (plan.value - 1.0, False)):
        r, _ = jump_result(with_spacing(sc, "in_trail", v))
        c = r["formation"]["aircraft_pairs"][0]["closest"]
        assert (c["distance"] >= 1.2 * c["safety_distance"]) is want, (v, c)
    cfg = write_params(tmp_path / "two.yaml", **values)
    r = run_cli("plan", "--config", str(cfg), "--formation", "in_trail", "--max", "600", "--margin", "1.2", "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["value"] == pytest.approx(plan.value, abs=1e-9)
    r = run_cli("plan", "--config", str(tmp_path / "two.yaml"), "--formation", "in_trail", "--max", "-5")
    assert r.returncode == 2 and "--max" in r.stderr and "Traceback" not in r.stderr
    one = write_params(tmp_path / "one.yaml", **STICK)
    r = run_cli("plan", "--config", str(one), "--formation", "lateral")
    assert r.returncode == 2 and "formation.pattern" in r.stderr


def test_plan_formation_to_a_probability_with_common_random_numbers(tmp_path):
    from conftest import write_params

    cfg = write_params(tmp_path / "two.yaml", **{"stick.masses": [90.0, 120.0, 70.0], "aircraft.altitude": 150.0,
                                                 "formation.pattern.elements": 2, "formation.pattern.ships": 1})
    (tmp_path / "d.yaml").write_text("dispersion:\n  release:\n    along: {dist: normal, sigma: 40.0}\n"
                                     "    time: {dist: normal, sigma: 0.5}\n")
    r = run_cli("plan", "--config", str(cfg), "--formation", "in_trail", "--max", "1400", "--dispersion",
                str(tmp_path / "d.yaml"), "--probability", "0.1", "--runs", "60", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    tried = {row["value"]: row for row in out["tried"]}
    assert out["value"] is not None and tried[out["value"]]["worst"]["p_breach"] <= 0.1
    assert all(row["safe"] for v, row in tried.items() if v >= out["value"])
    below = max(v for v in tried if v < out["value"])
    assert tried[below]["worst"].get("p_breach", 1.0) > 0.1 or "refused" in tried[below]["worst"]
    r = run_cli("plan", "--config", str(cfg), "--formation", "in_trail", "--dispersion", str(tmp_path / "d.yaml"),
                "--probability", "0.1", "--seed", "-1")  # was an internal error (numpy's SeedSequence refused it)
    assert r.returncode == 2 and "--seed" in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_an_aircraft_ahead_of_the_lead_goes_first_and_the_clock_starts_with_it():
    # a2 flies 50 m ahead: it reaches the lead's release point's along position 0.5 s before the
    # lead, so the formation's first exit is a2's at t = 0 and the lead's green light is 0.5 s
    sc = Scenario.from_values({**STICK, "wind.speed": 8.0, "wind.direction": 0.0,
                               "formation.offsets": [0.0, 0.0, 0.0, 50.0, -20.0, 0.0]})
    stick = build_stick(sc)
    assert stick[0].id == "a2j01" and stick[0].exit_time == 0.0
    lead = next(s for s in stick if s.id == "a1j01")
    assert lead.exit_time == pytest.approx(0.5)
    # at t = 0 the lead is 50 m short of the release point (x = release - speed·0.5 along +x, heading 90)
    assert lead.release == pytest.approx((-50.0, 0.0)) and stick[0].release == pytest.approx((0.0, -20.0))
    # both first exits over the same along-track point in the air mass: the crosswind drifts both alike
    r, _ = jump_result(sc)
    x = {j["id"]: j for j in r["jumpers"]}
    assert x["a1j01"]["landing_x"] == pytest.approx(x["a2j01"]["landing_x"], abs=1e-6)
    assert x["a1j01"]["landing_y"] - x["a2j01"]["landing_y"] == pytest.approx(20.0 - 8.0 * 0.5, abs=1e-6)


def test_a_release_scatter_along_the_track_moves_each_stick_along_it():
    from para_sim_ros.cluster import dispersion as disp

    sc = Scenario.from_values({**STICK, "aircraft.heading": 0.0,
                               "formation.offsets": [0.0, 0.0, 0.0, 0.0, 40.0, 0.0]})
    d = disp.parse({"release": {"along": {"dist": "uniform", "half_width": 30.0}}})
    base = build_stick(sc)
    for i in range(5):
        moved = disp.draw(sc, d, seed=3, index=i).systems
        shifts = [(s.aircraft, (m.release[0] - s.release[0], m.release[1] - s.release[1]))
                  for s, m in zip(base, moved, strict=True)]
        shift = dict(shifts)
        assert all(d == shift[a] for a, d in shifts)  # each stick moves as a whole: one draw per aircraft
        for east, north in shift.values():  # heading 0: along the track is north
            assert east == pytest.approx(0.0, abs=1e-9) and abs(north) <= 30.0
        assert shift["a1"] != shift["a2"]  # each aircraft its own draw


def test_each_aircraft_may_fly_its_own_speed_and_exit():
    sc = Scenario.from_values({**STICK, "formation.offsets": [0.0, 0.0, 0.0, -160.0, 40.0, 0.0],
                               "formation.speeds": [100.0, 80.0], "formation.queues": [2, 1],
                               "formation.intervals": [0.4, 1.0], "formation.exit_widths": [2.5, 0.0]})
    b = [s for s in build_stick(sc) if s.aircraft == "a2"]
    assert [s.exit_time for s in b] == pytest.approx([2.0, 3.0, 4.0, 5.0])  # 160 m / 80 m/s, then 1 s apart
    assert {s.speed for s in b} == {80.0} and {s.lateral_offset for s in b} == {0.0}
    a = [s for s in build_stick(sc) if s.aircraft == "a1"]
    assert [s.lateral_offset for s in a] == [1.25, -1.25, 1.25, -1.25] and {s.speed for s in a} == {100.0}
    # a2 over the lead's release point's along position at its green light (calm air)
    first = b[0]
    exit_x = first.release[0] + first.speed * first.exit_time
    assert exit_x == pytest.approx(0.0, abs=1e-9) and first.release[1] == pytest.approx(40.0)
    with pytest.raises(ConfigError) as err:
        Scenario.from_values({**STICK, "formation.offsets": [0.0, 0.0, 0.0, -160.0, 40.0, 0.0],
                              "formation.queues": [2, 1.5]})
    assert err.value.name == "formation.queues[1]"
    with pytest.raises(ConfigError) as err:
        Scenario.from_values({**STICK, "formation.offsets": [0.0, 0.0, 0.0, -160.0, 40.0, 0.0],
                              "formation.speeds": [100.0]})
    assert err.value.name == "formation.speeds"


def test_carp_gives_the_delays_that_put_each_stick_on_its_own_point_of_the_drop_zone():
    # Two V's in a quartering wind: carp centres the whole formation; its own_point_delay for
    # each aircraft, flown, centres each stick on the target moved across by its offset.
    values = {**STICK, "aircraft.heading": 30.0, "wind.speed": 6.0, "wind.direction": 300.0,
              "formation.pattern.elements": 2, "formation.pattern.ships": 3, "formation.pattern.step_up": 20.0}
    c = compute_carp(Scenario.from_values(values))
    delays = [a["own_point_delay"] for a in c.aircraft]
    assert len(set(np.round(delays, 6))) > 1  # the trail V is timed differently from the lead one
    again = compute_carp(Scenario.from_values({**values, "formation.delays": delays}))
    for a in again.aircraft:
        centre = np.array(a["footprint"]["center"])
        assert np.linalg.norm(centre - np.array(a["own_point"])) < 0.5 + a["own_point_miss"], a["id"]
        assert a["own_point_delay"] == pytest.approx(delays[int(a["id"][1:]) - 1], abs=0.05)
