"""The tuning study: what to tune, against what, over which uncertainty (a TOML file).

A study file (``tuning/*.toml``) is a contract: unknown keys are refused, every number is
checked, and an error names the file, the field and the reason
(:class:`~fjr_symbolic.errors.FJRInputError`).  Layout::

    name = "paper-2dof"          # free text
    law = "pbc_lse"              # pbc_lse | pbc | egc | pid
    budget = 2000                # candidate gain sets evaluated by the global search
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

    [[scenario]]                 # at least one
    name = "nominal"
    kind = "nominal"             # nominal | disturbance
    qd = [0.6, 0.5]              # set point [rad]
    # disturbance only: joint (1-based), torque [Nm], start [s], length [s]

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
"""

from __future__ import annotations

import hashlib
import math
import tomllib
from dataclasses import dataclass, field, fields
from enum import Enum
from pathlib import Path
from typing import Any, Literal

import numpy as np

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import GAIN_CLASSES, LawName

_API = "<api>"

INDEXES: tuple[str, ...] = ("amp", "e_ss", "t_s", "overshoot", "effort", "chatter")
"""The indexes an objective may weigh: the paper's four (PAPER.md section 7), the control
effort ``int tau^T tau dt`` and the torque chatter (total variation of tau_m per second,
per joint: ``sum_k |tau_{k+1} - tau_k| / duration``), which catches gains that buy small
indexes with a torque that flips at the control rate on the encoder quantisation."""

DEFAULT_SCALES: dict[str, float] = {"amp": 1e-3, "e_ss": 1e-3, "t_s": 1.0, "overshoot": 1.0, "effort": 1.0,
                                    "chatter": 1e3}
"""Unit of each index in the objective: amp, e_ss [rad], t_s [s], overshoot [%], effort [Nm^2 s],
chatter [Nm/s]."""

Aggregate = Literal["worst", "mean"]
PolishMethod = Literal["none", "nelder-mead", "powell"]


class ScenarioKind(str, Enum):
    """What a scenario does to the robot during the run."""

    NOMINAL = "nominal"
    """Step to the set point, no external torque (the paper's case 1)."""
    DISTURBANCE = "disturbance"
    """Step plus an external torque pulse on one link during the transient (case 2)."""


@dataclass(frozen=True)
class GainBounds:
    """Search range of one tuned gain (per joint for vector gains)."""

    name: str
    """Gain name in the law's gains class (e.g. ``"Kp"``)."""
    lower: tuple[float, ...]
    """Lower bounds, one per joint (one entry for a scalar gain) [gain's unit]."""
    upper: tuple[float, ...]
    """Upper bounds, same length as ``lower`` [gain's unit]."""
    log: bool = False
    """Search in log10 of the gain (for a gain spanning decades)."""


@dataclass(frozen=True)
class Scenario:
    """One closed-loop run every candidate is simulated in."""

    name: str
    """Label in tables and plots."""
    kind: ScenarioKind
    """Nominal step, or step with a disturbance pulse."""
    qd: tuple[float, ...]
    """Set point q_d [rad], one per joint."""
    disturbance_joint: int = 0
    """Link the external torque acts on (1-based), 0 for none."""
    disturbance_torque: float = 0.0
    """Amplitude of the external torque pulse [Nm]."""
    disturbance_start: float = 0.0
    """Start of the pulse [s]."""
    disturbance_duration: float = 0.0
    """Length of the pulse [s]."""


@dataclass(frozen=True)
class Uncertainty:
    """Relative spreads of the perturbed robots and the sizes of the two sets."""

    link_mass: float = 0.0
    """Relative spread of each link mass [-]."""
    link_inertia: float = 0.0
    """Relative spread of each link inertia [-]."""
    motor_inertia: float = 0.0
    """Relative spread of each motor inertia [-]."""
    stiffness: float = 0.0
    """Relative spread of each joint stiffness [-]."""
    friction: float = 0.0
    """Relative spread of every friction coefficient (motor/link, viscous/Coulomb) [-]."""
    sensor_resolution: float = 0.0
    """Relative spread of the encoder counts per revolution [-]."""
    tuning_robots: int = 1
    """Robots in the tuning set; the first is the unperturbed robot [-]."""
    held_out_robots: int = 0
    """Robots in the held-out set, drawn independently, never seen by the optimiser [-]."""

    SPREADS = ("link_mass", "link_inertia", "motor_inertia", "stiffness", "friction", "sensor_resolution")

    def __post_init__(self) -> None:
        for key in self.SPREADS:
            _finite(_API, f"uncertainty.{key}", getattr(self, key), 0.0, hi=0.9)
        _int(_API, "uncertainty.tuning_robots", self.tuning_robots, 1)
        _int(_API, "uncertainty.held_out_robots", self.held_out_robots, 0)


