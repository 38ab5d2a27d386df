"""The studies of a stick's spread: `para-sim plan` and `para-sim montecarlo`.

`plan`: exit order and gaps, to a margin over Eq. 6, a clearance or a probability;
`montecarlo`: the probabilities and footprints of a dispersed stick.
"""

from __future__ import annotations

import argparse
import itertools
import math
import os
import signal
import sys
from dataclasses import replace
from typing import Any

from para_sim_ros.cli.common import check_seed, json_text, load_scenario
from para_sim_ros.errors import DISAGREE, ConfigError, UsageError
from para_sim_ros.physics.parameters import Scenario

#: How far below its objective (m) a re-flown plan may come and still meet it: the gaps were priced by the same
#: ledger, the stick's own sample grid moving the leader's Hermite knots by well under a millimetre.
OBJECTIVE_TOLERANCE = 1e-3


def _masses(text: str) -> list[float]:
    """--masses 90,120,70: a comma-separated list of positive kg."""
    try:
        values = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise ConfigError("--masses", f"{text!r} is not a comma-separated list of kg") from None
    if not values:
        raise ConfigError("--masses", "give at least one mass, kg")
    return values


def cmd_plan(args: argparse.Namespace) -> int:
    """`para-sim plan`: an order and gaps keeping adjacent pairs beyond margin × Eq. 6."""
    from para_sim_ros.cluster.criteria import headline, verdict, with_criteria
    from para_sim_ros.cluster.pairs import fly_stick
    from para_sim_ros.cluster.planner import plan, stick_for

    if args.formation is not None:
        return _plan_formation(args)
    if args.masses is None:
        raise UsageError("--masses", "give the stick's masses, kg (or --formation with a formation --config)")
    masses = _masses(args.masses)
    overrides = {"stick.masses": masses, "stick.queues": args.queues, "stick.exit_width": args.exit_width}
    if args.speed is not None:
        overrides["aircraft.speed"] = args.speed
    if args.altitude is not None:
        overrides["aircraft.altitude"] = args.altitude
    scenario = load_scenario(args.config, overrides=overrides)
    if scenario.formation:
        raise UsageError("--config", "has a formation: plan its spacing with --formation, or one stick's order "
                         "and gaps with a config of one aircraft")
    if args.dispersion is not None or args.probability is not None:
        return _plan_under_uncertainty(args, scenario, masses)
    planned, baselines = plan(scenario, masses, margin=args.margin, min_interval=args.min_interval,
                              objective=args.objective, min_clearance=args.min_clearance, resolution=args.resolution)

    def describe(schedule):  # noqa: ANN001, ANN202 - local
        _, tracker = fly_stick(stick_for(scenario, schedule), dt=scenario.dt, dt_descent=scenario.dt_descent,
                               wind=scenario.wind)
        pairs = with_criteria([p.as_dict() for p in tracker.reports()])
        clearance = args.objective == "clearance"
        value = (lambda p: p["critical_clearance"]) if clearance else (lambda p: p["critical_distance"])
        need = (lambda p: args.min_clearance) if clearance else (lambda p: args.margin * p["safety_distance"])
        # the re-flown stick against the plan's own objective: the pair furthest below it (or nearest to it)
        worst = min(pairs, key=lambda p: (value(p) if value(p) is not None else -math.inf) - need(p), default=None)
        short = None if worst is None or value(worst) is None else need(worst) - value(worst)
        return {"name": schedule.name, "verdict": verdict(pairs), "order": list(schedule.order),
                "exit_times": list(schedule.exit_times), "pairs": pairs, "last_exit_time": schedule.last_exit_time,
                "worst_pair": worst, "meets_objective": short is not None and short <= OBJECTIVE_TOLERANCE,
                "short_of_objective_m": None if short is None else max(short, 0.0)}

    result = describe(planned)
    result["margin"] = args.margin
    result["resolution"] = args.resolution
    result["objective"] = args.objective
    if args.objective == "clearance":
        result["min_clearance"] = args.min_clearance
    result["baselines"] = [describe(b) for b in baselines]
    if args.json:
        print(json_text(result))
        return 0
    goal = (f"clearance at line stretch >= {args.min_clearance:g} m" if args.objective == "clearance"
            else f"margin {args.margin:g} × Eq. 6 safety distance")
    print(f"the planned schedule: {headline(result['verdict'])}")
    w = result["worst_pair"]
    if w is not None:
        short = result["short_of_objective_m"]
        state = ("meets" if result["meets_objective"] else
                 f"is NOT JUDGED at {w['leader']}-{w['follower']} (no value there) against" if short is None else
                 f"MISSES by {short:.2f} m at {w['leader']}-{w['follower']}")
        print(f"its gaps rounded up to {args.resolution:g} s and the stick re-flown: it {state} its objective ({goal})")
    print(f"{goal}; speed {scenario.speed:g} m/s, altitude "
          f"{scenario.altitude:g} m, {scenario.queues} queue(s), door minimum {args.min_interval:g} s\n")
    print(f"{'schedule':<40} {'last exit s':>11} {'worst pair':>11} {'crit m':>7} {'needed m':>8} {'clear m':>7}"
          "  order (kg) / gaps (s)")
    for item in [result, *result["baselines"]]:
        w = item["worst_pair"]
        gaps = [round(b - a, 6) for a, b in itertools.pairwise(item["exit_times"])]
        wp = f"{w['leader']}-{w['follower']}" if w else "-"
        crit = f"{w['critical_distance']:7.2f}" if w else "      -"
        need = args.min_clearance if args.objective == "clearance" else (args.margin * w["safety_distance"] if w else 0)
        needed = f"{need:8.2f}" if w else "       -"
        clear = f"{w['critical_clearance']:7.2f}" if w and w["critical_clearance"] is not None else "      -"
        print(f"{item['name']:<40} {item['last_exit_time']:11.3f} {wp:>11} {crit} {needed} {clear}  "
              f"{'-'.join(f'{m:g}' for m in item['order'])} / {gaps}")
    return 0


