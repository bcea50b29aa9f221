"""The study file (TOML): parsed into a :class:`~fjr_symbolic.tune.study.Study`.

A study file (``tuning/*.toml``) is a contract: unknown keys are refused, every number is
checked, and an error names the file, the field and the reason
(:class:`~fjr_symbolic.errors.FJRInputError`).  Layout::

    name = "paper-2dof"          # free text
    law = "pbc_lse"              # the law tuned: a built-in law (pbc_lse, pbc, egc, pid, pd_cgc, pd_ogc,
                                 #   pd_qbar, torque_fb, lqr) or a user law loaded with --law-file
    laws = "all"                 # optional: every law the bounds are for ("all", or a list of names);
                                 #   `fjr tune --laws` tunes each with the same scenarios, robots, budget
    budget = 2000                # candidate gain sets the global search may evaluate (a small budget
                                 # shrinks the population, as --budget does: fit_population)
    seed = 2019                  # seeds the perturbed robots and the optimiser

    [simulation]
    dt = 0.001                   # control period [s]
    duration = 2.0               # length of every run [s]

    [tune.Kp]                    # one table per tuned gain
    lower = [10.0, 2.0]          # per joint for vector gains, a number for scalar gains
    upper = [400.0, 200.0]
    log = true                   # search in log10 (for gains spanning decades)

    [fixed]                      # gains held fixed (others come from the start gains)
    newton_tol = 0.001

    [[scenario]]                 # at least one; each becomes a fjr_symbolic.sim.Scenario
    name = "nominal"
    kind = "nominal"             # nominal | disturbance (the Scenario's case)
    qd = [0.6, 0.5]              # set point [rad]
    # disturbance only: start [s], length [s], and one of
    #   joint (1-based) + torque [Nm]: a torque across that joint (between links k-1 and k);
    #   link (1-based) + couple [Nm]: an external couple on that link (T on joints 1..k);
    #   force = [F_x, F_y] [N] with optional point (fraction of the last link from its
    #   joint, default 1 = its end): a push on the last link, J^T F

    [uncertainty]                # relative spreads s: factor 1 + s u, u ~ U[-1, 1]
    link_mass = 0.1
    link_inertia = 0.1
    motor_inertia = 0.1
    stiffness = 0.05
    friction = 0.3
    sensor_resolution = 0.0
    tuning_robots = 4            # size of the tuning set (the nominal robot is the first)
    held_out_robots = 8          # size of the held-out set (never seen by the optimiser)

    [objective]
    aggregate = "worst"          # worst | mean, over robots x scenarios
    saturation_fraction = 0.05   # largest fraction of a run any joint may saturate [-]
    min_decay_rate = 0.5         # certified decay rate the result must exceed [1/s]
    [objective.weights]          # amp, e_ss, t_s, overshoot, effort, chatter
    [objective.scales]           # each index is divided by its scale (its unit of "1")

    [optimiser]                  # differential evolution settings (all optional)

The shipped study of the built-in robot is package data
(``fjr_symbolic/data/studies/paper_2dof.toml``, :func:`default_study_path`); the copy in
the repository's ``tuning/`` is the user-facing one and a test keeps the two identical.
"""

from __future__ import annotations

from dataclasses import fields
from importlib import resources
from pathlib import Path
from typing import Any

from fjr_symbolic.checks import API, boolean, enum_value, integer, is_number, numbers, read_toml, relabel, take
from fjr_symbolic.defaults import CONTROL_PERIOD
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import Size
from fjr_symbolic.laws import LawRegistry, LawSpec, law_registry
from fjr_symbolic.sim import Case, Disturbance, Scenario
from fjr_symbolic.tune.study import (
    INDEXES,
    GainBounds,
    Objective,
    OptimiserSettings,
    Study,
    Uncertainty,
    check_simulation,
    fit_population,
)

_TOP = ("name", "law", "laws", "budget", "seed", "simulation", "tune", "fixed", "scenario", "uncertainty",
        "objective", "optimiser")
_PULSE = {"joint": "disturbance_joint", "torque": "disturbance_torque", "start": "disturbance_start",
          "length": "disturbance_duration"}
"""Study-file key of a joint-torque disturbance scenario -> :class:`~fjr_symbolic.sim.Scenario` field."""
_PUSH = {"force": "disturbance_force", "point": "disturbance_point", "start": "disturbance_start",
         "length": "disturbance_duration"}
"""Study-file key of a push (force) disturbance scenario -> :class:`~fjr_symbolic.sim.Scenario` field."""
_COUPLE = {"link": "disturbance_joint", "couple": "disturbance_torque", "start": "disturbance_start",
           "length": "disturbance_duration"}
"""Study-file key of an external couple on a link -> :class:`~fjr_symbolic.sim.Scenario` field."""
_KEYS = tuple(dict.fromkeys([*_PULSE, *_PUSH, *_COUPLE]))


