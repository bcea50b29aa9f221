"""Gain tuning against the simulated indexes (``fjr tune``), part of the simulation branch.

::

    study.py      the study file (TOML): law, tuned gains and bounds, scenarios, uncertainty,
                  objective, budget, seed, optimiser settings  ->  Study (frozen, validated)
    perturb.py    seeded perturbed robots: tuning set (nominal first) and held-out set,
                  and their plant parameter vectors (the simulator's ``plant`` input)
    objective.py  TuneProblem: candidates x robots x scenarios in one batched, compiled
                  simulator call (fjr_symbolic.sim) -> indexes (fjr_symbolic.metrics) ->
                  weighted worst case / mean + saturation and stability-margin penalties
    linear.py     the one-tick closed loop linearised at each plant's equilibrium
    certificate.py  modes (frequency, damping, decay rate, participation) and the LMI:
                  a common quadratic Lyapunov function over the tuning robots (cvxpy)
    optimise.py   seeded differential evolution over the (log-)scaled box, populations
                  through a concurrent.futures.Executor, tqdm, atomic checkpoint, --resume
    report.py     certified selection, the before/after table, the modes table, the plots
    run.py        tune(): the whole run; study_for_law() for a fair comparison of laws

The branch imports robot, gains, model, energy, laws, functions, errors, sim and metrics;
never verify or codegen.
"""

from fjr_symbolic.tune.certificate import Certificate, Mode, certify, modes, spectral_decay_rate
from fjr_symbolic.tune.optimise import OptimResult, SearchSpace, optimise
from fjr_symbolic.tune.perturb import RobotSets, param_vector, perturb_robot, robot_sets
from fjr_symbolic.tune.study import Study, load_study, parse_study

__all__ = ["Certificate", "Mode", "OptimResult", "RobotSets", "SearchSpace", "Study", "certify", "load_study",
           "modes", "optimise", "param_vector", "parse_study", "perturb_robot", "robot_sets",
           "spectral_decay_rate"]
