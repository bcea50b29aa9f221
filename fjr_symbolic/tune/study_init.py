"""A tuning study for any arm (``fjr study init``): the shipped study carried to the robot.

The shipped study (:func:`~fjr_symbolic.tune.study_file.default_study_path`) was written for the
paper's 2-joint arm.  :func:`initial_study` writes one for another robot from its own numbers:

* **n joints**; each joint matched with a joint of the paper's arm and scaled by the ratios of
  stiffness, inertia (motor and link at q = 0) and torque limit (:mod:`fjr_symbolic.robot_gains`):
* **search bounds**: for PBC-LSE and PBC the shipped study's bounds of the matched joint, scaled
  by the unit of each gain like the gains themselves (a stiffness-like gain by ``k``, a time by
  ``sqrt(m / k)``, a torque by ``t``, ...), so that the derived start gains sit where the paper's
  sit in the shipped box; for EGC and PID (no shipped box) a decade either side of the derived
  gains;
* **set points** the torque limits can hold: the paper's pattern ``(0.6, 0.5, 0.4, ...)`` rad,
  shrunk by factors of 0.8 until the static torque g(q_d) of every joint is at most
  :data:`HOLD_FRACTION` of its limit (and, for a URDF arm, inside its joint limits);
* **scenarios**: a nominal step and the same step with a torque pulse on the last joint, the
  paper's 1 Nm on its 8 Nm joint scaled by the last joint's torque ratio (0.3 s to 0.4 s);
* **run length**: the shipped 3 s times the slowest joint's time ratio ``sqrt(m / k)``, rounded up
  to 0.5 s, within [2, 6] s;
* **uncertainty and held-out robots**, objective, optimiser, budget and seed as the shipped study
  (a URDF arm's link spreads are 0: its links come from the URDF).

:func:`study_toml` writes it as a commented study file that :func:`~fjr_symbolic.tune.study_file.parse_study`
reads back to the same :class:`~fjr_symbolic.tune.study.Study`.  :func:`study_for_robot` is what
``fjr tune``, ``fjr robustness`` and ``fjr report`` use without ``--study``: the shipped study for
the built-in robot, a generated one for any other, written to a file the command names (``fjr
tune --out G``: ``G``'s name with ``.study.toml``; ``fjr robustness --gains G``: the same file, so
that it evaluates the gains on the study that tuned them; ``fjr report``: ``DIR/study.toml``).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import casadi as ca
import numpy as np

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.fileio import atomic_write
from fjr_symbolic.functions import named_function
from fjr_symbolic.gains import GAIN_CLASSES, LawName
from fjr_symbolic.laws import LawRegistry, law_spec
from fjr_symbolic.model import build_model
from fjr_symbolic.robot import Robot, UrdfRobotDescription, chain_joint_limits
from fjr_symbolic.robot_gains import SCALING, JointScales, derived_gains, is_paper_arm, joint_scales, significant
from fjr_symbolic.sim import Case, Disturbance, Scenario
from fjr_symbolic.tune.study import INDEXES, GainBounds, Study, Uncertainty, fit_population
from fjr_symbolic.tune.study_file import load_study

HOLD_FRACTION = 0.5
"""Largest static torque at a generated set point, as a fraction of the joint's torque limit [-]."""
SHRINK = 0.8
"""Factor by which the set point shrinks until the torque limits can hold it [-]."""
DECADE = 10.0
"""EGC, PID: the search box is [g / DECADE, g x DECADE] around the derived gain g [-]."""
DURATION_RANGE = (2.0, 6.0)
"""Run length of a generated study [s]: the shipped 3 s times the slowest time ratio, within this."""


def static_torque(robot: Robot) -> ca.Function:
    """The Function ``q -> g(q)`` [Nm] of the robot (the torque that holds the arm at rest at q)."""
    model = build_model(robot)
    return named_function("fjr_static_torque", {"q": model.q}, {"g": model.g})