def _number_keys(tab: dict[str, Any], keys: tuple[str, ...], source: str, prefix: str) -> None:
    for k in keys:
        if k in tab and not is_number(tab[k]):
            raise FJRInputError(source, prefix + k, f"must be a number, got {tab[k]!r}")


def _scenario(tab: Any, i: int, dt: float, duration: float, source: str) -> Scenario:
    pre = f"scenario[{i}]."
    tab = take(tab, ("name", "kind", "qd", *_KEYS), ("name", "kind", "qd"), source, pre)
    case = enum_value(Case, tab["kind"], source, pre + "kind")
    if case is Case.NOMINAL and any(k in tab for k in _KEYS):
        raise FJRInputError(source, pre + next(k for k in _KEYS if k in tab), "only a disturbance scenario takes it")
    pulse: dict[str, Any] = {}
    if case is Case.DISTURBANCE and "force" in tab:
        take(tab, tuple(tab), ("force", "start", "length"), source, pre)
        for key in ("joint", "torque"):
            if key in tab:
                raise FJRInputError(source, pre + key, "a push (force) scenario takes no joint torque")
        _number_keys(tab, ("point", "start", "length"), source, pre)
        pulse = {field: (numbers(tab[key], source, pre + key) if key == "force" else float(tab[key]))
                 for key, field in _PUSH.items() if key in tab}
        pulse["disturbance"] = Disturbance.FORCE
    elif case is Case.DISTURBANCE:
        couple = "couple" in tab or "link" in tab
        keys, where, kind = (_COUPLE, "link", Disturbance.COUPLE) if couple else (_PULSE, "joint", Disturbance.JOINT)
        take(tab, tuple(tab), tuple(keys), source, pre)
        for key in ("joint", "torque") if couple else ("link", "couple"):
            if key in tab:
                raise FJRInputError(source, pre + key, "a scenario takes joint + torque (a torque across a joint) "
                                                       "or link + couple (a couple on a link), not both")
        k = tab[where]
        if isinstance(k, bool) or not isinstance(k, int):
            raise FJRInputError(source, pre + where, f"must be an integer {where} number, got {k!r}")
        _number_keys(tab, ("couple" if couple else "torque", "start", "length"), source, pre)
        qd_len = len(tab["qd"]) if isinstance(tab["qd"], list) else 1
        if not 1 <= k <= qd_len:
            raise FJRInputError(source, pre + where, f"must be a {where} number in 1..{qd_len}, got {k}")
        pulse = {field: (tab[key] if key == where else float(tab[key])) for key, field in keys.items()}
        pulse["disturbance"] = kind
    if not isinstance(tab["name"], str):
        raise FJRInputError(source, pre + "name", f"must be a non-empty, unique string, got {tab['name']!r}")
    try:
        return Scenario(qd=numbers(tab["qd"], source, pre + "qd"), name=tab["name"], case=case, dt=dt,
                        duration=duration, source=source, **pulse)
    except FJRInputError as exc:
        names = _COUPLE if pulse.get("disturbance") is Disturbance.COUPLE else _PULSE
        key = {v: k for k, v in names.items()}.get(exc.field, exc.field)
        raise relabel(FJRInputError(source, key, exc.reason), source, pre) from None


def _laws(top: dict[str, Any], registry: LawRegistry, source: str) -> tuple[LawSpec, tuple[LawSpec, ...]]:
    """The study's law and its ``laws`` (``"all"``, ``"paper"`` or a list of names) from the registry."""
    if not isinstance(top["law"], str):
        raise FJRInputError(source, "law", f"must be a law's name, got {top['law']!r}")
    try:
        law = registry.get(top["law"], "law")
        value = top.get("laws", [law.name])
        if isinstance(value, list) and all(isinstance(x, str) for x in value):
            laws = registry.select(",".join(value), "laws")
        elif value in ("all", "paper"):
            laws = registry.select(value, "laws")
        else:
            raise FJRInputError(source, "laws", f"must be \"all\", \"paper\" or a list of law names, got {value!r}")
    except FJRInputError as exc:
        raise FJRInputError(source, exc.field, exc.reason) from None
    return law, laws if law in laws else (law, *laws)


