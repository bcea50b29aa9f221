"""``fjr tune``: tune a law's gains against the simulated indexes, robustly and reproducibly.

Writes the gains file (``--out``, the gains-file format: the other laws' tables are kept
from the start gains), a Markdown report next to it (``<out>.md``: paper vs tuned on the
tuning and held-out sets, certified decay rates, modes) and the step-response plots
(``<out>.png``, and ``<out>.<law>.png`` for ``--compare`` and ``--laws``).  The checkpoint is
``<out>.<law>.ckpt.npz``; ``--resume`` continues it.  ``--laws all`` tunes every law of a
multi-law study (``laws = "all"`` in the study file: ``tuning/all_laws_2dof.toml``) one after the
other with the same scenarios, robots, objective, budget and seed; ``--law-file`` adds a law of
the user's own (its bounds are the study's ``[tune.<gain>]`` tables of its gains).
Without ``--study``, a robot other than the built-in one is tuned on the study generated for it
(:func:`fjr_symbolic.tune.study_for_robot`), written to ``<out>.study.toml`` (or that file, if it
exists: never overwritten); stderr says which.  The start gains without ``--gains`` are derived
from the robot (:mod:`fjr_symbolic.robot_gains`).

``--workers K`` evaluates on a local process pool, ``--scheduler local:N`` on a Dask
LocalCluster started for the run (127.0.0.1 only), ``--scheduler tcp://HOST:PORT`` on a
running Dask cluster (:mod:`fjr_symbolic.tune.cluster`), reached within ``--timeout`` seconds
(default 10); the gains do not depend on which.
stderr names the engine and each worker's simulator backend; a scheduler lost mid-run ends
the run with one line (exit 2), after which ``--resume`` continues from the checkpoint.
The held-out robots are evaluated by the Monte-Carlo of ``fjr robustness`` on the same engine.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fjr_symbolic.cli import options
from fjr_symbolic.cli.commands import help_of
from fjr_symbolic.cli.common import load_all
from fjr_symbolic.cli.scenario import report_backend
from fjr_symbolic.gains import save_gains
from fjr_symbolic.tune import (
    TuneProblem,
    budget_line,
    describe,
    open_engine,
    outcome_report,
    parse_scheduler,
    plot_steps,
    study_for_law,
    study_for_robot,
    study_path,
    tune,
)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``tune`` subcommand."""
    p = sub.add_parser("tune", help=help_of("tune"),
                       description="Differential evolution over the study's gains, on its tuning robots and "
                                   "scenarios, with a saturation limit and a certified stability margin; "
                                   "reports paper vs tuned gains on the tuning and the held-out robots.")
    options.robot(p)
    options.gains(p)
    options.study(p)
    options.out_file(p, "gains file to write; its report <out>.md, plots <out>.png", default="tuned_gains.toml")
    options.budget(p)
    options.seed(p, of="the robots and the search", default=None)
    options.resume(p)
    options.workers(p)
    options.cluster(p)
    p.add_argument("--chunks", type=int, metavar="N", action=options.Checked, check=options.at_least(1),
                   help="tasks per population (default: one per worker slot, each at least ~0.3 s of simulation); "
                        "the tuned gains do not depend on it")
    p.add_argument("--compare", metavar="LAW",
                   help="also tune this law with the same budget, scenarios and robots (e.g. pbc)")
    options.laws(p, "the laws tuned, one after the other with the same study and budget (default: the study's "
                    "law, and --compare)")
    options.law_file(p)
    p.add_argument("--no-plot", action="store_true", help="skip the step-response plots")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the study (and the comparison law); returns the exit status."""
    robot, gainset, registry = load_all(args)
    out = Path(args.out)
    study, which = study_for_robot(robot, args.study, study_path(out), registry=registry)
    print(which, file=sys.stderr)
    scheduler = parse_scheduler(args.scheduler) if args.scheduler else None
    report_backend()
    if args.laws is not None:
        laws = list(registry.select(args.laws))
    else:
        extra = registry.get(args.compare, "--compare") if args.compare else None
        laws = [study.law] + ([extra] if extra is not None and extra != study.law else [])
    outcomes = []
    with open_engine(args.workers, scheduler, connect_timeout=args.timeout) as engine:
        for line in describe(engine):
            print(line, file=sys.stderr)
        for law in laws:
            st = study_for_law(study, law)
            st = st.with_overrides(budget=args.budget, seed=args.seed)
            print(f"{law.name}: {budget_line(st)}", file=sys.stderr)
            start = gainset.for_law(law.name, robot.n)
            ckpt = out.with_name(f"{out.name}.{law.name}.ckpt.npz")
            outcomes.append(tune(robot, st, start, checkpoint=ckpt, resume=args.resume, progress=not args.quiet,
                                 chunks=args.chunks, engine=engine))
    tuned_set = gainset.with_gains(*(o.tuned for o in outcomes))
    save_gains(tuned_set, out)
    text = "\n".join(outcome_report(o) for o in outcomes)
    if not args.no_plot:
        for i, o in enumerate(outcomes):
            png = out.with_suffix(".png") if i == 0 else out.with_name(f"{out.stem}.{o.study.law.name}.png")
            problem = TuneProblem(robot, o.study, o.start, o.sets.tuning)
            plot_steps(problem, {"start": o.x_start, "tuned": o.x_tuned}, png)
            text += f"\nstep responses ({o.study.law.name}): {png}\n"
    report = out.with_suffix(".md")
    tmp = report.with_name(report.name + ".tmp")
    tmp.write_text(f"# fjr tune: {robot.name}\n\n{text}\n", encoding="utf-8")
    tmp.replace(report)
    print(text)
    print(f"gains written to {out}; report {report}")
    return 0