@dataclass(frozen=True)
class Objective:
    """How the indexes of all runs become one number to minimise."""

    weights: tuple[tuple[str, float], ...]
    """(index, weight) pairs; indexes from :data:`INDEXES` [-]."""
    scales: tuple[tuple[str, float], ...]
    """(index, scale) pairs: each index is divided by its scale [index's unit]."""
    aggregate: Aggregate = "worst"
    """Combine the runs (robots x scenarios) by their worst case or their mean."""
    saturation_fraction: float = 0.05
    """Largest fraction of a run during which any joint may sit at its torque limit [-]."""
    min_decay_rate: float = 0.0
    """Certified decay rate (common quadratic Lyapunov function) the result must exceed [1/s]."""
    penalty: float = 1e3
    """Added per unit of constraint violation (saturation fraction, decay-rate shortfall) [-]."""


@dataclass(frozen=True)
class OptimiserSettings:
    """Differential evolution (:func:`scipy.optimize.differential_evolution`) and polish."""

    popsize: int = 10
    """Population = popsize x number of tuned scalars [-]."""
    strategy: str = "best1bin"
    """DE strategy name."""
    mutation: tuple[float, float] = (0.5, 1.0)
    """Dithered mutation range [-]."""
    recombination: float = 0.7
    """Crossover probability [-]."""
    tol: float = 0.0
    """Relative convergence tolerance (0: use the whole budget) [-]."""
    init: Literal["latinhypercube", "sobol", "halton", "random"] = "latinhypercube"
    """Initial population design."""
    polish: PolishMethod = "nelder-mead"
    """Local polish after the global search (``none`` to skip)."""
    polish_budget: int = 0
    """Evaluations allowed to the polish (0 with ``polish != none`` means no polish) [-]."""


_DE_STRATEGIES = ("best1bin", "best1exp", "rand1bin", "rand1exp", "rand2bin", "rand2exp",
                  "randtobest1bin", "randtobest1exp", "currenttobest1bin", "currenttobest1exp",
                  "best2bin", "best2exp")