def parse_study(data: dict[str, Any], source: str = API, registry: LawRegistry | None = None) -> Study:
    """Build a :class:`~fjr_symbolic.tune.study.Study` from a parsed TOML document.

    ``registry`` names the laws the study may use (default: the built-in laws; a user law needs
    its law file, :func:`fjr_symbolic.laws.law_registry`).

    Raises
    ------
    FJRInputError
        For unknown keys, missing keys, wrong types or out-of-range values, naming the field.
    """
    top = take(data, _TOP, ("name", "law", "budget", "seed", "tune", "scenario"), source, "")
    law, laws = _laws(top, registry if registry is not None else law_registry(), source)
    sim = take(top.get("simulation", {}), ("dt", "duration"), (), source, "simulation.")
    _number_keys(sim, ("dt", "duration"), source, "simulation.")
    dt, duration = float(sim.get("dt", CONTROL_PERIOD)), float(sim.get("duration", 2.0))
    check_simulation(dt, duration, source)
    tune_tab = take(top["tune"], tuple(top["tune"]) if isinstance(top["tune"], dict) else (), (), source, "tune.")
    tune = []
    try:
        for name, tab in tune_tab.items():
            tab = take(tab, ("lower", "upper", "log"), ("lower", "upper"), source, f"tune.{name}.")
            log = boolean(tab.get("log", False), source, f"tune.{name}.log")
            tune.append(GainBounds(name, numbers(tab["lower"], source, f"tune.{name}.lower"),
                                   numbers(tab["upper"], source, f"tune.{name}.upper"), log, source=source))
    except FJRInputError as exc:
        raise relabel(exc, source) from None
    fixed_tab = top.get("fixed", {})
    take(fixed_tab, tuple(fixed_tab) if isinstance(fixed_tab, dict) else (), (), source, "fixed.")
    fixed = tuple((k, tuple(v) if isinstance(v, list) else v) for k, v in fixed_tab.items())
    if not isinstance(top["scenario"], list):
        raise FJRInputError(source, "scenario", "must be an array of tables ([[scenario]])")
    scenarios = tuple(_scenario(tab, i, dt, duration, source) for i, tab in enumerate(top["scenario"], start=1))
    unc_tab = take(top.get("uncertainty", {}), tuple(f.name for f in fields(Uncertainty) if f.name != "source"),
                   (), source, "uncertainty.")
    _number_keys(unc_tab, Uncertainty.SPREADS, source, "uncertainty.")
    unc_kw: dict[str, Any] = {k: (float(v) if k in Uncertainty.SPREADS else v) for k, v in unc_tab.items()}
    unc = Uncertainty(**unc_kw, source=source)
    obj_tab = take(top.get("objective", {}), ("aggregate", "weights", "scales", "saturation_fraction",
                                              "min_decay_rate", "penalty"), ("weights",), source, "objective.")
    pairs = {}
    for label in ("weights", "scales"):
        tab = take(obj_tab.get(label, {}), INDEXES, (), source, f"objective.{label}.")
        _number_keys(tab, tuple(tab), source, f"objective.{label}.")
        pairs[label] = tuple((k, float(v)) for k, v in tab.items())
    _number_keys(obj_tab, ("saturation_fraction", "min_decay_rate", "penalty"), source, "objective.")
    obj_kw: dict[str, Any] = {k: (float(v) if is_number(v) else v) for k, v in obj_tab.items()
                              if k not in ("weights", "scales")}
    objective = Objective(weights=pairs["weights"], scales=pairs["scales"], source=source, **obj_kw)
    opt_kw = take(top.get("optimiser", {}), tuple(f.name for f in fields(OptimiserSettings) if f.name != "source"),
                  (), source, "optimiser.")
    if "mutation" in opt_kw:
        m = opt_kw["mutation"]
        opt_kw["mutation"] = tuple(m) if isinstance(m, list) else (m, m)
    optimiser = OptimiserSettings(**opt_kw, source=source)
    sizes = {k: v for spec in laws for k, v in spec.gain_sizes.items()}
    per_joint = {Size.JOINT: 1, Size.STATE: 4}
    n = max([len(b.lower) // per_joint[sizes[b.name]] for b in tune if sizes.get(b.name) in per_joint]
            + [len(sc.qd) for sc in scenarios])
    integer(top["budget"], source, "budget", 1)
    dimension = max(sum(len(b.lower) for b in tune if b.name in spec.gain_sizes) for spec in laws)
    optimiser = fit_population(optimiser, top["budget"], dimension)  # as --budget does (Study.with_overrides)
    return Study(name=top["name"], law=law, n=n, tune=tuple(tune), fixed=fixed, scenarios=scenarios,
                 uncertainty=unc, objective=objective, optimiser=optimiser, budget=top["budget"],
                 seed=top["seed"], dt=dt, duration=duration, laws=laws, source=source)


def load_study(path: str | Path | None = None, registry: LawRegistry | None = None) -> Study:
    """Load and validate a study file; ``None`` loads the shipped study of the built-in robot.

    ``registry``: the laws it may name (default the built-in ones; see :func:`parse_study`).

    Raises
    ------
    FJRInputError
        For an unreadable or non-UTF-8 file, invalid TOML or any invalid field.
    """
    path = Path(path) if path is not None else default_study_path()
    return parse_study(read_toml(path), str(path), registry)


def default_study_path() -> Path:
    """The shipped study of the built-in robot (package data; identical to ``tuning/paper_2dof.toml``)."""
    return Path(str(resources.files("fjr_symbolic") / "data" / "studies" / "paper_2dof.toml"))
