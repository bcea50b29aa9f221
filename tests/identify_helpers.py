"""Shared builders of the identification tests: simulated experiment logs and model error measures."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np

from fjr_symbolic.defaults import CONTROL_PERIOD
from fjr_symbolic.functions import named_function
from fjr_symbolic.identify import (
    ExperimentLog,
    Regressor,
    base_parameters,
    build_regressor,
    design_excitation,
    read_log,
    reference,
)
from fjr_symbolic.model import build_model
from fjr_symbolic.robot import RobotDescription
from fjr_symbolic.sim.excitation import rehearse

DATA = Path(__file__).parent / "data" / "identify"
DURATION = 30.0
DT = CONTROL_PERIOD
TORQUE_NOISE = 0.005


def excitation_log(prior: RobotDescription, true: RobotDescription, path: Path, seed: int, max_iter: int = 8,
                   regressor: Regressor | None = None, velocities: bool = False) -> ExperimentLog:
    """Design an excitation on ``prior``, rehearse it on ``true`` (encoders, 0.5 % torque noise), write and read the log."""
    reg = regressor or build_regressor(prior)
    design = design_excitation(prior, reg, base_parameters(reg), max_iter=max_iter, seed=seed)
    t, ref = reference(design.series, reg, prior, DURATION, DT)
    run = rehearse(true, t, ref, torque_noise=TORQUE_NOISE, seed=seed + 100)
    header, table = run.log_table(velocities=velocities)
    np.savetxt(path, table, delimiter=",", header=header, comments="", fmt="%.10g")
    return read_log(path, prior.n)


def model_errors(identified: RobotDescription, true: RobotDescription, samples: int = 300,
                 seed: int = 0) -> tuple[float, float]:
    """Worst relative errors over seeded random q in [-pi, pi]^n: ``||dM||_2 / ||M||_2`` and ``||dg|| / ||g||``.

    Computed from ``build_model`` of both descriptions (the robot files), independently of the regressor.
    """
    mt, me = build_model(true), build_model(identified)
    f = named_function("model_errors", {"q": mt.q},
                       {"Mt": mt.M, "gt": mt.g, "Me": ca.substitute(me.M, me.q, mt.q),
                        "ge": ca.substitute(me.g, me.q, mt.q)})
    worst_m = worst_g = 0.0
    for q in np.random.default_rng(seed).uniform(-np.pi, np.pi, (samples, true.n)):
        o = {k: np.array(v) for k, v in f(q=q).items()}
        worst_m = max(worst_m, np.linalg.norm(o["Me"] - o["Mt"], 2) / np.linalg.norm(o["Mt"], 2))
        worst_g = max(worst_g, np.linalg.norm(o["ge"] - o["gt"]) / np.linalg.norm(o["gt"]))
    return float(worst_m), float(worst_g)
