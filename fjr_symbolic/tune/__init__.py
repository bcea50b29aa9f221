"""Gain tuning against the simulated indexes (``fjr tune``), part of the simulation branch.

::

    study.py       the study's types: tuned gains and bounds, uncertainty, objective, optimiser
                   settings, the scenarios (fjr_symbolic.sim.Scenario)  ->  Study (frozen, validated)
    study_file.py  the study file (TOML) -> Study; the shipped study (package data)
    study_init.py  a study for any arm (fjr study init): the shipped study carried to the robot,
                   set points its torque limits hold; the study a command uses without --study
    space.py       the search box of a study and the gains its scalars stand for
    perturb.py     seeded perturbed robots: tuning set (nominal first) and held-out set,
                   and their plant parameter vectors (the simulator's ``plant`` input)
    objective.py   TuneProblem: candidates x robots x scenarios in one batched, compiled
                   simulator call (fjr_symbolic.sim) -> indexes (fjr_symbolic.metrics) ->
                   weighted worst case / mean + saturation and stability-margin penalties
                   (decay rates from fjr_symbolic.linear / sim.modes)
    cluster.py     where populations run: this process, a local process pool, a Dask LocalCluster
                   or a running Dask cluster (Engine, open_engine, chunk sizing, workers' backends)
    robustness.py  Monte-Carlo of given gains over a population of robots x the scenarios:
                   quantiles, worst case, fraction meeting the study's limits, failing robots
    certificate.py the LMI: a common quadratic Lyapunov function over the tuning robots (cvxpy)
    optimise.py    seeded differential evolution over the (log-)scaled box, populations
                   through a concurrent.futures.Executor, tqdm, atomic checkpoint, --resume
    report.py      certified selection, the before/after table, the plots
    run.py         tune(): the whole run; study_for_law() for a fair comparison of laws

The branch imports robot, gains, robot_gains, model, energy, laws, functions, errors, sim and metrics;
never verify or codegen.  Callers outside the branch import from this face.
"""

from fjr_symbolic.tune.certificate import Certificate, certify
from fjr_symbolic.tune.cluster import (
                                          Engine,
                                          EngineKind,
                                          SchedulerSpec,
                                          chunk_count,
                                          describe,
                                          open_engine,
                                          parse_scheduler,
)
from fjr_symbolic.tune.objective import Evaluation, TuneProblem
from fjr_symbolic.tune.optimise import OptimResult, SearchSpace, optimise
from fjr_symbolic.tune.perturb import RobotSets, param_matrix, perturb_robot, robot_sets
from fjr_symbolic.tune.report import pareto_mask, plot_steps, tradeoffs
from fjr_symbolic.tune.robustness import (
                                          Limits,
                                          Robustness,
                                          draw_population,
                                          evaluate_robustness,
                                          failing_lines,
                                          limits_lines,
                                          parse_limit,
                                          plot_robustness,
                                          summary_table,
                                          write_robustness_json,
)
from fjr_symbolic.tune.run import TuneOutcome, outcome_report, search_space, study_for_law, tune
from fjr_symbolic.tune.space import gains_from_vector, search_bounds, set_points, vector_from_gains
from fjr_symbolic.tune.study import GainBounds, Objective, OptimiserSettings, Study, Uncertainty
from fjr_symbolic.tune.study_file import default_study_path, load_study, parse_study
from fjr_symbolic.tune.study_init import (
                                          budget_line,
                                          holdable_setpoint,
                                          initial_study,
                                          study_for_robot,
                                          study_path,
                                          study_toml,
                                          write_study,
)

__all__ = ["Certificate", "Engine", "EngineKind", "Evaluation", "GainBounds", "Limits", "Robustness",
           "SchedulerSpec", "budget_line", "chunk_count", "describe", "draw_population", "evaluate_robustness",
           "failing_lines", "limits_lines", "open_engine", "parse_limit", "parse_scheduler", "plot_robustness",
           "summary_table", "write_robustness_json", "Objective", "OptimResult", "OptimiserSettings", "RobotSets",
           "SearchSpace", "Study", "TuneOutcome", "TuneProblem", "Uncertainty", "certify", "default_study_path",
           "gains_from_vector", "holdable_setpoint", "initial_study", "load_study", "optimise", "outcome_report",
           "param_matrix", "pareto_mask", "parse_study", "perturb_robot", "plot_steps", "robot_sets",
           "search_bounds", "search_space", "set_points", "study_for_law", "study_for_robot", "study_path",
           "study_toml", "tradeoffs", "tune", "vector_from_gains", "write_study"]
