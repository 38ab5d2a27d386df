"""Wind, heading and release point: profiles, Galilean invariance, shear drift, rotation, bad tables."""

import numpy as np
import pytest
from conftest import run_cli

from para_sim_ros.cli import jump_result
from para_sim_ros.physics.parameters import ConfigError, Scenario
from para_sim_ros.physics.wind import components, wind_table

BASE = {"aircraft.altitude": 400.0, "stick.masses": [70.0, 145.0], "stick.queues": 1, "stick.interval": 0.4}


def _jump(**values):
    result, run = jump_result(Scenario.from_values({**BASE, **values}))
    return result, run.summary


def test_directions_are_meteorological():
    e, n = components(10.0, 270.0)  # from the west: blows toward the east
    assert (float(e), float(n)) == pytest.approx((10.0, 0.0), abs=1e-12)
    e, n = components(10.0, 0.0)  # from the north: blows toward the south
    assert (float(e), float(n)) == pytest.approx((0.0, -10.0), abs=1e-12)


def test_zero_wind_gives_the_calm_results_exactly():
    calm, _ = _jump()
    still, _ = _jump(**{"wind.profile": "table", "wind.table": [[0.0, 0.0, 90.0], [2000.0, 0.0, 180.0]]})
    assert still == calm


def test_a_constant_wind_drifts_each_landing_by_wind_times_time_since_the_first_exit():
    _, calm = _jump()
    windy, s = _jump(**{"wind.speed": 5.0, "wind.direction": 270.0})
    # The aircraft flies in the same air: everything, aboard or not, moves with the wind.
    assert np.allclose(s.landing_x - calm.landing_x, 5.0 * calm.landing_time, atol=1e-6)
    assert np.allclose(s.landing_y, calm.landing_y, atol=1e-9)
    assert np.allclose(s.landing_time, calm.landing_time, atol=1e-9)
    calm_pairs, _ = _jump()
    assert [p["critical_distance"] for p in windy["pairs"]] == pytest.approx(
        [p["critical_distance"] for p in calm_pairs["pairs"]], abs=1e-6)


def test_in_a_shear_the_heavier_system_drifts_less_by_the_wind_along_its_own_descent():
    _, calm = _jump()
    shear = {"wind.profile": "power", "wind.speed": 8.0, "wind.reference_height": 10.0, "wind.exponent": 0.143,
             "wind.direction": 0.0}
    _, s = _jump(**shear)
    drift = -(s.landing_y - calm.landing_y)  # from the north: toward -y
    assert np.all(drift > 0.0)
    assert drift[1] < drift[0]  # 145 kg lands sooner than 70 kg: less time in the wind
    # The drift is the wind along the jumper's own (calm) descent, integrated over time.
    _, run = jump_result(Scenario.from_values(BASE), trajectory=True)
    z, e, n = wind_table(Scenario.from_values({**BASE, **shear}).values, top=400.0)
    tr = run.trajectory
    for j in range(2):
        air = (tr.t >= run.summary.exit_time[j]) & (tr.t <= run.summary.landing_time[j])
        expected = -np.trapezoid(np.interp(tr.z[air, j], z, n), tr.t[air])
        assert drift[j] == pytest.approx(expected, rel=0.03)


def test_heading_rotates_the_drop_and_release_places_it():
    _, east = _jump()
    _, north = _jump(**{"aircraft.heading": 0.0, "aircraft.release": [100.0, -50.0]})
    assert np.allclose(north.landing_y + 50.0, east.landing_x, atol=1e-9)
    assert np.allclose(north.landing_x - 100.0, -east.landing_y, atol=1e-9)


@pytest.mark.parametrize(("table", "field", "text"), [
    ([[0.0, 2.0, 90.0], [500.0, 3.0, 90.0], [300.0, 4.0, 90.0]], "wind.table[2]", "sorted by increasing height"),
    ([[0.0, -2.0, 90.0]], "wind.table[0]", "speed -2 m/s is outside"),
    ([[0.0, 2.0, 360.0]], "wind.table[0]", "outside [0, 360)"),
    ([[0.0, 2.0]], "wind.table[0]", "expected 3 numbers"),
])
def test_a_malformed_wind_table_is_refused_naming_the_row(table, field, text):
    with pytest.raises(ConfigError, match=rf"^{field.replace('[', '.').replace(']', '.')}: .*{text.replace('[', '.').replace(')', '.')}"):
        Scenario.from_values({"wind.profile": "table", "wind.table": table})