def holdable_setpoint(robot: Robot, fraction: float = HOLD_FRACTION) -> tuple[tuple[float, ...], float]:
    """The paper's set-point pattern for ``robot.n`` joints, shrunk until the limits hold it.

    Returns
    -------
    qd, factor
        The set point [rad] (rounded to 0.01 rad) and the factor applied to ``(0.6, 0.5, ...)`` [-].
    """
    n = robot.n
    base = np.round(0.6 - 0.1 * np.arange(n), 10)
    if isinstance(robot, UrdfRobotDescription):
        lim = chain_joint_limits(robot)
        lo = np.array([x.lower for x in lim], dtype=float)
        hi = np.array([x.upper for x in lim], dtype=float)
        span = np.where(np.isfinite(hi - lo), hi - lo, 0.0)
        base = np.clip(base, np.where(np.isfinite(lo), lo + 0.1 * span, -np.inf),
                       np.where(np.isfinite(hi), hi - 0.1 * span, np.inf))
    g = static_torque(robot)
    limit = robot.vector("torque_limit")
    factor = 1.0
    for _ in range(30):
        qd = np.round(factor * base, 2)
        torque = np.abs(np.array(g(q=qd)["g"], dtype=float).ravel())
        if np.all(torque <= fraction * limit):
            return tuple(float(x) for x in qd), factor
        factor *= SHRINK
    return tuple(float(x) for x in np.round(factor * base, 2)), factor


def _bounds(law: LawName, robot: Robot, scales: JointScales, source: str) -> tuple[GainBounds, ...]:
    """The search box of ``law`` for the robot (module docstring)."""
    shipped = load_study(None)
    r = np.asarray(scales.reference) - 1
    out = []
    if law in (LawName.PBC_LSE, LawName.PBC):
        cls = GAIN_CLASSES[law]
        for b in shipped.tune:
            if b.name in cls.VECTOR:
                f = scales.factor(SCALING[law][b.name])
                lower = np.asarray(b.lower)[r] * f
                upper = np.asarray(b.upper)[r] * f
            elif b.name in cls.SCALAR:
                lower, upper = np.asarray(b.lower) * scales.torque_sum, np.asarray(b.upper) * scales.torque_sum
            else:
                continue
            out.append(GainBounds(b.name, tuple(significant(float(v)) for v in lower),
                                  tuple(significant(float(v)) for v in upper), b.log, source=source))
        return tuple(out)
    start = derived_gains(robot).for_law(law)
    for name in GAIN_CLASSES[law].VECTOR:
        g = np.asarray(getattr(start, name), dtype=float)
        out.append(GainBounds(name, tuple(significant(float(v)) for v in g / DECADE),
                              tuple(significant(float(v)) for v in g * DECADE), True, source=source))
    return tuple(out)


def initial_study(robot: Robot, law: LawName | str = LawName.PBC_LSE, source: str = "<fjr study init>") -> Study:
    """A study of ``law`` for ``robot``, derived from the shipped study (module docstring)."""
    if str(getattr(law, "value", law)) not in {k.value for k in SCALING}:
        known = ", ".join(k.value for k in SCALING)
        raise FJRInputError("<command line>", "--law", f"a study can be generated for {known}; got "
                            f"{getattr(law, 'value', law)!r} (write its [tune.*] bounds by hand)")
    law = LawName(law)
    shipped = load_study(None)
    scales = joint_scales(robot)
    qd, _ = holdable_setpoint(robot)
    slowest = float(np.max(np.sqrt(scales.inertia / scales.stiffness)))
    duration = min(max(math.ceil(2 * shipped.duration * slowest) / 2, DURATION_RANGE[0]), DURATION_RANGE[1])
    pulse = significant(shipped_pulse(shipped) * float(scales.torque[-1]))
    scenarios = (Scenario(qd=qd, name="nominal", case=Case.NOMINAL, dt=shipped.dt, duration=duration, source=source),
                 Scenario(qd=qd, name="disturbance", case=Case.DISTURBANCE, dt=shipped.dt, duration=duration,
                          disturbance=Disturbance.JOINT, disturbance_joint=robot.n, disturbance_torque=pulse,
                          disturbance_start=0.3, disturbance_duration=0.1, source=source))
    unc = shipped.uncertainty
    if isinstance(robot, UrdfRobotDescription):
        unc = dataclasses.replace(unc, link_mass=0.0, link_inertia=0.0)
    unc = dataclasses.replace(unc, source=source)
    tune = _bounds(law, robot, scales, source)
    cls = GAIN_CLASSES[law]
    fixed = tuple((k, v) for k, v in shipped.fixed if k in {f.name for f in dataclasses.fields(cls)})
    optimiser = fit_population(dataclasses.replace(shipped.optimiser, source=source), shipped.budget,
                               sum(len(b.lower) for b in tune))
    return Study(name=f"{robot.name} ({law.value}, generated)", law=law_spec(law), n=robot.n, tune=tune, fixed=fixed,
                 scenarios=scenarios, uncertainty=unc, objective=dataclasses.replace(shipped.objective, source=source),
                 optimiser=optimiser, budget=shipped.budget, seed=shipped.seed, dt=shipped.dt, duration=duration,
                 source=source)