def _plan_under_uncertainty(args: argparse.Namespace, scenario: Scenario, masses: list[float]) -> int:
    """`plan --dispersion F --probability P`: gaps from per-run pricing, checked by a Monte Carlo."""
    from para_sim_ros.cluster import dispersion as disp
    from para_sim_ros.cluster.mc_output import summarize
    from para_sim_ros.cluster.montecarlo import StudyLost, run_study
    from para_sim_ros.cluster.pairs import safety_distance_eq6
    from para_sim_ros.cluster.planner import plan
    from para_sim_ros.cluster.risk_plan import risk_plan

    if args.dispersion is None or args.probability is None:
        raise UsageError("--probability", "planning under uncertainty needs both --dispersion F and --probability P")
    d = disp.load(args.dispersion)
    check_seed(args.seed)
    schedule, cost = risk_plan(scenario, masses, d, probability=args.probability, margin=args.margin,
                               min_interval=args.min_interval, runs=args.runs, seed=args.seed,
                               criterion=args.criterion, resolution=args.resolution)
    deterministic, _ = plan(scenario, masses, margin=args.margin, min_interval=args.min_interval,
                            resolution=args.resolution)
    schedule = replace(schedule, name=f"THE PLAN: P <= {args.probability:g} per pair")
    deterministic = replace(deterministic, name="for comparison: no dispersion")
    need = args.margin * safety_distance_eq6(leader=scenario.parachute, follower=scenario.parachute)

    key = "p_critical_below_eq6" if args.criterion == "critical_distance" else "p_breach"

    def check(s) -> dict[str, Any]:  # noqa: ANN001 - a Schedule
        sc = Scenario.from_values({**scenario.values, "stick.masses": list(s.order),
                                   "stick.exit_times": list(s.exit_times)})
        study = run_study(sc, d, runs=args.runs, seed=args.seed + 1, batch=64, workers=args.workers)
        if study.interrupted or study.lost:  # a check on fewer runs than asked is no check of the target
            raise KeyboardInterrupt if study.interrupted else StudyLost(f"the plan's check {study.lost}")
        ids = [f"j{k + 1:02d}" for k in range(len(s.order))]
        mc = summarize(study, ids=ids, safety=[need] * (len(ids) - 1), margin=args.margin)
        worst = max((p[key] or 0.0 for p in mc["pairs"]), default=0.0)
        return {"name": s.name, "order": list(s.order), "exit_times": list(s.exit_times),
                "meets_target": worst <= args.probability,
                "last_exit_time": s.last_exit_time, "check_runs": mc["runs"], "check_seed": args.seed + 1,
                "criterion": args.criterion, "worst_p": worst,
                "pairs": [{k: p[k] for k in ("leader", "follower", "p_breach", "p_breach_ci95", "p_critical_below_eq6",
                                             "p_critical_below_eq6_ci95")} for p in mc["pairs"]],
                "p_any_breach": mc["p_any_breach"], "p_any_breach_ci95": mc["p_any_breach_ci95"]}

    distinct = sorted(set(masses))
    result = {"probability": args.probability, "margin": args.margin, "runs": args.runs, "seed": args.seed,
              "resolution": args.resolution,
              "gap_needed": {f"{a:g}->{b:g}": float(cost[i, j]) for i, a in enumerate(distinct)
                             for j, b in enumerate(distinct)},
              "planned": None, "deterministic": None}
    try:
        result["planned"], result["deterministic"] = check(schedule), check(deterministic)
    except StudyLost as exc:
        print(f"para-sim: {exc}: the plan is not checked (exit {DISAGREE})", file=sys.stderr)
        return DISAGREE
    if args.json:
        print(json_text(result))
        return 0
    what = ("critical distance below" if args.criterion == "critical_distance" else "closer at any moment than")
    first = result["planned"]
    plan_gaps = [round(b - a, 6) for a, b in itertools.pairwise(first["exit_times"])]
    order = "-".join(f"{m:g}" for m in first["order"])
    print(f"{'MEETS' if first['meets_target'] else 'MISSES'} the target by {args.criterion}: the plan, order "
          f"{order} kg with gaps {plan_gaps} s (multiples of {args.resolution:g} s), has worst "
          f"P({what} {args.margin:g} × Eq. 6) = {first['worst_p']:.4f} against <= {args.probability:g}")
    print(f"target P({what} {args.margin:g} × Eq. 6) <= {args.probability:g} per adjacent pair; priced on "
          f"{args.runs} runs (seed {args.seed}), checked on {args.runs} new runs (seed {args.seed + 1})")
    for name in ("planned", "deterministic"):
        item = result[name]
        gaps = [round(b - a, 6) for a, b in itertools.pairwise(item["exit_times"])]
        worst = max(item["pairs"], key=lambda p: p[key] or 0.0, default=None)
        w = f"{worst['leader']}-{worst['follower']} P {worst[key]:.4f} [{worst[key + '_ci95'][0]:.4f}, " \
            f"{worst[key + '_ci95'][1]:.4f}]" if worst else "-"
        flag = "" if item["meets_target"] else f"  (its own check: above the target {args.probability:g})"
        print(f"{item['name']:<34} last exit {item['last_exit_time']:7.3f} s  worst {w}  order "
              f"{'-'.join(f'{m:g}' for m in item['order'])} gaps {gaps}{flag}")
    return 0


