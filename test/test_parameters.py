"""Parameter registry, YAML loading and validation."""

import math

import pytest

from para_sim_ros.physics import config_text
from para_sim_ros.physics.parameters import SPECS, ConfigError, Scenario, load_yaml, parse_override


def test_every_config_loads_and_names_only_known_parameters(config_dir):
    for path in sorted(config_dir.glob("*.yaml")):
        values = load_yaml(path)
        assert set(values) <= set(SPECS), path
        Scenario.load(path)


def test_section3_config_holds_the_paper_values(config_dir):
    sc = Scenario.load(config_dir / "paper_section3.yaml")
    c = sc.parachute
    assert (c.nominal_diameter, c.system_length, c.pilot_drag_area, c.drag_area) == (11.7, 8.0, 0.95, 90.0)
    assert (sc.masses, sc.altitude, sc.speed) == ((95.0,), 1000.0, 100.0)


def test_one_canopy_parameter_set_across_configs(config_dir):
    shared = ("fill_constant", "initial_fill_fraction", "initial_drag_fraction",
              "added_mass_coefficient", "projected_diameter_ratio", "deployment_force", "pilot_mass")
    sets = {tuple(getattr(Scenario.load(p).parachute, k) for k in shared) for p in config_dir.glob("*.yaml")}
    assert len(sets) == 1
    assert sets == {tuple(SPECS[f"parachute.{k}"].default for k in shared)}


def test_eq5_beta_from_continuity():
    c = Scenario.load().parachute
    assert c.k1 * c.fill_distance + c.beta * (c.fill_distance - c.initial_fill_distance) ** 4 == pytest.approx(c.drag_area)
    assert c.beta > 0


@pytest.mark.parametrize(("key", "value", "field"), [
    ("stick.masses", [90.0, -1.0], "stick.masses[1]"),
    ("stick.masses", [0.0], "stick.masses[0]"),
    ("stick.masses", [5.0], "stick.masses[0]"),  # below the parachute's own mass
    ("stick.masses", [], "stick.masses"),
    ("parachute.drag_area", 0.0, "parachute.drag_area"),
    ("parachute.nominal_diameter", -2.0, "parachute.nominal_diameter"),
    ("parachute.system_length", 0.0, "parachute.system_length"),
    ("aircraft.speed", 0.0, "aircraft.speed"),
    ("aircraft.speed", math.nan, "aircraft.speed"),
    ("aircraft.altitude", math.inf, "aircraft.altitude"),
    ("aircraft.altitude", 10_990.0, "aircraft.altitude"),  # + elevation 500 m: above the troposphere
    ("stick.interval", -0.1, "stick.interval"),
    ("stick.queues", 3, "stick.queues"),
    ("stick.queues", 1.5, "stick.queues"),
    ("physics.dt_descent", 0.0015, "physics.dt_descent"),
    ("physics.start_phase", "gliding", "physics.start_phase"),
    ("no.such_key", 1.0, "no.such_key"),
])
def test_bad_values_name_the_field_and_range(key, value, field):
    overrides = {key: value}
    if key == "aircraft.altitude" and value == 10_990.0:
        overrides["drop_zone.elevation"] = 500.0
    with pytest.raises(ConfigError) as err:
        Scenario.from_values(overrides)
    assert err.value.name == field
    assert str(err.value).startswith(field + ":")


def test_zero_interval_is_legal_everyone_at_once():
    assert Scenario.from_values({"stick.interval": 0.0}).interval == 0.0


def test_range_message_gives_the_allowed_range():
    with pytest.raises(ConfigError, match=r"\(0, 250\] m/s"):
        Scenario.from_values({"aircraft.speed": -3})


def test_override_values_parse_as_yaml():
    assert parse_override("stick.masses=[90, 120]") == ("stick.masses", [90, 120])
    assert parse_override("aircraft.speed=60") == ("aircraft.speed", 60)
    with pytest.raises(ConfigError):
        parse_override("no_equals_sign")


