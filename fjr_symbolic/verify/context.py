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

import casadi as ca
import numpy as np

from fjr_symbolic import energy
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import GainSet, LawName, PBCLSEGains
from fjr_symbolic.laws import LawSignals, gain_symbols, sat
from fjr_symbolic.laws.common import LawExpr, ProxyScheme
from fjr_symbolic.laws.pbc_lse import pbc_lse
from fjr_symbolic.model import FJRModel
from fjr_symbolic.verify.report import Method, ObligationResult

DEFAULT_SAMPLES = 10_000
"""Random points per numeric check (issue 3: at least 10^4)."""
RTOL = 1e-9
"""Relative tolerance of a numeric identity: ``|residual| <= RTOL (1 + scale)``."""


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

    def __post_init__(self) -> None:
        if isinstance(self.samples, bool) or not isinstance(self.samples, int) or self.samples < 1:
            raise FJRInputError("<api>", "samples", f"must be a positive integer, got {self.samples!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise FJRInputError("<api>", "seed", f"must be an integer >= 0, got {self.seed!r}")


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
        return self.options.law or pbc_lse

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


def load_gainset(gains: GainSet | PBCLSEGains, n: int) -> PBCLSEGains:
    """The PBC-LSE gains of a :class:`GainSet` (or the gains themselves), checked for ``n`` joints."""
    if isinstance(gains, PBCLSEGains):
        gains.check_joints(n)
        return gains
    if isinstance(gains, GainSet):
        return gains.for_law(LawName.PBC_LSE, n)
    raise FJRInputError("<api>", "gains", f"must be a GainSet or PBCLSEGains, got {type(gains).__name__}")


def evaluate(exprs: Mapping[str, ca.SX], symbols: list, values: np.ndarray) -> dict[str, np.ndarray]:
    """Evaluate SX expressions (vec-ed) at the columns of ``values`` (one row per symbol)."""
    syms = ca.vertcat(*symbols) if symbols else ca.SX(0, 1)
    names = list(exprs)
    fn = ca.Function("verify_eval", [syms], [ca.vec(ca.densify(exprs[k])) for k in names])
    n_pts = values.shape[1]
    out = fn.map(n_pts)(values if symbols else np.zeros((0, n_pts)))
    out = out if isinstance(out, (list, tuple)) else [out]
    return {k: np.array(v) for k, v in zip(names, out)}


def timed(name: str, equation: str, statement: str) -> Callable:
    """Decorator: run a check ``f(ctx, done) -> (method, max_residual, passed, detail)``, time it."""
    def wrap(f: Callable) -> Callable:
        def run(ctx: Context, done: Mapping[str, ObligationResult]) -> ObligationResult:
            t0 = time.perf_counter()
            method, res, ok, detail = f(ctx, done)
            return ObligationResult(name=name, equation=equation, statement=statement, method=Method(method),
                                    max_residual=float(res), passed=bool(ok),
                                    seconds=time.perf_counter() - t0, detail=detail)
        run.obligation = name
        run.__doc__ = f.__doc__
        run.__name__ = f.__name__
        return run
    return wrap
