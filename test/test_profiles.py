"""Model profiles (physics/profiles.py): one parameter sets every inflation constant, never a mixed set."""

import pytest
import yaml

from para_sim_ros.errors import ConfigError
from para_sim_ros.physics.parameters import SPECS, Scenario, checked_scenario, scenario_from_text
from para_sim_ros.physics.profiles import DEFAULT_PROFILE, PROFILE_KEYS, PROFILES

FIELDS = {k: k.split(".", 1)[1] for k in PROFILE_KEYS}


def _constants(sc):
    return {k: getattr(sc.parachute, f) for k, f in FIELDS.items()}


def test_every_profile_sets_every_key_and_the_registry_accepts_them():
    assert DEFAULT_PROFILE == "paper" and SPECS["model"].default == "paper"
    assert set(SPECS["model"].choices) == set(PROFILES)
    for name, values in PROFILES.items():
        assert set(values) == set(PROFILE_KEYS), name
        Scenario.from_values(dict(values))  # each value inside its registry range


def test_the_default_is_the_papers_model_and_the_other_profile_changes_every_constant_that_differs():
    paper, fill = Scenario.from_values({}), Scenario.from_values({"model": "fill_time"})
    assert _constants(paper) == dict(PROFILES["paper"])
    assert _constants(fill) == dict(PROFILES["fill_time"])
    assert paper.parachute.inflation_law == "distance" and fill.parachute.inflation_law == "time"
    assert fill.parachute.fill_constant == 8.0  # Knacke's solid flat circular
    assert paper.values["model"] == "paper" and fill.values["model"] == "fill_time"


@pytest.mark.parametrize("config", ["paper_section3.yaml", "validation_c9.yaml", "validation_deployment.yaml",
                                    "two_queue_stick.yaml", "montecarlo_stick.yaml"])
def test_no_config_pins_a_profile_constant(config_dir, config):
    # A config that wrote a profile's constant out would leave a mixed set when the profile changes.
    text = (config_dir / config).read_text()
    tree = yaml.safe_load(text)["/**"]["ros__parameters"]
    assert not set(FIELDS.values()) & set(tree.get("parachute", {})), config
    sc = Scenario.load(config_dir / config, {"model": "fill_time"})
    assert _constants(sc) == dict(PROFILES["fill_time"]), config


def test_a_value_given_explicitly_wins_and_an_unset_one_is_the_profiles():
    sc = Scenario.from_values({"model": "fill_time", "parachute.initial_fill_fraction": 0.3,
                               "parachute.fill_constant": None})  # a node's unset parameter
    assert sc.parachute.initial_fill_fraction == 0.3  # given: the caller's
    assert sc.parachute.fill_constant == 8.0 != SPECS["parachute.fill_constant"].default  # unset: the profile's
    assert sc.parachute.inflation_law == "time"


def test_an_unknown_profile_names_the_field_and_the_choices():
    with pytest.raises(ConfigError) as e:
        Scenario.from_values({"model": "exact"})
    assert "model" in str(e.value) and "paper" in str(e.value) and "fill_time" in str(e.value)


def test_the_scenario_document_carries_the_constants_flown():
    # A reader of airdrop/scenario (monitor, analyze) gets the profile's constants written out.
    values = {"model": "fill_time", "stick.masses": [90.0, 95.0], "parachute.initial_fill_fraction": None}
    sc, text = checked_scenario(values)
    doc = yaml.safe_load(text)["/**"]["ros__parameters"]
    assert doc["model"] == "fill_time" and doc["parachute.initial_fill_fraction"] == 0.5
    again = scenario_from_text(text, field="airdrop/scenario")
    assert again.parachute == sc.parachute and again.parachute.inflation_law == "time"