def shipped_pulse(shipped: Study) -> float:
    """The torque of the shipped study's disturbance scenario [Nm] (1 Nm on the paper's joint 2)."""
    return next(sc.disturbance_torque for sc in shipped.scenarios if sc.case is Case.DISTURBANCE)


def _num(x: float) -> str:
    return repr(float(x))


def _list(values: tuple[float, ...] | np.ndarray) -> str:
    return "[" + ", ".join(_num(v) for v in values) + "]"


def study_toml(study: Study, robot: Robot, robot_file: str | None = None) -> str:
    """The study as a commented study file (it parses back to ``study``)."""
    scales = joint_scales(robot)
    limit = robot.vector("torque_limit")
    g = np.array(static_torque(robot)(q=np.array(study.scenarios[0].qd))["g"], dtype=float).ravel()
    lines = [f"# Tuning study of {study.law.name} for {robot.name!r}"
             + (f" ({robot_file})" if robot_file else "") + ", written by `fjr study init`.",
             "# Derived from the shipped study of the paper's arm (tuning/paper_2dof.toml): each joint matched",
             "# with a joint of the paper's arm and scaled by the ratios robot / paper (fjr_symbolic.robot_gains):"]
    lines += [f"#   joint {i + 1} <- paper joint {scales.reference[i]}: stiffness k = {scales.stiffness[i]:.4g}, "
              f"inertia m = {scales.inertia[i]:.4g}, torque t = {scales.torque[i]:.4g}" for i in range(robot.n)]
    lines += ["# Edit freely: every field is checked when the study is read.", "",
              f"name = {_quote(study.name)}", f"law = {_quote(study.law.name)}",
              f"budget = {study.budget}            # candidate gain sets the global search may evaluate "
              "(--budget overrides; a small budget shrinks the population)",
              f"seed = {study.seed}", "", "[simulation]",
              f"dt = {_num(study.dt)}             # control period [s]",
              f"duration = {_num(study.duration)}        # each run [s]: the shipped 3 s x the slowest joint's "
              "sqrt(m / k), in [2, 6] s", ""]
    rules = SCALING[LawName(study.law.name)]
    lines.append("# Search bounds (per joint; scalars scale with sum T_paper / sum T_robot); log: searched in log10.")
    for b in study.tune:
        if b.name in rules:
            a = rules[b.name]
            note = f"x k^{a[0]:g} m^{a[1]:g} t^{a[2]:g} of the paper joint's bounds" \
                if study.law.name in (LawName.PBC_LSE, LawName.PBC) else f"derived gain / {DECADE:g} .. x {DECADE:g}"
        else:
            note = "x sum T_paper / sum T_robot"
        lines += [f"[tune.{b.name}]   # {note}", f"lower = {_list(b.lower)}", f"upper = {_list(b.upper)}",
                  f"log = {'true' if b.log else 'false'}"]
    if study.fixed:
        lines += ["", "[fixed]"]
        lines += [f"{k} = {_list(v) if isinstance(v, tuple) else repr(v)}" for k, v in study.fixed]
    nominal, pulse = study.scenarios
    lines += ["", f"# Set point: the torque limits hold it, static torque g(q_d) = {_list(np.round(g, 4))} Nm against "
                  f"the limits {_list(limit)} Nm (at most {HOLD_FRACTION:g} of each).",
              "[[scenario]]", 'name = "nominal"', 'kind = "nominal"', f"qd = {_list(nominal.qd)}", "",
              "[[scenario]]   # a torque pulse on the last joint: the paper's 1 Nm on its 8 Nm joint x t of that joint",
              'name = "disturbance"', 'kind = "disturbance"', f"qd = {_list(pulse.qd)}",
              f"joint = {pulse.disturbance_joint}", f"torque = {_num(pulse.disturbance_torque)}   # [Nm]",
              f"start = {_num(pulse.disturbance_start)}   # [s]",
              f"length = {_num(pulse.disturbance_duration)}   # [s]",
              "", "[uncertainty]   # relative spreads s: factor 1 + s u, u ~ U[-1, 1], per joint (the shipped study's)"]
    u = study.uncertainty
    lines += [f"{k} = {_num(getattr(u, k))}" for k in Uncertainty.SPREADS]
    lines += [f"tuning_robots = {u.tuning_robots}      # the nominal robot first",
              f"held_out_robots = {u.held_out_robots}    # never seen by the search", "", "[objective]"]
    o = study.objective
    lines += [f"aggregate = {_quote(o.aggregate)}", f"saturation_fraction = {_num(o.saturation_fraction)}",
              f"min_decay_rate = {_num(o.min_decay_rate)}   # [1/s]", f"penalty = {_num(o.penalty)}",
              "[objective.weights]"]
    lines += [f"{k} = {_num(v)}" for k, v in o.weights if k in INDEXES]
    lines += ["[objective.scales]"]
    lines += [f"{k} = {_num(v)}" for k, v in o.scales if k in INDEXES]
    p = study.optimiser
    lines += ["", "[optimiser]", f"popsize = {p.popsize}", f"strategy = {_quote(p.strategy)}",
              f"mutation = {_list(p.mutation)}", f"recombination = {_num(p.recombination)}", f"tol = {_num(p.tol)}",
              f"init = {_quote(p.init)}", f"polish = {_quote(p.polish)}", f"polish_budget = {p.polish_budget}", ""]
    return "\n".join(lines)