def test_the_cli_refuses_a_bad_table_with_exit_2_and_reads_a_csv_sounding(tmp_path):
    r = run_cli("jump", "--set", "wind.profile=table", "--set", "wind.table=[[0, 2, 90], [0, 3, 90]]")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "wind.table[1]" in r.stderr, r.stderr
    sounding = tmp_path / "sounding.csv"
    sounding.write_text("height_m,speed_m_s,from_deg\n0,4,270\n1000,4,270\n")
    r = run_cli("jump", "--json", "--set", "aircraft.altitude=300", "--set", "stick.masses=[95]",
                "--set", "wind.profile=table", "--set", f"wind.table_file={sounding}")
    assert r.returncode == 0, r.stderr
    bad = tmp_path / "bad.csv"
    bad.write_text("0,4,270\n10,four,270\n")
    r = run_cli("jump", "--set", "wind.profile=table", "--set", f"wind.table_file={bad}")
    assert r.returncode == 2 and "wind.table_file" in r.stderr and "line 2" in r.stderr, r.stderr


def test_a_file_that_is_not_a_sounding_is_never_quoted_and_is_read_once(tmp_path):
    # Issue 22 items 3, 4: the refusal says the line and what was expected, never what it holds;
    # the values keep the sounding's rows, not its path (nothing re-reads it after it changed).
    from para_sim_ros.physics.parameters import scenario_from_text, scenario_text

    secret = tmp_path / "secret.env"
    secret.write_text("0,4,270\nexport TOKEN=hunter2-s3cr3t\n")
    with pytest.raises(ConfigError) as exc:
        Scenario.from_values({"wind.profile": "table", "wind.table_file": str(secret)})
    assert "line 2" in str(exc.value) and "hunter2" not in str(exc.value) and "TOKEN" not in str(exc.value)
    sounding = tmp_path / "sounding.csv"
    sounding.write_text("height_m,speed_m_s,from_deg\n0,4,270\n1000,6,280\n")
    sc = Scenario.from_values({"wind.profile": "table", "wind.table_file": str(sounding)})
    assert sc.values["wind.table_file"] == "" and sc.values["wind.table"] == [0.0, 4.0, 270.0, 1000.0, 6.0, 280.0]
    sounding.unlink()  # gone: the scenario, its document and a re-validation do not need it
    again = scenario_from_text(scenario_text(sc.values), field="airdrop/scenario")
    assert np.array_equal(again.wind[1], sc.wind[1]) and np.array_equal(again.wind[2], sc.wind[2])
    forged = scenario_text({**sc.values, "wind.table": [], "wind.table_file": str(secret)})
    with pytest.raises(ConfigError, match="never a file path") as exc:  # a reader opens no path it hears
        scenario_from_text(forged, field="airdrop/scenario")
    assert "hunter2" not in str(exc.value)


def test_the_kernels_wind_lookup_is_the_binary_searchs_interval_at_every_height():
    """dynamics.wind_at finds z's interval from wind.buckets: the same interval as np.searchsorted everywhere.

    Heights on the turbulence's uneven grid and a few far apart; z at every height, a hair
    either side of it, and at random; values and gradients compared exactly (the same arithmetic).
    """
    from para_sim_ros.physics.dynamics import wind_at
    from para_sim_ros.physics.wind import buckets

    rng = np.random.default_rng(3)
    for wz in (np.array([0.0, 2.0]), np.array([0.0, 1.0, 1.5, 40.0, 41.0, 900.0]),
               np.unique(np.concatenate([[0.0], np.geomspace(2.0, 1000.0, 60), np.arange(0.0, 1050.0, 5.0)]))):
        we, wn = rng.normal(size=(3, wz.size)), rng.normal(size=(3, wz.size))
        wb = buckets(wz)
        zs = np.concatenate([wz, np.nextafter(wz, np.inf), np.nextafter(wz, -np.inf), rng.uniform(-5.0, wz[-1] + 5, 500)])
        for z in zs:
            for r in range(3):
                got = wind_at(float(z), wz, we, wn, wb, r)
                if z <= wz[0] or z >= wz[-1]:
                    k = 0 if z <= wz[0] else wz.size - 1
                    assert got == (we[r, k], wn[r, k], 0.0, 0.0)
                    continue
                i = int(np.searchsorted(wz, z)) - 1
                h = wz[i + 1] - wz[i]
                f = (z - wz[i]) / h
                assert got == (we[r, i] + f * (we[r, i + 1] - we[r, i]), wn[r, i] + f * (wn[r, i + 1] - wn[r, i]),
                               (we[r, i + 1] - we[r, i]) / h, (wn[r, i + 1] - wn[r, i]) / h)
    assert wind_at(float("nan"), wz, we, wn, wb, 0)[2:] == (0.0, 0.0)  # a bad state reads the edge, never past it