def _plan_formation(args: argparse.Namespace) -> int:
    """`plan --formation SPACING`: the smallest pattern spacing keeping the sticks apart (cluster.formation_plan)."""
    from para_sim_ros.cluster import dispersion as disp
    from para_sim_ros.cluster import formation_plan as fp
    from para_sim_ros.cluster.criteria import ANY_MOMENT
    from para_sim_ros.cluster.montecarlo import StudyLost
    from para_sim_ros.progress import Progress

    if args.masses is not None:
        raise UsageError("--masses", "a formation's sticks are its config's (formation.sticks, stick.masses)")
    if args.config is None:
        raise UsageError("--config", "--formation plans the formation of a --config (formation.pattern.*)")
    given = (("aircraft.speed", args.speed), ("aircraft.altitude", args.altitude))
    overrides = {k: v for k, v in given if v is not None}
    scenario = load_scenario(args.config, overrides=overrides)
    if not 0.0 < args.margin <= 10.0:
        raise ConfigError("--margin", f"expected a number in (0, 10], got {args.margin:g}")
    if (args.dispersion is None) != (args.probability is None):
        raise UsageError("--probability", "planning under uncertainty needs both --dispersion F and --probability P")
    if args.dispersion is not None:
        if args.margin != 1.0:
            raise UsageError("--margin", "a formation's probability plan counts Eq. 6 breaches (margin 1)")
        if not 0.0 < args.probability < 1.0:
            raise ConfigError("--probability", f"expected a number in (0, 1), got {args.probability:g}")
        if not 1 <= args.runs <= 100_000:
            raise ConfigError("--runs", f"expected a whole number in [1, 100000], got {args.runs}")
        check_seed(args.seed)
        check = fp.probability_check(dispersion=disp.load(args.dispersion), probability=args.probability,
                                     runs=args.runs, seed=args.seed, workers=args.workers)
        goal = (f"P(a cross-stick pair closer than Eq. 6) <= {args.probability:g} per pair of aircraft, "
                f"{args.runs} drops")
    else:
        check = fp.deterministic_check(scenario, margin=args.margin)
        goal = f"every cross-stick pair beyond {args.margin:g} × Eq. 6"
    try:
        result = fp.smallest_spacing(scenario, spacing=args.formation, high=args.max, check=check,
                                     progress=None if args.json else Progress(f"plan {args.formation}"))
    except StudyLost as exc:
        print(f"para-sim: {exc}: no plan (exit {DISAGREE})", file=sys.stderr)
        return DISAGREE
    out = {"goal": goal, "criterion": ANY_MOMENT, **result.as_dict()}
    if args.json:
        print(json_text(out))
        return 0
    by = f"by {ANY_MOMENT} across sticks ({goal})"
    if result.value is None:
        print(f"NO SAFE {args.formation} up to {args.max:g} m {by}: raise --max, or change another spacing")
    else:
        print(f"SMALLEST SAFE {args.formation}: {result.value:.2f} m {by}; every larger value tried is safe too")
    print(f"{len(scenario.formation)} aircraft, {scenario.systems} jumpers; searched formation.pattern."
          f"{args.formation} in [0, {args.max:g}] m:")
    for row in out["tried"]:
        print(f"  {row['value']:8.2f} m  {'safe' if row['safe'] else 'UNSAFE':<6}  {row['worst']}")
    return 0


