"""The identification regressor of a planar chain, built from the workbench's own CasADi model.

The model of :func:`fjr_symbolic.model.build_model` (``symbolic=True``) is not linear in the
robot file's fields (``link_com`` enters as ``m lc`` and ``m lc^2``), but it is linear in
the standard lumped parameters of each link and drive (``k = 1..n``)::

    link_mass_k               m_k                      [kg]
    link_first_moment_k       h_k = m_k lc_k           [kg m]
    link_joint_inertia_k      Izz_k = I_k + m_k lc_k^2 [kg m^2]   (about joint k's axis)
    stiffness_k, motor_inertia_k, motor_viscous_k, motor_coulomb_k, link_viscous_k, link_coulomb_k

once the link lengths and gravity (which the user measures, the prior supplies them) are
numbers.  :func:`build_planar_regressor` substitutes ``link_com = h / m`` and
``link_inertia = Izz - h^2 / m`` into the model's symbolic M, C, g and friction, stacks the
two lines of (1) as residuals

.. math::

    e_{link} = M(q)\\ddot q + C(q,\\dot q)\\dot q + g(q) + \\tau_{fl}(\\dot q) - K(\\theta - q) = 0,
    \\qquad e_{motor} = J\\ddot\\theta + \\tau_{fm}(\\dot\\theta) + K(\\theta - q) = \\tau_m,

and differentiates them with respect to the lumped vector: ``Y = d e / d pi``.  Linearity
(``e(pi) = Y pi`` for every pi, ``Y`` independent of pi) is checked numerically by
:func:`linearity_residual` (tested).  Coulomb friction ``F_c tanh(v / w)`` is linear in F_c
only because the width w is fixed (the model's ``coulomb_width``, 0.01 rad/s): its column is
``tanh(v / w)``; w is not identified.  A URDF chain has its own regressor
(:mod:`fjr_symbolic.identify.urdf_regressor`); :mod:`fjr_symbolic.identify.parameters` picks one.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from fjr_symbolic.functions import BufferedCall, named_function
from fjr_symbolic.model import build_model
from fjr_symbolic.robot import DriveSpec, JointSpec, RobotDescription

KINDS = ("link_mass", "link_first_moment", "link_joint_inertia", "stiffness", "motor_inertia",
         "motor_viscous", "motor_coulomb", "link_viscous", "link_coulomb")
"""Lumped parameter kinds, each with one entry per joint, in this order (``pi`` is kind-major)."""

UNITS = {"link_mass": "kg", "link_first_moment": "kg m", "link_joint_inertia": "kg m^2",
         "stiffness": "Nm/rad", "motor_inertia": "kg m^2", "motor_viscous": "Nm s/rad",
         "motor_coulomb": "Nm", "link_viscous": "Nm s/rad", "link_coulomb": "Nm"}
"""Unit of each kind."""

REGRESSOR_INPUTS = ("q", "dq", "ddq", "theta", "dtheta", "ddtheta")
"""Inputs of the regressor Function (n each) [rad], [rad/s], [rad/s^2]."""


def parameter_names(n: int) -> tuple[str, ...]:
    """Names of the lumped vector pi: ``<kind>_<joint>``, kind-major (:data:`KINDS`)."""
    return tuple(f"{k}_{i + 1}" for k in KINDS for i in range(n))


def planar_lumped_parameters(robot: RobotDescription) -> np.ndarray:
    """The lumped vector pi of a planar robot description (order :func:`parameter_names`)."""
    m, lc, inertia = robot.vector("link_mass"), robot.vector("link_com"), robot.vector("link_inertia")
    parts = {"link_mass": m, "link_first_moment": m * lc, "link_joint_inertia": inertia + m * lc ** 2}
    return np.concatenate([parts[k] if k in parts else robot.vector(k) for k in KINDS])


def planar_parameter_scale(robot: RobotDescription) -> np.ndarray:
    """A typical size of every lumped parameter of the prior, for scaling: ``|pi|`` with a floor of 1e-3
    of the largest (mixed units: only the order of magnitude matters)."""
    pi = planar_lumped_parameters(robot)
    return np.maximum(np.abs(pi), 1e-3 * np.max(np.abs(pi)))


def planar_robot_from_lumped(prior: RobotDescription, pi: np.ndarray, name: str | None = None,
                             source: str = "<identified>") -> RobotDescription:
    """The planar robot description with the lumped parameters ``pi`` and the prior's measured fields.

    The prior supplies gravity, link lengths, torque limits, gear ratios, sensors and friction law; ``pi`` everything
    else (``link_com = h / m``, ``link_inertia = Izz - h^2 / m``).  The description is
    validated (A1 included) when built.

    Raises
    ------
    FJRInputError
        If ``pi`` is not a valid robot (non-positive mass or inertia, com off the link, A1).
    """
    n = prior.n
    pi = np.asarray(pi, dtype=float).reshape(len(KINDS), n)
    val = dict(zip(KINDS, pi))
    joints = []
    for i, joint in enumerate(prior.joints):
        m, h, izz = val["link_mass"][i], val["link_first_moment"][i], val["link_joint_inertia"][i]
        drive = DriveSpec(stiffness=float(val["stiffness"][i]), motor_inertia=float(val["motor_inertia"][i]),
                          motor_viscous=float(val["motor_viscous"][i]), motor_coulomb=float(val["motor_coulomb"][i]),
                          link_viscous=float(val["link_viscous"][i]), link_coulomb=float(val["link_coulomb"][i]),
                          torque_limit=joint.drive.torque_limit, gear_ratio=joint.drive.gear_ratio)
        lc = h / m if m > 0 else float("nan")
        joints.append(JointSpec(link_mass=float(m), link_length=joint.link_length, link_com=float(lc),
                                link_inertia=float(izz - h * lc) if m > 0 else float("nan"), drive=drive))
    return RobotDescription(name=name or prior.name, gravity=prior.gravity, joints=tuple(joints),
                            sensors=prior.sensors, friction=prior.friction, source=source)


@dataclass(frozen=True, eq=False)
class Regressor:
    """The regressor of the stacked equations (1) of one arm, linear in the lumped parameters.

    ``fn`` maps the state and its derivatives to ``Y`` (2 n x p): rows ``0..n-1`` are the
    link equations (right-hand side 0), rows ``n..2n-1`` the motor equations (right-hand
    side the motor torque tau_m).
    """

    n: int
    """Number of joints."""
    names: tuple[str, ...]
    """Names of the p lumped parameters (:func:`parameter_names`)."""
    scale: np.ndarray
    """A typical size of each parameter (:func:`planar_parameter_scale` of the prior)."""
    fn: ca.Function
    """``fjr_regressor(q, dq, ddq, theta, dtheta, ddtheta) -> Y`` (2 n x p)."""
    residual: ca.Function
    """``fjr_residual(q, ..., ddtheta, pi) -> e`` the stacked residuals of the model itself (2 n)."""
    coulomb: tuple[int, ...] = ()
    """Indices of the Coulomb columns (``tanh(v / w)``)."""
    coulomb_fn: ca.Function | None = None
    """``fjr_regressor_coulomb(q, ..., ddtheta) -> Yc``: those columns only (2 n x len(coulomb))."""
    _maps: dict = field(default_factory=dict, repr=False)
    """Cache of the buffered ``fn.map(N)`` by N (:func:`evaluate_samples`)."""

    @property
    def p(self) -> int:
        """Number of lumped parameters (9 n)."""
        return len(self.names)

    def evaluate(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, theta: np.ndarray,
                 dtheta: np.ndarray, ddtheta: np.ndarray, coulomb_only: bool = False) -> np.ndarray:
        """Y at N samples (inputs shaped (n, N)) as an array (N, 2 n, p) (or only the Coulomb columns)."""
        fn = self.coulomb_fn if coulomb_only else self.fn
        assert fn is not None  # built with the regressor
        return evaluate_samples(fn, (q, dq, ddq, theta, dtheta, ddtheta), self._maps)


EVALUATION_CHUNK = 1024
"""Samples per evaluation of a mapped regressor Function: building ``map(N)`` costs about 15 us a
sample (0.4 s for a 30 s log), so longer inputs go through one ``map`` of this size, chunk by chunk."""


def evaluate_samples(fn: ca.Function, inputs: tuple[np.ndarray, ...], cache: dict) -> np.ndarray:
    """``fn`` (inputs (n, 1) each, one output (rows, cols)) at N samples (inputs (n, N)): an array (N, rows, cols).

    Evaluated by ``fn.map(min(N, EVALUATION_CHUNK))`` through a :class:`~fjr_symbolic.functions.BufferedCall`
    kept in ``cache`` (building a map costs more than evaluating a short one, and converting a large DM
    output costs more than the evaluation), chunk by chunk, the last chunk padded with its last sample.
    """
    N = np.asarray(inputs[0]).shape[1]
    chunk = min(N, EVALUATION_CHUNK)
    key = (fn.name(), chunk)
    if key not in cache:
        cache[key] = BufferedCall(fn.map(chunk))
    call = cache[key]
    rows, cols = fn.size_out(0)
    out = np.empty((N, rows, cols))
    for start in range(0, N, chunk):
        stop = min(start + chunk, N)
        for name, x in zip(fn.name_in(), inputs):
            block = np.asarray(x)[:, start:stop]
            if stop - start < chunk:
                block = np.concatenate([block, np.repeat(block[:, -1:], chunk - (stop - start), axis=1)], axis=1)
            call.set(name, block)
        call()
        # the map's output is the per-sample outputs side by side (sample-major blocks of columns)
        out[start:stop] = call.get(fn.name_out(0)).reshape(rows, chunk, cols).transpose(1, 0, 2)[:stop - start]
    return out


def build_planar_regressor(prior: RobotDescription) -> Regressor:
    """The regressor of ``prior``'s planar arm from ``build_model(prior, symbolic=True)`` (module docstring).

    Only the prior's gravity and link lengths enter (as numbers); its other values are
    replaced by the lumped symbols.
    """
    model = build_model(prior, symbolic=True)
    n = model.n
    names = parameter_names(n)
    pi = ca.SX.sym("pi", len(names))
    sym = {name: pi[i] for i, name in enumerate(names)}

    def model_param(name: str) -> ca.SX:
        if name == "gravity":
            return ca.SX(prior.gravity)
        kind, joint = name.rsplit("_", 1)
        if kind == "link_length":
            return ca.SX(prior.joints[int(joint) - 1].link_length)
        if kind == "link_com":
            return sym[f"link_first_moment_{joint}"] / sym[f"link_mass_{joint}"]
        if kind == "link_inertia":
            h, m = sym[f"link_first_moment_{joint}"], sym[f"link_mass_{joint}"]
            return sym[f"link_joint_inertia_{joint}"] - h * h / m
        return sym[name]

    subs = ca.vertcat(*(model_param(name) for name in model.param_names))
    ddq, ddtheta = ca.SX.sym("ddq", n), ca.SX.sym("ddtheta", n)
    e_link = ca.mtimes(model.M, ddq) + ca.mtimes(model.C, model.dq) + model.g + model.tau_fl - model.tau_c(model.phi)
    e_motor = model.J * ddtheta + model.tau_fm + model.tau_c(model.phi)
    e = ca.substitute([ca.vertcat(e_link, e_motor)], [model.params], [subs])[0]
    Y = ca.jacobian(e, pi)
    # e is linear in pi, so Y does not depend on pi: evaluate it at any point with m_k != 0
    Y = ca.substitute([Y], [pi], [ca.SX.ones(pi.numel())])[0]
    inputs = {"q": model.q, "dq": model.dq, "ddq": ddq, "theta": model.theta, "dtheta": model.dtheta,
              "ddtheta": ddtheta}
    fn = named_function("fjr_regressor", inputs, {"Y": ca.densify(Y)}, cse=True)
    residual = named_function("fjr_residual", {**inputs, "pi": pi}, {"e": e})
    coulomb = tuple(j for j, name in enumerate(names) if "_coulomb_" in name)
    coulomb_fn = named_function("fjr_regressor_coulomb", inputs, {"Yc": ca.densify(Y[:, list(coulomb)])}, cse=True)
    return Regressor(n=n, names=names, scale=planar_parameter_scale(prior), fn=fn, residual=residual, coulomb=coulomb,
                     coulomb_fn=coulomb_fn)


def random_states(n: int, samples: int, rng: np.random.Generator
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Seeded random (q, dq, ddq, theta, dtheta, ddtheta), each (n, samples), for structural checks."""
    q = rng.uniform(-np.pi, np.pi, (n, samples))
    return (q, rng.uniform(-3, 3, (n, samples)), rng.uniform(-10, 10, (n, samples)),
            q + rng.uniform(-0.1, 0.1, (n, samples)), rng.uniform(-3, 3, (n, samples)),
            rng.uniform(-10, 10, (n, samples)))


def linearity_residual(reg: Regressor, samples: int = 20, seed: int = 0) -> float:
    """Largest relative ``|e(pi) - Y pi|`` of the model's residual at seeded random states and pi."""
    rng = np.random.default_rng(seed)
    states = random_states(reg.n, samples, rng)
    Y = reg.evaluate(*states)
    worst = 0.0
    for k in range(samples):
        pi = rng.uniform(0.2, 2.0, reg.p)
        e = np.array(reg.residual(*(s[:, k] for s in states), pi)).ravel()
        worst = max(worst, float(np.max(np.abs(e - Y[k] @ pi)) / max(1.0, np.max(np.abs(e)))))
    return worst
