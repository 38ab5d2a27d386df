"""The computed air release point: doctrinal anchors and a release that lands the stick on the target."""

import json

import numpy as np
import pytest
from conftest import run_cli

from para_sim_ros.cluster.carp import FOOT, KNOT, compute_carp, doctrinal_drift, jumpers_per_pass
from para_sim_ros.cluster.schedule import build_stick
from para_sim_ros.physics.parameters import Scenario
from para_sim_ros.physics.run import simulate

STICK = {"stick.masses": [90.0, 120.0, 70.0, 145.0], "aircraft.altitude": 500.0}


def test_doctrinal_anchors():
    assert doctrinal_drift(altitude_ft=1250.0, wind_kt=3.0) == pytest.approx(112.5)
    assert jumpers_per_pass(dz_length=750.0, ground_speed=90.0 * KNOT) == 12
    assert jumpers_per_pass(dz_length=150.0, ground_speed=90.0 * KNOT) == 0


def test_model_drift_is_wind_times_time_aloft_and_of_the_doctrines_order():
    # 1,250 ft in a 3 kt wind: the doctrine's 112.5 m assumes ~17 ft/s (5.2 m/s) of descent;
    # this canopy (90 m², 95 kg) descends at ~4.2 m/s, so it stays longer in the wind.
    sc = Scenario.from_values({"stick.masses": [95.0], "aircraft.altitude": 1250.0 * FOOT,
                               "wind.speed": 3.0 * KNOT, "wind.direction": 270.0})
    c = compute_carp(sc)
    assert c.drift[0] == pytest.approx(3.0 * KNOT * c.time_aloft, rel=1e-9)
    assert 0.8 * 112.5 < c.drift[0] < 1.6 * 112.5


@pytest.mark.parametrize("wind", [
    {"wind.speed": 6.0, "wind.direction": 200.0},
    {"wind.profile": "power", "wind.speed": 5.0, "wind.reference_height": 10.0, "wind.direction": 330.0},
])
def test_the_planned_release_lands_the_footprint_centre_on_the_target(wind):
    sc = Scenario.from_values({**STICK, **wind, "aircraft.heading": 60.0})
    c = compute_carp(sc, dz_length=1200.0, dz_width=800.0)
    planned = Scenario.from_values({**STICK, **wind, "aircraft.heading": 60.0, "aircraft.release": list(c.release)})
    s = simulate(build_stick(planned), dt=sc.dt, dt_descent=sc.dt_descent, trajectory=False, wind=planned.wind).summary
    center = np.array([s.landing_x.mean(), s.landing_y.mean()])
    assert np.linalg.norm(center) < 1.0
    assert c.green_light is not None and c.green_light[0] < 0.0 < c.green_light[1]
    assert c.length > 0.0 and c.width > 0.0


def test_carp_cli_json_and_bad_input(tmp_path):
    r = run_cli("carp", "--json", "--set", "wind.speed=4", "--dz-length", "750")
    assert r.returncode == 0, r.stderr
    import json

    out = json.loads(r.stdout)
    assert set(out) >= {"release", "forward_throw", "drift", "footprint", "green_light", "jumpers_per_pass"}
    assert out["drift"][0] > 0.0 and out["release"][0] < 0.0  # wind from the west: release upwind
    r = run_cli("carp", "--dz-length", "-5")
    assert r.returncode == 2 and "--dz-length" in r.stderr and r.stderr.count("\n") == 1, r.stderr


def test_the_drift_of_a_stick_is_the_wind_times_each_time_aloft():
    sc = Scenario.from_values({**STICK, "wind.speed": 4.0, "wind.direction": 270.0})
    c = compute_carp(sc)
    assert c.drift[0] == pytest.approx(4.0 * c.time_aloft, rel=1e-9)
    assert c.drift[1] == pytest.approx(0.0, abs=1e-9)


def test_no_track_no_release_point():
    from para_sim_ros.physics.parameters import ConfigError

    with pytest.raises(ConfigError, match="^wind.speed: the aircraft's ground speed"):
        compute_carp(Scenario.from_values({**STICK, "aircraft.speed": 20.0, "wind.speed": 20.0,
                                           "wind.direction": 90.0}))
    # Issue 22 item 12: a headwind above the airspeed flew the aircraft backwards at 10 m/s, and
    # carp reported 56 jumpers per pass.
    with pytest.raises(ConfigError, match=r"^wind.speed: the aircraft's ground speed along its heading is -10 m/s"):
        compute_carp(Scenario.from_values({**STICK, "aircraft.speed": 20.0, "wind.speed": 30.0,
                                           "wind.direction": 90.0}), dz_length=750.0, dz_width=300.0)


def test_a_formations_carp_reads_an_aircraft_at_a_time_and_writes_its_landings_as_csv(tmp_path):
    # 162 landing points: not 162 lines on the console, but a line per aircraft there and every
    # point in the CSV, by aircraft (the lead's first) and then exit.
    out = tmp_path / "landings.csv"
    r = run_cli("carp", "--config", "config/formation_nine_ship.yaml", "--set", "wind.speed=5", "--csv", str(out))
    assert r.returncode == 0, r.stderr
    assert len(r.stdout.splitlines()) < 30, r.stdout
    rows = out.read_text().splitlines()
    assert rows[0] == "id,east_m,north_m" and len(rows) == 163
    ids = [row.split(",")[0] for row in rows[1:]]
    planes = [i.split("j")[0] for i in ids]
    assert planes == sorted(planes, key=lambda a: int(a[1:]))  # a1 ... a9, each in one block
    for a in set(planes):
        own = [int(i.split("j")[1]) for i in ids if i.startswith(f"{a}j")]
        assert own == sorted(own) == list(range(1, len(own) + 1))
    js = json.loads(run_cli("carp", "--config", "config/formation_nine_ship.yaml", "--set", "wind.speed=5",
                            "--json").stdout)
    assert [p["id"] for p in js["footprint"]["landings"]] == ids
    east = {p["id"]: p["east"] for p in js["footprint"]["landings"]}
    assert all(abs(float(row.split(",")[1]) - east[row.split(",")[0]]) <= 0.005 for row in rows[1:])