def _terminate(signum: int, _frame: object) -> None:
    """SIGTERM or SIGHUP during a study: stop it as Ctrl-C would (the finished runs are kept and written)."""
    raise KeyboardInterrupt(signal.Signals(signum).name)


def _release(scenario: Scenario, source: str) -> tuple[Scenario, dict[str, Any]]:
    """The scenario dropped from where `--release-from` says, and what to say of it (montecarlo.json's `release`).

    carp: the computed release point (cluster.carp), from which the nominal stick lands centred
    on the target; config: the config's aircraft.release, beside which the computed one is named.
    """
    from para_sim_ros.cluster.carp import compute_carp

    given = scenario.release
    if source == "carp":  # a CARP it cannot compute (no run-in track) is this run's bad input
        point = [round(x, 3) for x in compute_carp(scenario).release]
        computed: list[float] | None = point
        scenario = Scenario.from_values({**scenario.values, "aircraft.release": point})
        text = (f"dropped from the computed release point (carp): E {point[0]:.1f} m, N {point[1]:.1f} m "
                "from the target, where the nominal stick lands centred on it")
    else:
        try:
            point = [round(x, 3) for x in compute_carp(scenario).release]
            computed = point
            other = f"the computed release point is E {point[0]:.1f} m, N {point[1]:.1f} m (--release-from carp)"
        except ConfigError as exc:  # only named beside the given one: never a reason to refuse the study
            computed, other = None, f"no release point can be computed here ({exc})"
        text = f"dropped from aircraft.release E {given[0]:.1f} m, N {given[1]:.1f} m (the config's); {other}"
    return scenario, {"from": source, "point": list(scenario.release), "computed": computed, "text": text}


