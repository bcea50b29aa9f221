"""Shared builders of the identification tests: simulated experiment logs and model error measures
(planar robots through ``build_model``, URDF robots through Pinocchio on their URDFs)."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np

from fjr_symbolic.defaults import CONTROL_PERIOD
from fjr_symbolic.functions import named_function
from fjr_symbolic.identify import (
    AnyRegressor,
    ExperimentLog,
    base_parameters,
    build_regressor,
    design_excitation,
    read_log,
    reference,
)
from fjr_symbolic.model import build_model
from fjr_symbolic.robot import Robot, RobotDescription, UrdfRobotDescription
from fjr_symbolic.sim.excitation import rehearse

DATA = Path(__file__).parent / "data" / "identify"
DATA_URDF = Path(__file__).parent / "data" / "identify_urdf"
DURATION = 30.0
DT = CONTROL_PERIOD
TORQUE_NOISE = 0.005


def excitation_log(prior: Robot, true: Robot, path: Path, seed: int, max_iter: int = 8,
                   regressor: AnyRegressor | None = None, velocities: bool = False) -> ExperimentLog:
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


def pinocchio_model_errors(identified: UrdfRobotDescription, true: UrdfRobotDescription, samples: int = 300,
                           seed: int = 0) -> tuple[float, float]:
    """As :func:`model_errors` for URDF robots, with M(q) and g(q) from Pinocchio (``crba``,
    ``computeGeneralizedGravity``) on each robot's URDF (the identified one as written and loaded)."""
    import pinocchio as pin

    models = []
    for robot in (true, identified):
        model = pin.buildModelFromXML(robot.chain_urdf)
        model.gravity.linear = np.array(robot.gravity_vector)
        models.append((model, model.createData()))
    worst_m = worst_g = 0.0
    for q in np.random.default_rng(seed).uniform(-np.pi, np.pi, (samples, true.n)):
        (mt, dt), (me, de) = models
        Mt, Me = (np.array(pin.crba(m, d, q)) for m, d in models)
        Mt, Me = (np.triu(M) + np.triu(M, 1).T for M in (Mt, Me))
        gt = np.array(pin.computeGeneralizedGravity(mt, dt, q))
        ge = np.array(pin.computeGeneralizedGravity(me, de, q))
        worst_m = max(worst_m, np.linalg.norm(Me - Mt, 2) / np.linalg.norm(Mt, 2))
        worst_g = max(worst_g, np.linalg.norm(ge - gt) / np.linalg.norm(gt))
    return float(worst_m), float(worst_g)
