"""``fjr robustness``: Monte-Carlo of given gains over a population of robots x a study's scenarios.

The population is ``--count`` robots drawn from the study's uncertainty box (the held-out
stream of its seed: robot ``i`` is the ``i``-th held-out robot of ``fjr tune``), or the
robot files of ``--robots``.  Prints, per index, scenario and joint, the quantiles and the
worst case over the robots, the fraction meeting the study's limits
(:mod:`fjr_symbolic.tune.robustness`) and the failing robots; ``--json`` and ``--plot``
write the same to files; ``--compare GAINS2`` runs a second gains file on the same robots.
Robots are numbered from 1 (robot ``i`` of the printout is ``held-out i``).  Without ``--study``
a robot other than the built-in one uses the study generated for it, in ``G.study.toml`` beside
the gains file ``G`` (the file ``fjr tune --out G`` wrote: the study that tuned the gains) or
beside the robot file without ``--gains`` (:func:`fjr_symbolic.tune.study_for_robot`).
Runs in this process, a local pool (``--workers``) or on Dask (``--scheduler``).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from fjr_symbolic.cli import options
from fjr_symbolic.cli.commands import help_of
from fjr_symbolic.cli.common import chosen_law, load_all
from fjr_symbolic.cli.scenario import report_backend
from fjr_symbolic.gains import load_gains
from fjr_symbolic.robot import load_robot
from fjr_symbolic.tune import (
    Limits,
    describe,
    draw_population,
    evaluate_robustness,
    failing_lines,
    limits_lines,
    open_engine,
    parse_limit,
    parse_scheduler,
    plot_robustness,
    study_for_law,
    study_for_robot,
    study_path,
    summary_table,
    write_robustness_json,
)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``robustness`` subcommand."""
    p = sub.add_parser("robustness", help=help_of("robustness"),
                       description="Simulates the gains on a population of robots drawn from the study's uncertainty "
                                   "box (or given as files) in every scenario of the study; reports the "
                                   "distribution of every index per joint, the fraction meeting the study's limits "
                                   "and the robots that fail.")
    options.robot(p)
    options.gains(p)
    options.study(p)
    options.law(p, default=None, what="law to evaluate")
    options.law_file(p)
    who = p.add_mutually_exclusive_group()
    who.add_argument("--count", type=int, default=200, action=options.Checked, check=options.at_least(1),
                     help="robots drawn from the study's uncertainty (default 200)")
    who.add_argument("--robots", metavar="FILE", nargs="+", help="robot files (TOML) instead of drawn robots")
    options.seed(p, of="the drawn robots", default=None)
    p.add_argument("--compare", metavar="GAINS2", help="a second gains file, run on the same robots")
    p.add_argument("--limit", metavar="INDEX=V[,V...]", action="append", default=[],
                   help="an upper bound per joint (one value per joint, joint 1 first) on amp, e_ss [rad], t_s [s], "
                        "overshoot [%%] or chatter [Nm/s] (repeatable); the study's saturation and decay-rate "
                        "limits always apply")
    options.workers(p)
    options.cluster(p)
    options.json_file(p, "the summary (every failing robot included)")
    options.plot_file(p, "the histogram and CDF of every index per joint")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the Monte-Carlo; returns the exit status (0 also when robots fail: it is a report)."""
    robot, gainset, registry = load_all(args)
    study, which = study_for_robot(robot, args.study, study_path(args.gains or robot.source), args.law or "pbc_lse",
                                   registry=registry)
    print(which, file=sys.stderr)
    if args.seed is not None:
        study = study.with_overrides(seed=args.seed)
    if args.law or registry.user:
        study = study_for_law(study, chosen_law(args, registry, default=study.law.name))
    limits = Limits.from_study(study, [parse_limit(t, robot.n) for t in args.limit])
    scheduler = parse_scheduler(args.scheduler) if args.scheduler else None
    if args.robots:
        robots = tuple(load_robot(p) for p in args.robots)
        origin = f"{len(robots)} robot files"
    else:
        robots = draw_population(robot, study, args.count)
        origin = f"{len(robots)} robots drawn from the uncertainty of study {study.name!r} (seed {study.seed})"
    sets = [(Path(args.gains).name if args.gains else "paper gains", gainset)]
    if args.compare:
        sets.append((Path(args.compare).name, load_gains(args.compare, user=registry.gain_classes())))
    report_backend()
    t0 = time.perf_counter()
    results = []
    with open_engine(args.workers, scheduler, connect_timeout=args.timeout) as engine:
        for line in describe(engine):
            print(line, file=sys.stderr)
        for label, gs in sets:
            results.append(evaluate_robustness(robot, study, gs.for_law(study.law.name, robot.n), robots, engine,
                                               limits, label=label))
    seconds = time.perf_counter() - t0
    lines = [f"# fjr robustness: {study.law.name} on {origin} x {len(study.scenarios)} scenarios "
             f"({', '.join(sc.name for sc in study.scenarios)}), {seconds:.1f} s", "", *limits_lines(results), "",
             summary_table(results), ""]
    for res in results:
        lines.append(f"failing robots with {res.label}: {len(res.failures)} of {len(res.robots)}")
        lines += failing_lines(res)
    print("\n".join(lines))
    if args.json:
        print(f"summary written to {write_robustness_json(results, args.json)}")
    if args.plot:
        print(f"plot written to {plot_robustness(results, args.plot)}")
    return 0

