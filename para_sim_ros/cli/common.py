"""What every `para-sim` command shares: the parser that reports a usage error in one line, --config/--set."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Mapping, Sequence
from typing import Any, NoReturn

from para_sim_ros.errors import ConfigError, UsageError
from para_sim_ros.physics.parameters import Scenario, check_value, conversions, load_yaml, parse_override


class Parser(argparse.ArgumentParser):
    """argparse that reports a usage error as one line and exit status 2."""

    def error(self, message: str) -> NoReturn:
        """Raise the usage error (main prints it in one line, exit 2)."""
        raise UsageError(self.prog, message)


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """Load --config and apply every --set override (names as in DESIGN §5); a value typed with a unit is said once."""
    return load_scenario(args.config, args.set or [])


def load_scenario(config: str | None, sets: Sequence[str] = (), overrides: Mapping[str, Any] | None = None) -> Scenario:
    """The scenario of a --config file, --set overrides and a command's own; a value typed with a unit is said once.

    Each value typed with a unit (``130kt``) is echoed on stderr with its SI value.
    """
    given = dict(overrides or {})
    for text in sets:
        key, value = parse_override(text)
        given[key] = value
    for key, value in given.items():
        check_value(key, value)
    values = {**(load_yaml(config) if config is not None else {}), **given}
    scenario = Scenario.from_values(values)
    NOTICES.extend(conversions(values))
    left_out = defaults_used(values, scenario)
    if left_out:
        NOTICES.append(f"not given, so the defaults: {'; '.join(left_out)}")
    return scenario


#: What the inputs' reading has to say (a value converted from its unit, the defaults a run took), said by
#: ``say_notices`` once the command has succeeded (cli.main): bad input, found at any point of a run (a stick
#: that cannot be flown is found flying it), stays one line and nothing else.
NOTICES: list[str] = []


def say_notices() -> None:
    """Print the pending notices on stderr, once each."""
    for line in NOTICES:
        print(f"para-sim: {line}", file=sys.stderr)
    NOTICES.clear()


def defaults_used(values: Mapping[str, Any], scenario: Scenario) -> list[str]:
    """What a run took from the defaults for each block it needs that the inputs left out entirely, in a phrase each.

    A config holding only ``aircraft.speed`` flies the default stick: it is said, once.
    """
    given = {name.split(".", 1)[0] for name in values}
    said = []
    if "stick" not in given and "formation" not in given:
        masses = ", ".join(f"{m:g}" for m in scenario.masses)
        said.append(f"stick.* ({len(scenario.masses)} systems of [{masses}] kg, {scenario.queues} queue(s), "
                    f"{scenario.interval:g} s apart)")
    if "aircraft" not in given:
        said.append(f"aircraft.* ({scenario.speed:g} m/s at {scenario.altitude:g} m)")
    if "parachute" not in given and "model" not in given:
        said.append("parachute.* (the paper's §3.1 canopy, D0 "
                    f"{scenario.parachute.nominal_diameter:g} m, model {scenario.values['model']})")
    return said


#: A study seed S: run i draws from SeedSequence([S, i]) (numpy takes any whole number >= 0; 63 bits is plenty).
SEED_LIMIT = 2**63


def check_seed(seed: int) -> int:
    """The --seed of a study, checked: a whole number in [0, 2^63)."""
    if not 0 <= seed < SEED_LIMIT:
        raise ConfigError("--seed", f"expected a whole number in [0, 2^63), got {seed}")
    return seed


def json_text(value: Any, *, indent: int = 0) -> str:
    """The --json output: objects indented two spaces, each object in a list of objects on one line.

    A record per line reads and greps as well as an indented one, and json's C encoder writes
    it (it takes no indent): a 1,000-jumper `jump` printed in 20 ms, not 55 ms.
    """
    pad = " " * indent
    if isinstance(value, dict) and value:
        items = [f'{pad}  {json.dumps(str(k))}: {json_text(v, indent=indent + 2)}' for k, v in value.items()]
        return "{\n" + ",\n".join(items) + f"\n{pad}}}"
    if isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
        return "[\n" + ",\n".join(f"{pad}  {json.dumps(v)}" for v in value) + f"\n{pad}]"
    return json.dumps(value)