def test_malformed_yaml_is_a_config_error(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**:\n  ros__parameters:\n    aircraft: {speed: [1, 2\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_yaml(bad)
    flat = tmp_path / "flat.yaml"
    flat.write_text("aircraft: {speed: 3}\n")
    with pytest.raises(ConfigError, match="ros__parameters"):
        load_yaml(flat)


def _read_both(text):
    """parse_yaml with libyaml and with PyYAML's Python loader: the value or the error's text, each."""
    out = []
    for lib in (True, False):
        saved, config_text.LIBYAML = config_text.LIBYAML, lib
        try:
            out.append(config_text.parse_yaml(text, field="f"))
        except ConfigError as exc:
            out.append(f"error: {exc}")
        finally:
            config_text.LIBYAML = saved
    return out


def test_libyaml_reads_what_the_python_loader_reads_and_refuses_what_it_refuses():
    assert config_text.LIBYAML  # PyYAML's wheels carry libyaml: the fast reader is the one used
    doc = ("a: 1e-3\nb: on\nc: 0x10\nd: [1, 2.5, .5e3, -1E+2, 5e2]\ne: ~\nf: 'x'\ng: {h: [true, no]}\n"
           "i: -12\nj: .inf\n")
    lib, py = _read_both(doc)
    assert lib == py == {"a": 0.001, "b": True, "c": 16, "d": [1, 2.5, 500.0, -100.0, 500.0], "e": None, "f": "x",
                         "g": {"h": [True, False]}, "i": -12, "j": math.inf}
    assert _read_both("") == [None, None]
    for text, needle in [("a: &x 1\nb: *x\n", "aliases (*name) are not accepted (line 2)"),
                         ("a: " + "[" * 64 + "]" * 64, "nested deeper than 64 levels"),  # 65 levels with a
                         ("a: " + "[" * 5000 + "]" * 5000, "nested deeper than 64 levels"),  # libyaml's own limit
                         ("a: 1\n---\nb: 2\n", "at line 2"), ("{a: 1", "not valid YAML at line"),
                         # two blocks of one key: PyYAML kept the last, rcl merges both (issue 33 item 7)
                         ("/**:\n  ros__parameters:\n    aircraft: {speed: 100.0}\n    aircraft: {altitude: 60.0}\n",
                          "key 'aircraft' appears twice in one mapping"),
                         ("- {a: 1, a: 2}\n", "key 'a' appears twice")]:
        lib, py = _read_both(text)
        assert needle in lib and needle in py, (text[:20], lib, py)
    # numbers YAML 1.1 reads and rcl does not: strings, as the nodes read them (a number parameter refuses them)
    lib, py = _read_both("a: 1_000\nb: 1:30\nc: [2_0, 1e-3]\nd: {a: 1}\ne: {a: 2}\n")
    assert lib == py == {"a": "1_000", "b": "1:30", "c": ["2_0", 0.001], "d": {"a": 1}, "e": {"a": 2}}
    with pytest.raises(ConfigError, match="aircraft.speed"):
        Scenario.load(None, {"aircraft.speed": config_text.parse_yaml("1_000", field="aircraft.speed")})
    lib, py = _read_both("- " * 63 + "x")  # 63 sequences and the scalar: 64 levels, read
    depth, v = 0, lib
    while isinstance(v, list):
        depth, v = depth + 1, v[0]
    assert lib == py and depth == 63 and v == "x"


@pytest.mark.parametrize(("name", "value"), [("physics.dt", 1e-7), ("publish_rate_hz", 1e-300)])
def test_steps_and_rates_that_cannot_run_are_out_of_range(name, value):
    with pytest.raises(ConfigError, match=rf"^{name}: .* is outside the allowed range"):
        Scenario.from_values({name: value})


def test_a_stick_larger_than_the_stated_limit_is_refused_before_anything_runs():
    from para_sim_ros.physics.parameters import MAX_SYSTEMS

    with pytest.raises(ConfigError, match=r"^stick.masses: 10001 systems: at most 10000"):
        Scenario.from_values({"stick.masses": [90.0] * (MAX_SYSTEMS + 1)})


def test_every_declared_rate_is_one_a_timer_can_run():
    # Issue 22 item 2: rcl keeps a timer's period in int64 ns; 1e-10 Hz inside (0, 100] overflowed it.
    from para_sim_ros.physics.parameters import SPECS

    rates = {name: spec for name, spec in SPECS.items() if spec.unit == "Hz"}
    assert set(rates) >= {"publish_rate_hz", "monitor.diagnostics_rate_hz", "simulator.diagnostics_rate_hz"}
    for name, spec in rates.items():
        assert spec.low is not None and spec.low > 0.0 and not spec.low_open, name
        assert 1e9 / spec.low < 2**63 - 1, name


def test_a_scenario_the_simulator_accepts_is_one_its_readers_accept():
    # Issue 22 item 1: one validator and one limit for the document the simulator latches.
    from para_sim_ros.errors import ConfigError
    from para_sim_ros.physics.parameters import checked_scenario, scenario_from_text

    values = {"stick.masses": [90.0, 120.0], "wind.profile": "table",
              "wind.table": [[0.0, 3.0, 270.0], [500.0, 6.0, 280.0]]}
    scenario, text = checked_scenario(values)
    again = scenario_from_text(text, field="airdrop/scenario")
    assert again.masses == scenario.masses and again.values == scenario.values
    rows = [[10.0 + 0.01 * k, 5.0, 270.0] for k in range(100_000)]  # accepted row by row, 6 MB as a document
    with pytest.raises(ConfigError, match=r"airdrop/scenario: the scenario document would be (over )?[\d,]+ bytes"):
        checked_scenario({**values, "wind.table": rows})
    rows = [[10.0 + 0.01 * k, 5.0, 270.0] for k in range(40_000)]  # under the quick bound, over once written out
    with pytest.raises(ConfigError, match=r"the scenario document would be [\d,]+ bytes, above"):
        checked_scenario({**values, "wind.table": rows})


def test_a_whole_number_parameter_takes_its_documented_maximum():
    # Issue 22 item 12: 2**63 - 1 compared as a float is 2**63, and wind.seed's maximum was refused.
    from para_sim_ros.physics.parameters import check_value

    assert check_value("wind.seed", 2**63 - 1) == 2**63 - 1
    sc = Scenario.from_values({"wind.seed": 2**63 - 1, "wind.speed": 5.0, "wind.turbulence": "light"})
    assert sc.wind is not None
    for bad in (2**63, -1):
        with pytest.raises(ConfigError, match=r"^wind.seed: .* outside the allowed whole numbers \[0, 9223372036854775807\]"):
            check_value("wind.seed", bad)


@pytest.mark.parametrize("text", ["root:*:19000:0:99999:7:::\ndaemon:*:19000:0:99999:7:::\n",
                                  "secret-key-1234: hunter2\n", "{1: 2}\n", "[1, 2]\n"])
def test_a_file_that_is_no_parameter_file_is_refused_without_quoting_it(tmp_path, text):
    from para_sim_ros.physics.registry import load_yaml

    path = tmp_path / "foreign"
    path.write_text(text)
    with pytest.raises(ConfigError) as err:
        load_yaml(path)
    message = str(err.value)
    assert str(path) in message
    for word in ("root", "19000", "secret", "hunter2"):
        assert word not in message.replace(str(path), ""), message


def test_a_misnamed_section_of_a_parameter_file_is_named(tmp_path):
    from para_sim_ros.physics.registry import load_yaml

    path = tmp_path / "p.yaml"
    path.write_text("/**:\n  ros__parameters: {}\n/team2/simulator:\n  ros_parameters: {}\n")
    with pytest.raises(ConfigError, match="section '/team2/simulator' has no ros__parameters"):
        load_yaml(path)
