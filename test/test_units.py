"""physics/units.py: values typed with a unit (130kt, 1250ft, 250lb), in the registry, the CLI and a node."""

from __future__ import annotations

import json
import os
import subprocess

import pytest
from conftest import executable, run_cli

from para_sim_ros.errors import ConfigError
from para_sim_ros.physics import units
from para_sim_ros.physics.registry import check_value, conversions


@pytest.mark.parametrize(("name", "text", "si"), [
    ("aircraft.speed", "130kt", 130 * 1852 / 3600),
    ("aircraft.speed", "130 kn", 130 * 1852 / 3600),
    ("aircraft.speed", "150mph", 150 * 1609.344 / 3600),
    ("wind.speed", "15 km/h", 15 / 3.6),
    ("aircraft.altitude", "1250ft", 381.0),
    ("aircraft.altitude", "1.25e3 ft", 381.0),
    ("stick.exit_width", "8.2ft", 8.2 * 0.3048),
    ("parachute.canopy_mass", "12.5lb", 12.5 * 0.45359237),
])
def test_a_value_typed_with_a_unit_is_its_exact_si_value(name, text, si):
    assert check_value(name, text) == pytest.approx(si, rel=1e-15)


def test_lists_take_a_unit_on_every_entry_or_none():
    assert check_value("stick.masses", ["200lb", "90kg"]) == pytest.approx([90.718474, 90.0], rel=1e-15)
    with pytest.raises(ConfigError, match="stick.masses.*every entry a unit"):
        check_value("stick.masses", ["200lb", 90.0])  # rcl could not hold it: one type a list


@pytest.mark.parametrize(("name", "text", "needle"), [
    ("aircraft.speed", "130knots", "kt, kn, mph"),  # an unknown unit: the ones it takes
    ("aircraft.speed", "fast", "for example 130kt"),
    ("aircraft.speed", "600kt", "600kt = 308.667 is outside the allowed range (0, 250] m/s"),
    ("stick.interval", "3s", "expected a number in [0, 600] s"),  # a time takes no unit
    ("aircraft.altitude", "1250lb", "ft"),  # a mass for a length
])
def test_a_wrong_unit_names_the_field_and_what_it_takes(name, text, needle):
    with pytest.raises(ConfigError) as err:
        check_value(name, text)
    assert str(err.value).startswith(name) and needle in str(err.value), str(err.value)


def test_each_converted_value_is_echoed_once_with_both_units():
    lines = conversions({"aircraft.speed": "130kt", "stick.masses": ["200lb", "198lb"], "aircraft.altitude": 1000.0})
    assert lines == ["aircraft.speed = 130kt = 66.8778 m/s", "stick.masses[0] = 200lb = 90.7185 kg",
                     "stick.masses[1] = 198lb = 89.8113 kg"]


def test_the_aviation_display_writes_feet_knots_and_pounds():
    av = units.AVIATION
    assert av.value(381.0, "m") == pytest.approx(1250.0) and av.unit("m") == "ft"
    assert av.value(130 * units.KNOT, "m/s") == pytest.approx(130.0) and av.unit("m/s") == "kt"
    assert av.value(units.POUND * 200, "kg") == pytest.approx(200.0) and av.unit("kg") == "lb"
    assert units.SI.value(5.0, "m") == 5.0 and units.SI.unit("m/s") == "m/s"


def test_jump_in_knots_and_feet_is_the_jump_in_si_and_prints_aviation_units():
    typed = run_cli("jump", "--set", "aircraft.speed=130kt", "--set", "aircraft.altitude=1250ft", "--json")
    si = run_cli("jump", "--set", f"aircraft.speed={130 * 1852 / 3600!r}", "--set", "aircraft.altitude=381.0",
                 "--json")
    assert typed.returncode == si.returncode == 0, typed.stderr + si.stderr
    assert json.loads(typed.stdout) == json.loads(si.stdout)
    said = [line for line in typed.stderr.splitlines() if "compiling the simulation kernels" not in line
            and "not given, so the defaults" not in line]
    assert said == ["para-sim: aircraft.speed = 130kt = 66.8778 m/s", "para-sim: aircraft.altitude = 1250ft = 381 m"]
    table = run_cli("jump", "--config", "config/formation_nine_ship.yaml", "--set", "aircraft.speed=130kt",
                    "--set", "aircraft.altitude=1250ft", "--units", "aviation")
    assert table.returncode == 0, table.stderr
    assert "aircraft 130.0 kt at 1250 ft above the drop zone" in table.stdout
    assert " ft < " in table.stdout.splitlines()[0] and "v2 kt" in table.stdout and "crit ft" in table.stdout


def test_a_node_takes_a_value_with_a_unit_and_says_it_once():
    r = subprocess.run([executable("simulator"), "--ros-args", "-p", "aircraft.speed:=130kt", "-p",
                        "aircraft.altitude:=400ft", "-p", "stick.masses:=['200lb', '180lb']", "-p",
                        "exit_when_landed:=true", "-p", "real_time_factor:=0.0"],
                       capture_output=True, text=True, timeout=300, env=os.environ.copy())
    text = r.stdout + r.stderr
    assert r.returncode == 0, text[-3000:]
    assert text.count("aircraft.speed = 130kt = 66.8778 m/s") == 1, text[-3000:]
    assert "stick.masses[1] = 180lb = 81.6466 kg" in text


def test_plan_takes_its_speed_and_altitude_in_knots_and_feet():
    typed = run_cli("plan", "--masses", "90,120", "--speed", "130kt", "--altitude", "1250ft", "--json")
    si = run_cli("plan", "--masses", "90,120", "--speed", repr(130 * 1852 / 3600), "--altitude", "381", "--json")
    assert typed.returncode == si.returncode == 0, typed.stderr + si.stderr
    assert json.loads(typed.stdout)["exit_times"] == json.loads(si.stdout)["exit_times"]
    assert "aircraft.speed = 130kt = 66.8778 m/s" in typed.stderr
    bad = run_cli("plan", "--masses", "90", "--speed", "130knots")
    assert bad.returncode == 2 and "aircraft.speed" in bad.stderr and "Traceback" not in bad.stderr


def test_carp_reads_in_feet_and_knots_and_its_json_stays_si():
    si = run_cli("carp", "--set", "wind.speed=5", "--json")
    av = run_cli("carp", "--set", "wind.speed=5", "--units", "aviation")
    assert si.returncode == av.returncode == 0, si.stderr + av.stderr
    release = json.loads(si.stdout)["release"]
    first = av.stdout.splitlines()[0]
    assert first == f"release (first exit) at E {release[0] / 0.3048:.1f} ft, N {release[1] / 0.3048:.1f} ft from the target"
    gs = json.loads(si.stdout)["ground_speed"]
    assert f"ground speed {gs / units.KNOT:.1f} kt" in av.stdout