def cmd_montecarlo(args: argparse.Namespace, scenario: Scenario) -> int:
    """`para-sim montecarlo`: P(breach) per pair and landing footprints over dispersed runs (Dask).

    scenario: --config with its --set overrides (cli.common.scenario_from_args).
    """
    from para_sim_ros.cluster import dispersion as disp
    from para_sim_ros.cluster.mc_output import MAX_FAILED_FRACTION, check_outputs, format_summary, write
    from para_sim_ros.cluster.montecarlo import MAX_BATCH_SYSTEMS, StudyLost, aircraft_pairs, run_study
    from para_sim_ros.cluster.pairs import safety_distance_eq6, stick_pairs
    from para_sim_ros.cluster.schedule import build_stick
    from para_sim_ros.fileio import check_writable_dir
    from para_sim_ros.progress import Progress

    source = args.dispersion or args.config
    if source is None:
        raise UsageError("--dispersion", "give --config with a dispersion: block, or --dispersion F")
    dispersion = disp.load(source, field_="--dispersion" if args.dispersion else "--config")
    check_seed(args.seed)
    for name, v in (("--dz-length", args.dz_length), ("--dz-width", args.dz_width)):
        if v is not None and not 0.0 < v <= 1e5:
            raise ConfigError(name, f"expected a length in (0, 100000] m, got {v}")
    if (args.dz_length is None) != (args.dz_width is None):  # one alone was silently ignored
        raise UsageError("--dz-width" if args.dz_width is None else "--dz-length",
                         "give --dz-length and --dz-width together (the drop zone drawn on the footprint)")
    workers = args.workers if args.workers is not None else min(os.cpu_count() or 1, 8)
    if not 0.0 < args.worker_timeout <= 3600.0:  # also refuses nan
        raise ConfigError("--worker-timeout", f"expected a time in (0, 3600] s, got {args.worker_timeout:g}")
    out = check_writable_dir(args.out, field="--out")
    check_outputs(out)
    scenario, release = _release(scenario, args.release_from)
    # SIGTERM, and SIGHUP (a closed terminal or ssh session), stop a study as Ctrl-C does: the runs
    # finished so far are written (issue 22 item 11, issue 33 item 9).
    previous = {sig: signal.signal(sig, _terminate) for sig in (signal.SIGTERM, signal.SIGHUP)}
    try:
        study = run_study(scenario, dispersion, runs=args.runs, seed=args.seed, batch=args.batch, workers=workers,
                          scheduler=args.scheduler, until_halfwidth=args.until_halfwidth,
                          worker_timeout=args.worker_timeout,
                          progress=None if args.json else Progress("montecarlo"))
    except StudyLost as exc:
        print(f"para-sim: {exc}: nothing to write (exit {DISAGREE})", file=sys.stderr)
        return DISAGREE
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    stick = build_stick(scenario)
    within = stick_pairs(stick)
    safety = [safety_distance_eq6(leader=stick[a].parachute, follower=stick[b].parachute) for a, b in within]
    dz = (args.dz_length, args.dz_width) if args.dz_length and args.dz_width else None
    result = write(study, scenario, out, ids=[s.id for s in stick], safety=safety, table_format=args.table,
                   drop_zone=dz, pairs=within, aircraft=aircraft_pairs(stick), release=release)
    if args.json:
        print(json_text(result))
    else:
        print(format_summary(result))
        print(release["text"])
        if study.batch < args.batch:
            print(f"batches of {study.batch} runs: --batch {args.batch} × {scenario.systems} jumpers is more "
                  f"than one batch can fly in memory ({MAX_BATCH_SYSTEMS:,} systems); no number changes")
        print(f"wrote {', '.join(str(out / f) for f in result['files'])}")
    if study.interrupted:
        return 130
    if study.lost:
        print(f"para-sim: {study.lost} after {study.runs.size} of {study.requested} runs; those are written, "
              f"the study is incomplete (exit {DISAGREE})", file=sys.stderr)
        return DISAGREE
    if not result["valid"]:
        print(f"para-sim: {result['failed_runs']} of {result['requested_runs']} runs failed (more than "
              f"{100 * MAX_FAILED_FRACTION:g} %): the probabilities leave them out and are not valid (exit "
              f"{DISAGREE})", file=sys.stderr)
        return DISAGREE
    return 0
