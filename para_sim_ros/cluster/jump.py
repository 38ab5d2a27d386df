"""One stick or formation flown offline with its pair analysis: the JSON object of `para-sim jump` (DESIGN §7).

Shared by the command line and the formation planner (cluster.formation_plan), so neither the
planner imports the CLI nor the CLI holds the analysis. The engine and the ledger are imported
when a jump is flown, not when this module is (the CLI's start-up stays light).
"""

from __future__ import annotations

from typing import Any

from para_sim_ros.physics.parameters import Scenario

#: The per-jumper results of a jump, in the order of its table and JSON.
JUMPER_FIELDS = ("exit_time", "line_stretch_time", "line_stretch_speed", "full_inflation_time",
                 "full_inflation_speed", "peak_snatch_force", "peak_opening_force", "landing_time",
                 "landing_speed", "landing_x", "landing_y")


def jump_result(scenario: Scenario, *, trajectory: bool = False) -> tuple[dict[str, Any], Any]:
    """Simulate the scenario's stick; the DESIGN §7 JSON object and the Run (trajectory if asked).

    It opens with the verdict by the paper's criterion and every criterion's (cluster.criteria),
    judged over the adjacent pairs of each stick; each pair says which criteria it fails.

    With a formation the object also has ``formation``: each aircraft as flown and, per pair of
    aircraft, the closest cross-stick pair and its breaches (cluster.crossings).
    """
    from para_sim_ros.cluster.criteria import verdict, verdicts, with_criteria
    from para_sim_ros.cluster.crossings import aircraft_pairs, formation_block, split_reports
    from para_sim_ros.cluster.pairs import fly_stick
    from para_sim_ros.cluster.schedule import build_stick

    run, tracker = fly_stick(build_stick(scenario), dt=scenario.dt, dt_descent=scenario.dt_descent,
                             trajectory=trajectory, wind=scenario.wind)
    s = run.summary
    jumpers = [{"id": sys_.id, "mass": sys_.mass, **s.row(k, JUMPER_FIELDS)} for k, sys_ in enumerate(run.systems)]
    within, cross = split_reports(run.systems, tracker.reports())
    # Every pair, not only adjacent ones: each span spent closer than its Eq. 6 distance.
    spans = tracker.breaches()
    pairs = with_criteria([p.as_dict() for p in within])
    result: dict[str, Any] = {"verdict": verdict(pairs), "criteria": verdicts(pairs), "jumpers": jumpers,
                              "pairs": pairs, "breaches": [b.as_dict() for b in spans]}
    if scenario.formation:
        result["formation"] = {**formation_block(scenario, run.systems),
                               "aircraft_pairs": aircraft_pairs(run.systems, cross, spans, s)}
    return result, run
