"""The tuning study's types: what to tune, against what, over which uncertainty.

Each part validates itself when built (:class:`GainBounds`, :class:`Uncertainty`,
:class:`Objective`, :class:`OptimiserSettings`, the scenarios are
:class:`fjr_symbolic.sim.Scenario`); :class:`Study` checks only the relations between
them (gain names of the law, per-joint lengths, scenario windows inside the run, the
budget against the population).  The file format is parsed by
:mod:`fjr_symbolic.tune.study_file`; the search space lives in :mod:`fjr_symbolic.tune.space`.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field, fields, replace
from typing import Literal

from fjr_symbolic.checks import API, integer, number
from fjr_symbolic.defaults import CONTROL_PERIOD
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import Size, default_gains
from fjr_symbolic.laws import LawSpec, law_spec
from fjr_symbolic.sim import Case, Disturbance, Scenario

INDEXES: tuple[str, ...] = ("amp", "e_ss", "t_s", "overshoot", "effort", "chatter")
"""The indexes an objective may weigh: the paper's four (the paper's section 7), the control
effort ``int tau^T tau dt`` and the torque chatter (total variation of tau_m per second,
per joint: ``sum_k |tau_{k+1} - tau_k| / duration``), which catches gains that buy small
indexes with a torque that flips at the control rate on the encoder quantisation."""

DEFAULT_SCALES: dict[str, float] = {"amp": 1e-3, "e_ss": 1e-3, "t_s": 1.0, "overshoot": 1.0, "effort": 1.0,
                                    "chatter": 1e3}
"""Unit of each index in the objective: amp, e_ss [rad], t_s [s], overshoot [%], effort [Nm^2 s],
chatter [Nm/s]."""

Aggregate = Literal["worst", "mean"]
"""How the runs (robots x scenarios) of a candidate combine: worst case or mean."""
PolishMethod = Literal["none", "nelder-mead", "powell"]
"""Local polish after the global search."""
InitMethod = Literal["latinhypercube", "sobol", "halton", "random"]
"""Initial population design of differential evolution."""

_AGGREGATES: tuple[str, ...] = ("worst", "mean")
_POLISH: tuple[str, ...] = ("none", "nelder-mead", "powell")
_INITS: tuple[str, ...] = ("latinhypercube", "sobol", "halton", "random")
_DE_STRATEGIES: tuple[str, ...] = (
    "best1bin", "best1exp", "rand1bin", "rand1exp", "rand2bin", "rand2exp", "randtobest1bin", "randtobest1exp",
    "currenttobest1bin", "currenttobest1exp", "best2bin", "best2exp")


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
    source: str = field(default=API, compare=False)
    """Where the bounds came from, for error messages."""

    def __post_init__(self) -> None:
        src, where = self.source, f"tune.{self.name}"
        for label, vals in (("lower", self.lower), ("upper", self.upper)):
            for v in vals:
                number(v, src, f"{where}.{label}", 0.0, lo_open=True)
        for j, (lo, hi) in enumerate(zip(self.lower, self.upper), start=1):
            if not lo < hi:
                raise FJRInputError(src, where, f"bounds are inverted or empty for entry {j}: lower {lo} >= upper {hi}")
        if not isinstance(self.log, bool):
            raise FJRInputError(src, f"{where}.log", f"must be true or false, got {self.log!r}")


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
    source: str = field(default=API, compare=False)
    """Where the spreads came from, for error messages."""

    SPREADS = ("link_mass", "link_inertia", "motor_inertia", "stiffness", "friction", "sensor_resolution")

    def __post_init__(self) -> None:
        for key in self.SPREADS:
            number(getattr(self, key), self.source, f"uncertainty.{key}", 0.0, hi=0.9)
        integer(self.tuning_robots, self.source, "uncertainty.tuning_robots", 1)
        integer(self.held_out_robots, self.source, "uncertainty.held_out_robots", 0)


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
    source: str = field(default=API, compare=False)
    """Where the objective came from, for error messages."""

    def __post_init__(self) -> None:
        src = self.source
        for label, pairs in (("weights", self.weights), ("scales", self.scales)):
            for key, value in pairs:
                if key not in INDEXES:
                    raise FJRInputError(src, f"objective.{label}.{key}",
                                        f"unknown index (allowed: {', '.join(INDEXES)})")
                number(value, src, f"objective.{label}.{key}", 0.0, lo_open=(label == "scales"))
        if not any(w > 0 for _, w in self.weights):
            raise FJRInputError(src, "objective.weights", "at least one weight must be > 0")
        if self.aggregate not in _AGGREGATES:
            raise FJRInputError(src, "objective.aggregate", f"must be 'worst' or 'mean', got {self.aggregate!r}")
        number(self.saturation_fraction, src, "objective.saturation_fraction", 0.0, hi=1.0)
        number(self.min_decay_rate, src, "objective.min_decay_rate", 0.0)
        number(self.penalty, src, "objective.penalty", 0.0, lo_open=True)


@dataclass(frozen=True)
class OptimiserSettings:
    """Differential evolution (:func:`scipy.optimize.differential_evolution`) and polish."""

    popsize: int = 10
    """Population = popsize x number of tuned scalars [-]."""
    strategy: str = "best1bin"
    """DE strategy name (one of scipy's)."""
    mutation: tuple[float, float] = (0.5, 1.0)
    """Dithered mutation range [-]."""
    recombination: float = 0.7
    """Crossover probability [-]."""
    tol: float = 0.0
    """Relative convergence tolerance (0: use the whole budget) [-]."""
    init: InitMethod = "latinhypercube"
    """Initial population design."""
    polish: PolishMethod = "nelder-mead"
    """Local polish after the global search (``none`` to skip)."""
    polish_budget: int = 0
    """Evaluations allowed to the polish (0 with ``polish != none`` means no polish) [-]."""
    source: str = field(default=API, compare=False)
    """Where the settings came from, for error messages."""

    def __post_init__(self) -> None:
        src = self.source
        integer(self.popsize, src, "optimiser.popsize", 1)
        if self.strategy not in _DE_STRATEGIES:
            raise FJRInputError(src, "optimiser.strategy",
                                f"unknown strategy {self.strategy!r} (allowed: {', '.join(_DE_STRATEGIES)})")
        if len(self.mutation) != 2:
            raise FJRInputError(src, "optimiser.mutation", "must be [low, high]")
        lo, hi = (number(m, src, "optimiser.mutation", 0.0, hi=2.0) for m in self.mutation)
        if not lo <= hi:
            raise FJRInputError(src, "optimiser.mutation", f"is inverted: {lo} > {hi}")
        number(self.recombination, src, "optimiser.recombination", 0.0, hi=1.0)
        number(self.tol, src, "optimiser.tol", 0.0)
        if self.init not in _INITS:
            raise FJRInputError(src, "optimiser.init", f"unknown init {self.init!r}")
        if self.polish not in _POLISH:
            raise FJRInputError(src, "optimiser.polish", f"must be none, nelder-mead or powell, got {self.polish!r}")
        integer(self.polish_budget, src, "optimiser.polish_budget", 0)


@dataclass(frozen=True)
class Study:
    """A validated tuning study (see :mod:`fjr_symbolic.tune.study_file` for the file format)."""

    name: str
    """Study name (free text)."""
    law: LawSpec
    """Control law whose gains are tuned (a name of a built-in law is turned into its spec)."""
    n: int
    """Number of joints (from the per-joint bounds and set points)."""
    tune: tuple[GainBounds, ...]
    """Tuned gains and their ranges."""
    fixed: tuple[tuple[str, float | tuple[float, ...]], ...]
    """(gain, value) pairs held fixed; gains in neither list come from the start gains."""
    scenarios: tuple[Scenario, ...]
    """Runs every candidate is simulated in (the simulator's scenarios, each with a name)."""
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
    dt: float = CONTROL_PERIOD
    """Control period [s]."""
    duration: float = 2.0
    """Length of each run [s]."""
    laws: tuple[LawSpec, ...] = ()
    """Every law the study is for (``()``: ``law`` alone).  With several, ``tune`` bounds the gains of
    all of them (shared names with one range: the comparison of laws is fair), and
    :func:`~fjr_symbolic.tune.study_for_law` gives each law's own study, which is what is tuned."""
    source: str = field(default=API, compare=False)
    """Where the study came from, for error messages."""

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "law", law_spec(self.law))
            object.__setattr__(self, "laws", tuple(law_spec(x) for x in self.laws) or (self.law,))
        except FJRInputError as exc:
            raise FJRInputError(self.source, "law", exc.reason) from None
        check_study(self)

    @property
    def dimension(self) -> int:
        """Number of tuned scalars of a law (the search dimension; the largest of the laws' for a multi-law study)."""
        return max(sum(len(b.lower) for b in self.tune if b.name in spec.gain_sizes) for spec in self.laws)

    def weights(self) -> dict[str, float]:
        """Index -> weight (indexes not listed weigh 0)."""
        return {k: dict(self.objective.weights).get(k, 0.0) for k in INDEXES}

    def scales(self) -> dict[str, float]:
        """Index -> scale (the default scale for an index not listed)."""
        return {**DEFAULT_SCALES, **dict(self.objective.scales)}

    def fingerprint(self) -> str:
        """A hash of everything that changes the search (checkpoints refuse another study)."""
        text = repr(tuple((f.name, _canonical(getattr(self, f.name))) for f in fields(self) if f.name != "source"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def with_overrides(self, budget: int | None = None, seed: int | None = None) -> Study:
        """The same study with another budget and/or seed (the CLI's ``--budget``, ``--seed``).

        The budget is fitted to the population as a study file's is (:func:`fit_population`), so
        ``--budget N`` and ``budget = N`` in the file run the same search.
        """
        kw = {f.name: getattr(self, f.name) for f in fields(self)}
        if budget is not None:
            kw["budget"] = budget
            kw["optimiser"] = fit_population(self.optimiser, budget, self.dimension)
        if seed is not None:
            kw["seed"] = seed
        return Study(**kw)

    def evaluations(self) -> int:
        """Candidates the global search evaluates: whole generations of ``popsize x dimension``, at most
        the budget (the polish, ``optimiser.polish_budget``, comes on top) [-]."""
        pop = self.optimiser.popsize * self.dimension
        return (self.budget // pop) * pop


def fit_population(optimiser: OptimiserSettings, budget: int, dimension: int) -> OptimiserSettings:
    """The optimiser settings for a budget: a budget below two DE generations of ``popsize x dimension``
    candidates shrinks ``popsize`` to the largest that allows two (at least 1, and at least 5 candidates
    per generation, scipy's minimum); below two generations of ``dimension`` candidates the study is
    refused by its check.  The same rule for a study file's ``budget`` and for ``--budget``.
    """
    if isinstance(budget, bool) or not isinstance(budget, int) or dimension < 1:
        return optimiser
    fit = budget // (2 * dimension)
    fit = max(fit, -(-5 // dimension)) if fit >= 1 else fit  # scipy's DE needs >= 5 per generation
    if 1 <= fit < optimiser.popsize:   # a small budget: a smaller population, still two generations
        return replace(optimiser, popsize=fit)
    return optimiser


def _canonical(value: object) -> object:
    """The study-relevant content of a field for the fingerprint (scenarios by their run-defining fields,
    laws by name and law-file digest)."""
    if isinstance(value, LawSpec):
        return (value.name, value.digest)
    if isinstance(value, tuple) and value and isinstance(value[0], LawSpec):
        return tuple(_canonical(v) for v in value)
    if isinstance(value, tuple) and value and isinstance(value[0], Scenario):
        return tuple((sc.name, sc.case.value, sc.qd, sc.disturbance.value, sc.disturbance_joint, sc.disturbance_torque,
                      sc.disturbance_force, sc.disturbance_point, sc.disturbance_start, sc.disturbance_duration)
                     for sc in value)
    return value


def check_simulation(dt: float, duration: float, source: str) -> None:
    """The ``[simulation]`` table: 0 < dt <= 0.1 s, duration > 0 covering at least 10 periods."""
    number(dt, source, "simulation.dt", 0.0, lo_open=True, hi=0.1)
    number(duration, source, "simulation.duration", 0.0, lo_open=True)
    if duration < 10 * dt:
        raise FJRInputError(source, "simulation.duration", f"must cover at least 10 control periods ({10 * dt} s)")


def check_study(s: Study) -> None:
    """The cross-field checks of a study (each part has validated itself).

    Raises
    ------
    FJRInputError
        Naming the study file's field and the reason.
    """
    src = s.source
    if not isinstance(s.name, str) or not s.name.strip():
        raise FJRInputError(src, "name", "must be a non-empty string")
    if s.law not in s.laws:
        raise FJRInputError(src, "laws", f"must include the study's law {s.law.name}")
    integer(s.budget, src, "budget", 1)
    integer(s.seed, src, "seed", 0)
    check_simulation(s.dt, s.duration, src)
    integer(s.n, src, "n", 1)
    if not s.tune:
        raise FJRInputError(src, "tune", "at least one gain must be tuned")
    sizes: dict[str, Size] = {}
    for spec in s.laws:
        for k, size in spec.gain_sizes.items():
            if sizes.setdefault(k, size) is not size:
                raise FJRInputError(src, f"tune.{k}", f"has different sizes in the study's laws ({sizes[k].value} "
                                                      f"and {size.value} in {spec.name}): tune the laws apart")
    names = ", ".join(x.name for x in s.laws)
    tuned: set[str] = set()
    for b in s.tune:
        where = f"tune.{b.name}"
        if b.name not in sizes:
            raise FJRInputError(src, where, f"is not a tunable gain of {names} (gains: {', '.join(sizes)})")
        if b.name in tuned:
            raise FJRInputError(src, where, "is listed twice")
        tuned.add(b.name)
        want = sizes[b.name].length(s.n)
        for label, vals in (("lower", b.lower), ("upper", b.upper)):
            if len(vals) != want:
                raise FJRInputError(src, f"{where}.{label}",
                                    f"needs {want} entr{'y' if want == 1 else 'ies'}, got {len(vals)}")
    for spec in s.laws:
        if not tuned & set(spec.gain_sizes):
            raise FJRInputError(src, "tune", f"none of the tuned gains belongs to {spec.name}")
    allowed_fixed = {f.name for spec in s.laws if spec.gains_class is not None
                     for f in fields(spec.gains_class)} - {"source"}
    for name, value in s.fixed:
        if name not in allowed_fixed:
            raise FJRInputError(src, f"fixed.{name}",
                                f"is not a gain of {names} (gains: {', '.join(sorted(allowed_fixed))})")
        if name in tuned:
            raise FJRInputError(src, f"fixed.{name}", "is also tuned; list it in one place only")
        size = sizes.get(name, Size.SCALAR)
        if size is not Size.SCALAR and (not isinstance(value, tuple) or len(value) != size.length(s.n)):
            raise FJRInputError(src, f"fixed.{name}", f"must be a list of {size.length(s.n)} numbers, got {value!r}")
    for spec in s.laws:  # each fixed value as the law's gains class checks it (finite, > 0, an integer ...)
        cls = spec.gains_class
        if cls is None or spec.file is not None:
            continue
        mine = {k: v for k, v in s.fixed if k in {f.name for f in fields(cls)}}
        if not mine:
            continue
        template = default_gains(s.n).for_law(spec.name, s.n)
        kw = {f.name: getattr(template, f.name) for f in fields(template) if f.name != "source"}
        try:
            cls(**{**kw, **mine}, source=src)  # type: ignore[call-arg]
        except FJRInputError as exc:
            raise FJRInputError(src, "fixed." + exc.field.rsplit(".", 1)[-1], exc.reason) from None
    _check_scenarios(s)
    dims = [sum(len(b.lower) for b in s.tune if b.name in spec.gain_sizes) for spec in s.laws]
    pop, big = s.optimiser.popsize * min(dims), s.optimiser.popsize * max(dims)
    if pop < 5:
        raise FJRInputError(src, "optimiser.popsize", f"popsize {s.optimiser.popsize} x {min(dims)} tuned scalars "
                                                      f"= {pop} candidates per generation; DE needs at least 5")
    if s.budget < 2 * big:
        raise FJRInputError(src, "budget", f"must allow at least two DE generations of {big} candidates (popsize "
                                           f"{s.optimiser.popsize} x {max(dims)} tuned scalars): >= {2 * big}, "
                                           f"got {s.budget}")


def _check_scenarios(s: Study) -> None:
    src = s.source
    if not s.scenarios:
        raise FJRInputError(src, "scenario", "at least one [[scenario]] is required")
    names: set[str] = set()
    for i, sc in enumerate(s.scenarios, start=1):
        where = f"scenario[{i}]"
        if not isinstance(sc, Scenario):
            raise FJRInputError(src, where, f"must be a fjr_symbolic.sim.Scenario, got {type(sc).__name__}")
        if not sc.name.strip() or sc.name in names:
            raise FJRInputError(src, f"{where}.name", f"must be a non-empty, unique string, got {sc.name!r}")
        names.add(sc.name)
        if len(sc.qd) != s.n:
            raise FJRInputError(src, f"{where}.qd", f"needs {s.n} entries (one per joint), got {len(sc.qd)}")
        if sc.dt != s.dt or sc.duration != s.duration:
            raise FJRInputError(src, where, f"runs at dt = {sc.dt} s for {sc.duration} s; the study's simulation "
                                            f"is dt = {s.dt} s for {s.duration} s")
        if sc.case is Case.DISTURBANCE:
            if sc.disturbance is Disturbance.JOINT and sc.disturbance_torque == 0:
                raise FJRInputError(src, f"{where}.torque", "must be non-zero for a disturbance scenario")
            if sc.disturbance is Disturbance.COUPLE and sc.disturbance_torque == 0:
                raise FJRInputError(src, f"{where}.couple", "must be non-zero for a disturbance scenario")
            if sc.disturbance is Disturbance.FORCE and not any(sc.disturbance_force):
                raise FJRInputError(src, f"{where}.force", "must be non-zero for a disturbance scenario")
            if sc.disturbance_start > s.duration:
                raise FJRInputError(src, f"{where}.start", f"must be <= {s.duration:g}, got {sc.disturbance_start!r}")
            if sc.disturbance_duration <= 0:
                raise FJRInputError(src, f"{where}.length", f"must be > 0, got {sc.disturbance_duration!r}")
            if sc.disturbance_start + sc.disturbance_duration > s.duration:
                raise FJRInputError(src, f"{where}.length", f"the pulse ends after the run ({s.duration} s)")