def _quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def write_study(study: Study, robot: Robot, path: str | Path, robot_file: str | None = None,
                flag: str = "--out") -> Path:
    """Write :func:`study_toml` atomically; returns the path."""
    return atomic_write(path, study_toml(study, robot, robot_file), flag)


def study_path(gains_file: str | Path) -> Path:
    """Where the study generated for a gains file goes: the file's name with ``.study.toml``."""
    g = Path(gains_file)
    return g.with_name(g.stem + ".study.toml")


def budget_line(study: Study) -> str:
    """What the budget buys: generations x population = candidates of the global search, and the polish."""
    pop = study.optimiser.popsize * study.dimension
    polish = study.optimiser.polish_budget if study.optimiser.polish != "none" else 0
    return (f"budget {study.budget}: {study.budget // pop} generations of {pop} candidates (popsize "
            f"{study.optimiser.popsize} x {study.dimension} gains) = {study.evaluations()} evaluations"
            + (f", then up to {polish} of the {study.optimiser.polish} polish" if polish else ""))


def study_for_robot(robot: Robot, path: str | Path | None, generated: str | Path, law: LawName | str = LawName.PBC_LSE,
                    reuse: bool = True, registry: LawRegistry | None = None) -> tuple[Study, str]:
    """The study a command uses, and one line saying which.

    ``path`` (``--study``) if given; else the shipped study for the built-in robot; else the study
    generated for ``robot`` (:func:`initial_study`), written to ``generated`` -- or, with ``reuse``
    and ``generated`` already there (an earlier run wrote it, or the user edited it), that file,
    which is never overwritten.
    """
    if path is not None:
        study = load_study(path, registry)
        return study, f"study: {path}"
    if is_paper_arm(robot):
        return load_study(None), "study: the shipped study of the built-in robot (tuning/paper_2dof.toml)"
    target = Path(generated)
    if reuse and target.exists():
        return load_study(target), (f"study: {target} (written for this robot by an earlier run or edited; pass "
                                    "--study FILE to use another, delete it to regenerate)")
    study = initial_study(robot, law, source=str(target))
    write_study(study, robot, target, robot.source, flag="study")
    return load_study(target), (f"study: generated for {robot.name} ({robot.source}) and written to {target} "
                                "(fjr study init; edit it and pass --study to change it)")