@dataclass(frozen=True)
class Study:
    """A validated tuning study (see the module docstring for the file format)."""

    name: str
    """Study name (free text)."""
    law: LawName
    """Control law whose gains are tuned."""
    n: int
    """Number of joints (from the per-joint bounds and set points)."""
    tune: tuple[GainBounds, ...]
    """Tuned gains and their ranges."""
    fixed: tuple[tuple[str, Any], ...]
    """(gain, value) pairs held fixed; gains in neither list come from the start gains."""
    scenarios: tuple[Scenario, ...]
    """Runs every candidate is simulated in."""
    uncertainty: Uncertainty
    """Perturbed robots."""
    objective: Objective
    """Objective and constraints."""
    optimiser: OptimiserSettings
    """Search settings."""
    budget: int
    """Candidate gain sets the global search may evaluate [-]."""
    seed: int
    """Seed of the perturbed robots and of the optimiser [-]."""
    dt: float = 0.001
    """Control period [s]."""
    duration: float = 2.0
    """Length of each run [s]."""
    source: str = field(default=_API, compare=False)
    """Where the study came from, for error messages."""

    def __post_init__(self) -> None:
        _validate_study(self)

    @property
    def dimension(self) -> int:
        """Number of tuned scalars (the search dimension)."""
        return sum(len(b.lower) for b in self.tune)

    def weights(self) -> dict[str, float]:
        """Index -> weight (indexes not listed weigh 0)."""
        return {k: dict(self.objective.weights).get(k, 0.0) for k in INDEXES}

    def scales(self) -> dict[str, float]:
        """Index -> scale (the default scale for an index not listed)."""
        return {**DEFAULT_SCALES, **dict(self.objective.scales)}

    def fingerprint(self) -> str:
        """A hash of everything that changes the search (checkpoints refuse another study)."""
        text = repr(tuple((f.name, getattr(self, f.name)) for f in fields(self) if f.name != "source"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def with_overrides(self, budget: int | None = None, seed: int | None = None) -> "Study":
        """The same study with another budget and/or seed (the CLI's ``--budget``, ``--seed``)."""
        kw = {f.name: getattr(self, f.name) for f in fields(self)}
        if budget is not None:
            kw["budget"] = budget
        if seed is not None:
            kw["seed"] = seed
        return Study(**kw)


def _err(src: str, where: str, reason: str) -> FJRInputError:
    return FJRInputError(src, where, reason)


def _is_num(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _finite(src: str, where: str, x: Any, lo: float | None = None, lo_open: bool = False,
            hi: float | None = None) -> float:
    if not _is_num(x) or not math.isfinite(x):
        raise _err(src, where, f"must be a finite number, got {x!r}")
    if lo is not None and (x <= lo if lo_open else x < lo):
        raise _err(src, where, f"must be {'>' if lo_open else '>='} {lo}, got {x!r}")
    if hi is not None and x > hi:
        raise _err(src, where, f"must be <= {hi}, got {x!r}")
    return float(x)


def _int(src: str, where: str, x: Any, lo: int) -> int:
    if isinstance(x, bool) or not isinstance(x, int) or x < lo:
        raise _err(src, where, f"must be an integer >= {lo}, got {x!r}")
    return x


def _validate_study(s: Study) -> None:
    src = s.source
    if not isinstance(s.name, str) or not s.name.strip():
        raise _err(src, "name", "must be a non-empty string")
    if not isinstance(s.law, LawName):
        raise _err(src, "law", f"must be a LawName, got {s.law!r}")
    cls = GAIN_CLASSES[s.law]
    _int(src, "budget", s.budget, 1)
    _int(src, "seed", s.seed, 0)
    _finite(src, "simulation.dt", s.dt, 0.0, lo_open=True, hi=0.1)
    _finite(src, "simulation.duration", s.duration, 0.0, lo_open=True)
    if s.duration < 10 * s.dt:
        raise _err(src, "simulation.duration", f"must cover at least 10 control periods ({10 * s.dt} s)")
    _int(src, "n", s.n, 1)
    if not s.tune:
        raise _err(src, "tune", "at least one gain must be tuned")
    tuned = set()
    for b in s.tune:
        where = f"tune.{b.name}"
        if b.name not in cls.VECTOR + cls.SCALAR:
            raise _err(src, where, f"is not a tunable gain of {s.law.value} "
                                   f"(gains: {', '.join(cls.VECTOR + cls.SCALAR)})")
        if b.name in tuned:
            raise _err(src, where, "is listed twice")
        tuned.add(b.name)
        want = s.n if b.name in cls.VECTOR else 1
        for label, vals in (("lower", b.lower), ("upper", b.upper)):
            if len(vals) != want:
                raise _err(src, f"{where}.{label}", f"needs {want} entr{'y' if want == 1 else 'ies'}, got {len(vals)}")
            for v in vals:
                _finite(src, f"{where}.{label}", v, 0.0, lo_open=True)
        for j, (lo, hi) in enumerate(zip(b.lower, b.upper), start=1):
            if not lo < hi:
                raise _err(src, f"{where}", f"bounds are inverted or empty for entry {j}: lower {lo} >= upper {hi}")
    allowed_fixed = set(f.name for f in fields(cls)) - {"source"}
    for name, value in s.fixed:
        if name not in allowed_fixed:
            raise _err(src, f"fixed.{name}", f"is not a gain of {s.law.value} (gains: {', '.join(sorted(allowed_fixed))})")
        if name in tuned:
            raise _err(src, f"fixed.{name}", "is also tuned; list it in one place only")
        if name in cls.VECTOR and (not isinstance(value, tuple) or len(value) != s.n):
            raise _err(src, f"fixed.{name}", f"must be a list of {s.n} numbers, got {value!r}")
    if not s.scenarios:
        raise _err(src, "scenario", "at least one [[scenario]] is required")
    names = set()
    for i, sc in enumerate(s.scenarios, start=1):
        where = f"scenario[{i}]"
        if not isinstance(sc.name, str) or not sc.name.strip() or sc.name in names:
            raise _err(src, f"{where}.name", f"must be a non-empty, unique string, got {sc.name!r}")
        names.add(sc.name)
        if len(sc.qd) != s.n:
            raise _err(src, f"{where}.qd", f"needs {s.n} entries (one per joint), got {len(sc.qd)}")
        for v in sc.qd:
            _finite(src, f"{where}.qd", v)
        if sc.kind is ScenarioKind.DISTURBANCE:
            if not 1 <= sc.disturbance_joint <= s.n:
                raise _err(src, f"{where}.joint", f"must be a joint number in 1..{s.n}, got {sc.disturbance_joint}")
            _finite(src, f"{where}.torque", sc.disturbance_torque)
            if sc.disturbance_torque == 0:
                raise _err(src, f"{where}.torque", "must be non-zero for a disturbance scenario")
            _finite(src, f"{where}.start", sc.disturbance_start, 0.0, hi=s.duration)
            _finite(src, f"{where}.length", sc.disturbance_duration, 0.0, lo_open=True)
            if sc.disturbance_start + sc.disturbance_duration > s.duration:
                raise _err(src, f"{where}.length", f"the pulse ends after the run ({s.duration} s)")
    u = s.uncertainty
    for key in Uncertainty.SPREADS:
        _finite(src, f"uncertainty.{key}", getattr(u, key), 0.0, hi=0.9)
    _int(src, "uncertainty.tuning_robots", u.tuning_robots, 1)
    _int(src, "uncertainty.held_out_robots", u.held_out_robots, 0)
    o = s.objective
    for label, pairs in (("weights", o.weights), ("scales", o.scales)):
        for key, value in pairs:
            if key not in INDEXES:
                raise _err(src, f"objective.{label}.{key}", f"unknown index (allowed: {', '.join(INDEXES)})")
            _finite(src, f"objective.{label}.{key}", value, 0.0, lo_open=(label == "scales"))
    if not any(w > 0 for _, w in o.weights):
        raise _err(src, "objective.weights", "at least one weight must be > 0")
    if o.aggregate not in ("worst", "mean"):
        raise _err(src, "objective.aggregate", f"must be 'worst' or 'mean', got {o.aggregate!r}")
    _finite(src, "objective.saturation_fraction", o.saturation_fraction, 0.0, hi=1.0)
    _finite(src, "objective.min_decay_rate", o.min_decay_rate, 0.0)
    _finite(src, "objective.penalty", o.penalty, 0.0, lo_open=True)
    p = s.optimiser
    _int(src, "optimiser.popsize", p.popsize, 2)
    if p.strategy not in _DE_STRATEGIES:
        raise _err(src, "optimiser.strategy", f"unknown strategy {p.strategy!r} (allowed: {', '.join(_DE_STRATEGIES)})")
    if len(p.mutation) != 2:
        raise _err(src, "optimiser.mutation", "must be [low, high]")
    lo, hi = (_finite(src, "optimiser.mutation", m, 0.0, hi=2.0) for m in p.mutation)
    if not lo <= hi:
        raise _err(src, "optimiser.mutation", f"is inverted: {lo} > {hi}")
    _finite(src, "optimiser.recombination", p.recombination, 0.0, hi=1.0)
    _finite(src, "optimiser.tol", p.tol, 0.0)
    if p.init not in ("latinhypercube", "sobol", "halton", "random"):
        raise _err(src, "optimiser.init", f"unknown init {p.init!r}")
    if p.polish not in ("none", "nelder-mead", "powell"):
        raise _err(src, "optimiser.polish", f"must be none, nelder-mead or powell, got {p.polish!r}")
    _int(src, "optimiser.polish_budget", p.polish_budget, 0)
    pop = p.popsize * s.dimension
    if s.budget < 2 * pop:
        raise _err(src, "budget", f"must allow at least two DE generations of {pop} candidates (popsize "
                                  f"{p.popsize} x {s.dimension} tuned scalars): >= {2 * pop}, got {s.budget}")


# --------------------------------------------------------------------------------------- parsing


def _take(table: Any, allowed: tuple[str, ...], required: tuple[str, ...], src: str, prefix: str) -> dict[str, Any]:
    if not isinstance(table, dict):
        raise _err(src, prefix.rstrip(".") or "<file>", "must be a table")
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise _err(src, prefix + unknown[0], f"unknown key (allowed: {', '.join(allowed)})")
    for key in required:
        if key not in table:
            raise _err(src, prefix + key, "required key is missing")
    return table


def _numbers(src: str, where: str, value: Any) -> tuple[float, ...]:
    seq = value if isinstance(value, list) else [value]
    for v in seq:
        if not _is_num(v):
            raise _err(src, where, f"must be a number or a list of numbers, got {value!r}")
    return tuple(float(v) for v in seq)


def parse_study(data: dict[str, Any], source: str = _API) -> Study:
    """Build a :class:`Study` from a parsed TOML document.

    Raises
    ------
    FJRInputError
        For unknown keys, missing keys, wrong types or out-of-range values, naming the field.
    """
    top = _take(data, ("name", "law", "budget", "seed", "simulation", "tune", "fixed", "scenario",
                       "uncertainty", "objective", "optimiser"),
                ("name", "law", "budget", "seed", "tune", "scenario"), source, "")
    try:
        law = LawName(top["law"])
    except ValueError:
        raise _err(source, "law", f"must be one of {', '.join(l.value for l in LawName)}, got {top['law']!r}") from None
    sim = _take(top.get("simulation", {}), ("dt", "duration"), (), source, "simulation.")
    tune_tab = _take(top["tune"], tuple(top["tune"]) if isinstance(top["tune"], dict) else (), (), source, "tune.")
    tune = []
    for name, tab in tune_tab.items():
        tab = _take(tab, ("lower", "upper", "log"), ("lower", "upper"), source, f"tune.{name}.")
        log = tab.get("log", False)
        if not isinstance(log, bool):
            raise _err(source, f"tune.{name}.log", f"must be true or false, got {log!r}")
        tune.append(GainBounds(name, _numbers(source, f"tune.{name}.lower", tab["lower"]),
                               _numbers(source, f"tune.{name}.upper", tab["upper"]), log))
    fixed_tab = top.get("fixed", {})
    _take(fixed_tab, tuple(fixed_tab) if isinstance(fixed_tab, dict) else (), (), source, "fixed.")
    fixed = tuple((k, tuple(v) if isinstance(v, list) else v) for k, v in fixed_tab.items())
    if not isinstance(top["scenario"], list):
        raise _err(source, "scenario", "must be an array of tables ([[scenario]])")
    scenarios = []
    for i, tab in enumerate(top["scenario"], start=1):
        pre = f"scenario[{i}]."
        tab = _take(tab, ("name", "kind", "qd", "joint", "torque", "start", "length"), ("name", "kind", "qd"),
                    source, pre)
        try:
            kind = ScenarioKind(tab["kind"])
        except ValueError:
            raise _err(source, pre + "kind", f"must be nominal or disturbance, got {tab['kind']!r}") from None
        extra = ("joint", "torque", "start", "length")
        if kind is ScenarioKind.NOMINAL and any(k in tab for k in extra):
            raise _err(source, pre + next(k for k in extra if k in tab), "only a disturbance scenario takes it")
        if kind is ScenarioKind.DISTURBANCE:
            _take(tab, tuple(tab), ("joint", "torque", "start", "length"), source, pre)
            joint = tab["joint"]
            if isinstance(joint, bool) or not isinstance(joint, int):
                raise _err(source, pre + "joint", f"must be an integer joint number, got {joint!r}")
        for k in ("torque", "start", "length"):
            if k in tab and not _is_num(tab[k]):
                raise _err(source, pre + k, f"must be a number, got {tab[k]!r}")
        scenarios.append(Scenario(
            name=tab["name"], kind=kind, qd=_numbers(source, pre + "qd", tab["qd"]),
            disturbance_joint=tab.get("joint", 0), disturbance_torque=float(tab.get("torque", 0.0)),
            disturbance_start=float(tab.get("start", 0.0)), disturbance_duration=float(tab.get("length", 0.0))))
    unc_tab = _take(top.get("uncertainty", {}), tuple(f.name for f in fields(Uncertainty)), (), source,
                    "uncertainty.")
    for k, v in unc_tab.items():
        if k not in ("tuning_robots", "held_out_robots") and not _is_num(v):
            raise _err(source, f"uncertainty.{k}", f"must be a number, got {v!r}")
    try:
        unc = Uncertainty(**{k: (float(v) if k in Uncertainty.SPREADS else v) for k, v in unc_tab.items()})
    except FJRInputError as exc:
        raise FJRInputError(source, exc.field, exc.reason) from None
    obj_tab = _take(top.get("objective", {}), ("aggregate", "weights", "scales", "saturation_fraction",
                                               "min_decay_rate", "penalty"), ("weights",), source, "objective.")
    pairs = {}
    for label in ("weights", "scales"):
        tab = _take(obj_tab.get(label, {}), INDEXES, (), source, f"objective.{label}.")
        for k, v in tab.items():
            if not _is_num(v):
                raise _err(source, f"objective.{label}.{k}", f"must be a number, got {v!r}")
        pairs[label] = tuple((k, float(v)) for k, v in tab.items())
    for k in ("saturation_fraction", "min_decay_rate", "penalty"):
        if k in obj_tab and not _is_num(obj_tab[k]):
            raise _err(source, f"objective.{k}", f"must be a number, got {obj_tab[k]!r}")
    objective = Objective(weights=pairs["weights"], scales=pairs["scales"],
                          **{k: (float(v) if _is_num(v) else v) for k, v in obj_tab.items()
                             if k not in ("weights", "scales")})
    opt_tab = _take(top.get("optimiser", {}), tuple(f.name for f in fields(OptimiserSettings)), (), source,
                    "optimiser.")
    opt_kw = dict(opt_tab)
    if "mutation" in opt_kw:
        m = opt_kw["mutation"]
        opt_kw["mutation"] = tuple(m) if isinstance(m, list) else (m, m)
    optimiser = OptimiserSettings(**opt_kw)
    n = max([len(b.lower) for b in tune if b.name in GAIN_CLASSES[law].VECTOR] + [len(sc.qd) for sc in scenarios])
    for k in ("dt", "duration"):
        if k in sim and not _is_num(sim[k]):
            raise _err(source, f"simulation.{k}", f"must be a number, got {sim[k]!r}")
    return Study(name=top["name"], law=law, n=n, tune=tuple(tune), fixed=fixed, scenarios=tuple(scenarios),
                 uncertainty=unc, objective=objective, optimiser=optimiser, budget=top["budget"],
                 seed=top["seed"], dt=float(sim.get("dt", 0.001)), duration=float(sim.get("duration", 2.0)),
                 source=source)


def load_study(path: str | Path | None = None) -> Study:
    """Load and validate a study file; ``None`` loads ``tuning/paper_2dof.toml`` of the repository.

    Raises
    ------
    FJRInputError
        For an unreadable file, invalid TOML or any invalid field.
    """
    path = Path(path) if path is not None else default_study_path()
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise FJRInputError(str(path), "<file>", f"cannot be read: {exc.strerror}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise FJRInputError(str(path), "<file>", f"is not valid TOML: {exc}") from None
    return parse_study(data, str(path))


def default_study_path() -> Path:
    """``tuning/paper_2dof.toml`` next to the package (the shipped study of the built-in robot)."""
    return Path(__file__).resolve().parents[2] / "tuning" / "paper_2dof.toml"


def search_bounds(study: Study) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Flattened (lower, upper, log-flag) arrays of the tuned scalars, in :attr:`Study.tune` order."""
    lo = np.concatenate([np.asarray(b.lower) for b in study.tune])
    hi = np.concatenate([np.asarray(b.upper) for b in study.tune])
    log = np.concatenate([np.full(len(b.lower), b.log) for b in study.tune])
    return lo, hi, log


def set_points(study: Study) -> np.ndarray:
    """The distinct set points of the study's scenarios, in order of appearance, shape (Q, n) [rad]."""
    out: list[tuple[float, ...]] = []
    for sc in study.scenarios:
        if sc.qd not in out:
            out.append(sc.qd)
    return np.array(out, dtype=float)


def gains_from_vector(study: Study, base: Any, x: np.ndarray) -> Any:
    """The law's gains with the tuned scalars ``x`` (physical values) and the fixed gains.

    Parameters
    ----------
    study : Study
    base : LawGains
        Start gains of ``study.law`` (the paper's by default); gains neither tuned nor fixed
        keep their value from here.
    x : numpy.ndarray
        Tuned scalars in :func:`search_bounds` order (physical, not log).

    Returns
    -------
    LawGains
        Validated gains of ``study.law``.
    """
    cls = GAIN_CLASSES[study.law]
    kw = {f.name: getattr(base, f.name) for f in fields(base) if f.name != "source"}
    kw.update(dict(study.fixed))
    x = np.asarray(x, dtype=float).ravel()
    if x.size != study.dimension:
        raise _err(_API, "x", f"needs {study.dimension} tuned scalars, got {x.size}")
    i = 0
    for b in study.tune:
        k = len(b.lower)
        vals = tuple(float(v) for v in x[i:i + k])
        kw[b.name] = vals if b.name in cls.VECTOR else vals[0]
        i += k
    return cls(**kw)


def vector_from_gains(study: Study, gains: Any) -> np.ndarray:
    """The tuned scalars of ``gains`` in :func:`search_bounds` order (inverse of :func:`gains_from_vector`)."""
    return np.concatenate([np.atleast_1d(np.asarray(getattr(gains, b.name), dtype=float)) for b in study.tune])
