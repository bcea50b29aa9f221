"""What the obligations share: the options, the two models, the gains and the samplers.

Exact checks run on ``build_model(robot, symbolic=True)`` (masses, lengths, stiffnesses,
... as SX symbols) with the gains as symbols; numeric checks run on the numeric model with
the user's gains at seeded random points.  A deliberately broken variant (for negative
tests, or a user's edit) is injected through :class:`VerifyOptions`: a model transform
(``dataclasses.replace``), a law expression builder, or a replacement for one of the
foundation's functions.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields
from typing import Protocol, cast

import casadi as ca
import numpy as np

from fjr_symbolic import energy
from fjr_symbolic.conditions import LINK_COUNTS_PER_REV, Precision, PrecisionCriterion, Sensors
from fjr_symbolic.defaults import CONTROL_PERIOD, DTHETA_MAX
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.functions import named_function
from fjr_symbolic.gains import GainSet, LawName, PBCGains, PBCLSEGains, paper_gains
from fjr_symbolic.laws import LawSignals, LawSpec, gain_symbols, law_spec, sat
from fjr_symbolic.laws.common import LawExpr, ProxyScheme
from fjr_symbolic.laws.pbc import pbc
from fjr_symbolic.laws.pbc_lse import pbc_lse
from fjr_symbolic.model import FJRModel
from fjr_symbolic.verify.report import Method, ObligationResult

DEFAULT_SAMPLES = 10_000
"""Random points per numeric check (at least 10^4)."""
RTOL = 1e-9
"""Relative tolerance of a numeric identity: ``|residual| <= RTOL (1 + scale)``."""
PRECISION_DURATION = 2.0
"""Length of the reference step of ``single_precision`` (float32 against double in the closed loop) [s]."""
VERIFIED_LAWS = (LawName.PBC_LSE, LawName.PBC)
"""The laws whose whole proof (section 5 and its PBC counterpart) ``verify`` runs; every other law gets
the obligations of :mod:`fjr_symbolic.verify.general` (and its own stability condition where its
source proves one, :mod:`fjr_symbolic.verify.practitioners`)."""


@dataclass(frozen=True)
class VerifyOptions:
    """How to verify, and what to verify instead of the foundation's code (negative tests)."""

    samples: int = DEFAULT_SAMPLES
    """Seeded random points per numeric check [-]."""
    seed: int = 0
    """Seed of the random points [-]."""
    exact: bool = True
    """Run the SymPy checks (False: numeric and proof checks only, faster)."""
    law: LawExpr | None = None
    """Law expression builder to verify in place of PBC-LSE (29) (same signature)."""
    model_variant: Callable[[FJRModel], FJRModel] | None = None
    """Applied to both the symbolic and the numeric model, e.g. ``lambda m: replace(m, C=2 * m.C)``."""
    newton: Callable | None = None
    """Replacement of :func:`fjr_symbolic.energy.newton_qbar` (same signature)."""
    j_qbar: Callable[[FJRModel, ca.SX], ca.SX] | None = None
    """Replacement of :func:`fjr_symbolic.energy.J_qbar` (14)."""
    sat: Callable[[ca.SX], ca.SX] | None = None
    """Replacement of :func:`fjr_symbolic.laws.sat` (17) for (26)."""
    sgn: Callable[[ca.SX], ca.SX] | None = None
    """Selection of the set-valued sgn (16) the code uses (default ``casadi.sign``) for (41)."""
    theta_d: Callable[[FJRModel, ca.SX], ca.SX] | None = None
    """Replacement of :func:`fjr_symbolic.energy.theta_d` (51)."""
    law_name: LawName | LawSpec = LawName.PBC_LSE
    """The law verified: a built-in law (PBC-LSE (29) and PBC (28) get their whole proof) or a user law's spec."""
    scheme: ProxyScheme = ProxyScheme.EXPLICIT
    """The proxy discretisation the firmware runs (explicit (25) or the implicit scheme)."""
    dt: float = CONTROL_PERIOD
    """Control period of the discrete-time obligations [s]."""
    newton_max_iter: int | None = None
    """Newton (11) iteration cap of the discrete-time obligations [-] (None: the gains file's)."""
    dtheta_max: float = DTHETA_MAX
    """Largest motor speed ``|theta'|_max`` the Newton cap must cover [rad/s]."""
    qd: tuple[float, ...] | None = None
    """Set point of the step for A3 (44) [rad] (None: the paper's 0.6, 0.5, then -0.1 rad per joint)."""
    precision: Precision = Precision.DOUBLE
    """Floating-point type of the build the verdict is for: ``single_precision`` runs for ``single`` only."""
    sensors: Sensors | None = None
    """What the controller reads: ``None`` the robot file's ``[sensors]`` (exact state without them),
    ``Sensors.EXACT`` the exact state; used by ``sampled_data_stable`` and ``single_precision``."""
    precision_duration: float = PRECISION_DURATION
    """Length of the reference step of ``single_precision`` [s]."""

    def __post_init__(self) -> None:
        if isinstance(self.samples, bool) or not isinstance(self.samples, int) or self.samples < 1:
            raise FJRInputError("<api>", "samples", f"must be a positive integer, got {self.samples!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise FJRInputError("<api>", "seed", f"must be an integer >= 0, got {self.seed!r}")
        try:
            spec = law_spec(self.law_name)
        except FJRInputError as exc:
            raise FJRInputError("<api>", "law_name", exc.reason) from None
        object.__setattr__(self, "law_name", spec if spec.file is not None else LawName(spec.name))
        if not isinstance(self.scheme, ProxyScheme):
            raise FJRInputError("<api>", "scheme", f"must be a ProxyScheme, got {self.scheme!r}")
        try:
            object.__setattr__(self, "precision", Precision(self.precision))
        except ValueError:
            raise FJRInputError("<api>", "precision", f"must be 'double' or 'single', got {self.precision!r}") from None
        if self.sensors is not None:
            try:
                object.__setattr__(self, "sensors", Sensors(self.sensors))
            except ValueError:
                raise FJRInputError("<api>", "sensors",
                                    f"must be 'exact' or 'encoders', got {self.sensors!r}") from None
        for name in ("dt", "dtheta_max", "precision_duration"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or v <= 0:
                raise FJRInputError("<api>", name, f"must be a finite number > 0, got {v!r}")
        cap = self.newton_max_iter
        if cap is not None and (isinstance(cap, bool) or not isinstance(cap, int) or cap < 1):
            raise FJRInputError("<api>", "newton_max_iter", f"must be an integer >= 1, got {cap!r}")
        if self.qd is not None and not all(np.isfinite(np.asarray(self.qd, dtype=float))):
            raise FJRInputError("<api>", "qd", f"must be finite numbers, got {self.qd!r}")


@dataclass(frozen=True, eq=False)
class AbstractJqbarModel(FJRModel):
    """A model whose ``J_qbar = J_t^{-1} J_c`` (14) is a matrix of free symbols ``Jq``.

    ``J_t`` is the identity and ``J_c`` is ``Jq``, so any law that builds J_qbar from
    ``model.J_t`` and ``model.J_c`` sees exactly ``Jq``: an identity that holds for every
    J_qbar with ``q_bar' = J_qbar theta'`` is then checked without inverting J_t.
    """

    Jq: ca.SX = field(default_factory=lambda: ca.SX(0, 0))
    """n x n symbols standing for J_qbar [-]."""

    def J_t(self, q: ca.SX) -> ca.SX:  # noqa: D102
        return ca.SX.eye(self.n)

    @property
    def J_c(self) -> ca.SX:  # noqa: D102
        return self.Jq


def abstract_jqbar(model: FJRModel) -> AbstractJqbarModel:
    """``model`` with J_qbar replaced by free symbols (see :class:`AbstractJqbarModel`)."""
    kw = {f.name: getattr(model, f.name) for f in fields(FJRModel)}
    return AbstractJqbarModel(**kw, Jq=ca.SX.sym("Jq", model.n, model.n))


@dataclass(frozen=True, eq=False)
class Context:
    """Everything an obligation reads."""

    name: str
    """Robot name."""
    numeric: FJRModel
    """Model with numeric parameters."""
    symbolic: FJRModel
    """Model with symbolic parameters (the numeric one if none can be made)."""
    gains: PBCLSEGains
    """The PBC-LSE gains under verification."""
    options: VerifyOptions
    """Options and overrides."""

    @property
    def n(self) -> int:
        """Joints."""
        return self.numeric.n

    @property
    def law(self) -> LawExpr:
        """The law expression builder under verification."""
        return self.options.law or (pbc if self.options.law_name is LawName.PBC else pbc_lse)

    @property
    def law_name(self) -> LawName | LawSpec:
        """Which law's proof is checked."""
        return self.options.law_name

    @property
    def newton_max_iter(self) -> int:
        """The Newton cap of the discrete-time obligations (option, else the gains file's)."""
        return self.options.newton_max_iter or int(self.gains.newton_max_iter)

    @property
    def qd(self) -> np.ndarray:
        """The set point of the step for A3 (44) [rad]."""
        if self.options.qd is not None:
            qd = np.asarray(self.options.qd, dtype=float).ravel()
            if qd.size != self.n:
                raise FJRInputError("<api>", "qd", f"needs {self.n} values, got {qd.size}")
            return qd
        return np.round(0.6 - 0.1 * np.arange(self.n), 10)

    @property
    def criterion(self) -> PrecisionCriterion:
        """The precision criterion (:mod:`fjr_symbolic.conditions`): the robot's link encoders, else 65536 PPR."""
        sensors = self.numeric.sensors
        counts = sensors.link_counts_per_rev if sensors else (LINK_COUNTS_PER_REV,) * self.n
        return PrecisionCriterion(tuple(float(c) for c in counts), sensors is not None)

    @property
    def sensors(self) -> Sensors:
        """The sensors the verdict is for (the option, else the robot's: encoders iff it has ``[sensors]``)."""
        if self.options.sensors is not None:
            if self.options.sensors is Sensors.ENCODERS and self.numeric.sensors is None:
                raise FJRInputError("<api>", "sensors", "the robot has no [sensors] table: only 'exact' applies")
            return self.options.sensors
        return Sensors.EXACT if self.numeric.sensors is None else Sensors.ENCODERS

    @property
    def velocity_filter(self) -> float | None:
        """The encoders' velocity filter T_f [s] for the linearised loop, ``None`` with the exact state."""
        sensors = self.numeric.sensors
        return None if self.sensors is Sensors.EXACT or sensors is None else float(sensors.velocity_filter)

    @property
    def newton(self) -> Callable:
        """The Newton iteration (11) under verification."""
        return self.options.newton or energy.newton_qbar

    @property
    def j_qbar(self) -> Callable:
        """J_qbar (14) under verification."""
        return self.options.j_qbar or energy.J_qbar

    @property
    def sat(self) -> Callable:
        """sat (17) under verification."""
        return self.options.sat or sat

    @property
    def sgn(self) -> Callable:
        """The sgn selection under verification."""
        return self.options.sgn or ca.sign

    @property
    def theta_d(self) -> Callable:
        """theta_d (51) under verification."""
        return self.options.theta_d or energy.theta_d

    @property
    def positive(self) -> tuple[str, ...]:
        """Base names of symbols that are positive (gains, masses, stiffnesses)."""
        gains = (*PBCLSEGains.VECTOR, "KH")
        params = ("link_mass", "link_length", "link_inertia", "stiffness", "motor_inertia")
        return gains + params

    def rng(self, salt: int) -> np.random.Generator:
        """A generator seeded by the options' seed and a per-obligation salt."""
        return np.random.default_rng([self.options.seed, salt])

    def gain_values(self) -> dict[str, np.ndarray]:
        """Gain name -> value array (scalars shape (1,))."""
        return self.gains.arrays()

    def signals(self, model: FJRModel) -> LawSignals:
        """Law signals reading the plant's own state symbols, q_bar free, gains as symbols."""
        n = model.n
        return LawSignals(q=model.q, theta=model.theta, dq=model.dq, dtheta=model.dtheta,
                          z=ca.SX.sym("ep", n), qbar=ca.SX.sym("qbar", n), qd=ca.SX.sym("qd", n),
                          dt=ca.SX.sym("dt"), gains=gain_symbols(LawName.PBC_LSE, n))

    def law_output(self, model: FJRModel, s: LawSignals):
        """The law (explicit proxy (25)) at signals ``s``."""
        return self.law(model, s, ProxyScheme.EXPLICIT)

    def bind_gains(self, expr: ca.SX, s: LawSignals) -> ca.SX:
        """``expr`` with the gain symbols of ``s`` replaced by the gain values."""
        vals = self.gain_values()
        old = [s.gains[k] for k in s.gains]
        new = [ca.SX(vals[k].reshape(-1, 1)) for k in s.gains]
        return ca.substitute([expr], old, new)[0]

    def tick(self) -> ca.Function:
        """One firmware tick of the verified law, ``(q, theta, dq, dtheta, z, qbar0, qd) -> (tau, qbar, z_dot)``:
        Newton (11) from ``qbar0`` with the cap, then the law's tau and e_p' at the options' dt and scheme, the
        gains bound (:class:`~fjr_symbolic.verify.general.LawContext` gives any other law's)."""
        m = self.numeric
        s0 = self.signals(m)
        qbar0 = ca.SX.sym("qbar0", m.n)
        cap = self.newton_max_iter
        qbar = self.newton(m, m.theta, qbar0, ca.SX(self.gains.newton_tol), ca.SX(cap), cap)[0]
        s = LawSignals(q=m.q, theta=m.theta, dq=m.dq, dtheta=m.dtheta, z=s0.z, qbar=qbar, qd=s0.qd,
                       dt=ca.SX(self.options.dt), gains=s0.gains)
        out = self.law(m, s, self.options.scheme)
        tau, z_dot = (self.bind_gains(e, s0) for e in (out.tau, out.z_dot))
        return named_function("verify_tick", {"q": m.q, "theta": m.theta, "dq": m.dq, "dtheta": m.dtheta,
                                              "z": s0.z, "qbar0": qbar0, "qd": s0.qd},
                              {"tau": tau, "qbar": qbar, "z_dot": z_dot})


def entry_name(base: str, i: int, n: int) -> str:
    """The name CasADi gives entry ``i`` of ``SX.sym(base, n)``: ``base_i``, or ``base`` when n == 1."""
    return base if n == 1 else f"{base}_{i}"


def load_gainset(gains: GainSet | PBCLSEGains | PBCGains, n: int,
                 law: LawName = LawName.PBC_LSE) -> PBCLSEGains:
    """The gains under verification, checked for ``n`` joints, as :class:`PBCLSEGains`.

    For PBC (28) the proxy gains (Kp, Kd, S, Gamma, Km) and the Newton settings are PBC's;
    K_H and rho, which only the V of (35) reads (PBC has no energy terms), come from the
    file's ``[pbc_lse]`` table (the paper's when absent), so that the (35)-based chain can be
    run with the PBC law in place of (29).
    """
    if law is LawName.PBC_LSE:
        if isinstance(gains, PBCLSEGains):
            gains.check_joints(n)
            return gains
        if isinstance(gains, GainSet):
            g = gains.for_law(LawName.PBC_LSE, n)
            assert isinstance(g, PBCLSEGains)  # GainSet.pbc_lse is typed so
            return g
        raise FJRInputError("<api>", "gains", f"must be a GainSet or PBCLSEGains, got {type(gains).__name__}")
    default_lse = paper_gains(n).pbc_lse
    assert default_lse is not None  # the shipped gains file has every law
    if isinstance(gains, PBCGains):
        p, lse = gains, default_lse
    elif isinstance(gains, GainSet):
        pg = gains.for_law(LawName.PBC, n)
        assert isinstance(pg, PBCGains)
        p, lse = pg, (gains.pbc_lse if gains.pbc_lse is not None else default_lse)
    else:
        raise FJRInputError("<api>", "gains", f"must be a GainSet or PBCGains, got {type(gains).__name__}")
    p.check_joints(n)
    lse.check_joints(n)
    return PBCLSEGains(Kp=p.Kp, Kd=p.Kd, S=p.S, Gamma=p.Gamma, Km=p.Km, rho=lse.rho, KH=lse.KH,
                       newton_tol=p.newton_tol, newton_max_iter=p.newton_max_iter, source=p.source)


def evaluate(exprs: Mapping[str, ca.SX], symbols: list, values: np.ndarray) -> dict[str, np.ndarray]:
    """Evaluate SX expressions (vec-ed) at the columns of ``values`` (one row per symbol)."""
    syms = ca.vertcat(*symbols) if symbols else ca.SX(0, 1)
    names = list(exprs)
    fn = ca.Function("verify_eval", [syms], [ca.vec(ca.densify(exprs[k])) for k in names])
    n_pts = values.shape[1]
    out = fn.map(n_pts)(values if symbols else np.zeros((0, n_pts)))
    out = out if isinstance(out, (list, tuple)) else [out]
    return {k: np.array(v) for k, v in zip(names, out)}


@dataclass(frozen=True)
class Outcome:
    """What a check returns (a check may also return the tuple ``(method, residual, passed, detail
    [, by_construction])``; a ``"sampled"`` tuple then counts ``ctx.options.samples`` points)."""

    method: str
    """A :class:`~fjr_symbolic.verify.report.Method` value."""
    residual: float
    """Largest residual or violation [units of the claim]."""
    passed: bool
    """Whether it holds."""
    detail: str
    """How it was checked and, on failure, why."""
    samples: int = 0
    """Points or ticks of a sampled check [-]."""
    figure: str = ""
    """The headline figure."""
    fix: str = ""
    """What to change when it fails."""
    by_construction: bool = False
    """See :attr:`~fjr_symbolic.verify.report.ObligationResult.by_construction`."""


class Check(Protocol):
    """An obligation check made by :func:`timed`: ``check(ctx, done) -> ObligationResult``, with its name."""

    obligation: str
    """The obligation's name."""
    equation: str
    """Its equation."""
    statement: str
    """What it claims."""
    __name__: str

    def __call__(self, ctx: Context, done: Mapping[str, ObligationResult]) -> ObligationResult: ...


def timed(name: str, equation: str, statement: str, required: bool = True) -> Callable[[Callable], Check]:
    """Decorator: run a check ``f(ctx, done) -> Outcome`` (or the tuple form), time it.

    ``required=False`` marks a reported assumption (see :attr:`ObligationResult.required`)."""
    def wrap(f: Callable) -> Check:
        def run(ctx: Context, done: Mapping[str, ObligationResult]) -> ObligationResult:
            t0 = time.perf_counter()
            out = f(ctx, done)
            if not isinstance(out, Outcome):
                method, res, ok, detail = out[:4]
                method = "sampled" if method == "numeric" else method
                out = Outcome(method, res, ok, detail, ctx.options.samples if method == "sampled" else 0,
                              by_construction=len(out) > 4 and bool(out[4]))
            method = Method(out.method)
            na = method is Method.NOT_APPLICABLE
            return ObligationResult(name=name, equation=equation, statement=statement, method=method,
                                    max_residual=float(out.residual), passed=bool(out.passed) and not na,
                                    seconds=time.perf_counter() - t0, detail=out.detail,
                                    required=required and not na, by_construction=out.by_construction,
                                    samples=out.samples if method is Method.SAMPLED else 0,
                                    figure=out.figure, fix=out.fix)
        run.obligation = name  # type: ignore[attr-defined]
        run.equation = equation  # type: ignore[attr-defined]
        run.statement = statement  # type: ignore[attr-defined]
        run.__doc__ = f.__doc__
        run.__name__ = f.__name__
        return cast(Check, run)
    return wrap
