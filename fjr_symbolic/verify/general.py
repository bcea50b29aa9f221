"""What ``fjr verify`` checks for any law: the equilibrium at q_d, the discrete-time loop, precision, the actuator.

PBC-LSE (29) and PBC (28) get their whole proof (section 5).  Every other law -- EGC (52),
PID (53), the practitioners' five, a user's law file -- gets the obligations that apply to
any controller of (1), run on the law's own expression (``VerifyOptions.law`` may replace
it, as for the negative tests):

* the plant's own obligations (:mod:`fjr_symbolic.verify.model_checks`: (4), (5), P1, P2, P4
  with A1, A2; the q_bar ones (9)-(14) for a law that reads q_bar);
* ``equilibrium_qd``: at seeded set points the closed loop's equilibrium, found by Newton from
  (51) (:func:`fjr_symbolic.linear.linearise`), is q = q_d, theta = theta_d, at rest;
* ``sampled_data_stable``: the loop linearised at q_d, plant discretised exactly (ZOH at dt),
  the law state updated as the firmware does, is Schur stable (local, viscous friction only);
* ``newton_cap`` for a law that reads q_bar (:mod:`fjr_symbolic.verify.discrete`);
* ``single_precision``: the precision criterion, as for the proxy laws: the reference step with the
  law's tick in double and replayed in float32, the link deviation in encoder counts
  (:mod:`fjr_symbolic.verify.precision`; ``n/a`` for a double build);
* ``actuator_bound`` (a finding, not required): |tau| over sampled states between the run's
  start and the equilibrium against ``torque_limit``;
* the law's stability condition where its source proves one
  (:mod:`fjr_symbolic.verify.practitioners`).

What cannot be checked for a law is listed in the report (:data:`NOT_CHECKED`): e.g. for a
user law, that there is no known Lyapunov function, so global stability is not claimed.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import casadi as ca
import numpy as np

from fjr_symbolic.energy import theta_d
from fjr_symbolic.functions import named_function
from fjr_symbolic.gains import LawGains, LawName, PBCLSEGains, paper_gains
from fjr_symbolic.laws import LawSpec, build_law_function, gain_vector, law_spec, param_sizes
from fjr_symbolic.linear import (
    Linearisation,
    LinearLoop,
    build_loop,
    continuous_matrix,
    largest_stable_dt,
    law_parameters,
    linearise,
    spectral_radius,
)
from fjr_symbolic.verify.context import Context, Outcome, timed
from fjr_symbolic.verify.discrete import newton_cap
from fjr_symbolic.verify.precision import single_precision
from fjr_symbolic.verify.report import ObligationResult

Done = Mapping[str, ObligationResult]

SET_POINTS = 16
"""Seeded set points of ``equilibrium_qd`` (the first is the options' q_d) [-]."""
EQUILIBRIUM_TOL = 1e-8
"""Largest |q - q_d|, |theta - theta_d| at a found equilibrium [rad]."""
ACTUATOR_SAMPLES = 200
"""States on the segment from the run's start to the equilibrium in ``actuator_bound`` [-]."""

NOT_CHECKED: Mapping[str, tuple[str, ...]] = MappingProxyType({
    LawName.EGC.value: ("no stability condition: the paper proves none for (52) (it assumes exact model "
                        "knowledge and the full state)",),
    LawName.PID.value: ("no stability condition: the paper proves none for (53)",),
    LawName.LQR.value: ("global stability: the LQR is designed on the linearisation at (q_d, theta_d), its guarantee "
                        "is the local one checked by sampled_data_stable",),
})
"""Per built-in law (beyond PBC-LSE and PBC): what verify cannot check for it."""
USER_NOT_CHECKED = (
    "global stability: a user law brings no Lyapunov function or condition; only the equilibrium, the linearised "
    "sampled loop (local), Newton, precision and the actuator are checked",
    "the law's own state update beyond the linearisation (a user state z has no contraction argument)",
)
"""What verify cannot check for any user law."""


@dataclass(frozen=True, eq=False)
class LawContext(Context):
    """A :class:`Context` for a law other than PBC-LSE and PBC: its spec and gains.

    ``gains`` (the inherited field) carries the paper's PBC-LSE gains with the law's Newton settings
    (``newton_tol``, ``newton_max_iter``), which is all the model and Newton obligations read.
    """

    spec: LawSpec | None = None
    """The law verified."""
    law_gains: LawGains | None = None
    """Its gains."""

    @property
    def law_spec(self) -> LawSpec:
        """The law verified (with its expression replaced by ``options.law`` when given)."""
        assert self.spec is not None
        return dataclasses.replace(self.spec, expr=self.options.law) if self.options.law else self.spec

    @property
    def law(self):  # noqa: D102 - the inherited docstring holds
        return self.law_spec.expr

    def gains_vector(self) -> np.ndarray:
        """The law's gains vector (:func:`fjr_symbolic.laws.gain_names` order)."""
        assert self.spec is not None and self.law_gains is not None
        return gain_vector(self.spec, self.law_gains, self.n)

    def loop(self) -> LinearLoop:
        """The loop verified: the law on the numeric model as controller and plant, the options' scheme."""
        return build_loop(self.numeric, self.numeric, self.law_spec, self.options.scheme)

    def linearised(self, qd: np.ndarray, dt: float, loop: LinearLoop | None = None) -> Linearisation:
        """:func:`fjr_symbolic.linear.linearise` of the verified loop at the set points ``qd`` (N, n)."""
        qd = np.atleast_2d(qd)
        gains = np.broadcast_to(self.gains_vector(), (qd.shape[0], self.gains_vector().size))
        return linearise(loop or self.loop(), qd, gains, None, dt, np.asarray(self.numeric.torque_limit, float))

    def tick(self) -> ca.Function:
        """The law's tick with its parameters bound (LQR's L designed at the options' q_d and dt):
        ``(q, theta, dq, dtheta, z, qbar0, qd) -> (tau, z_dot, qbar)``, Newton (11) inside with the cap
        (outputs named as :meth:`Context.tick`'s)."""
        spec = self.law_spec
        f = build_law_function(self.numeric, spec, self.options.scheme, self.newton_max_iter)
        params = law_parameters(spec, self.numeric, self.gains_vector(), self.qd, self.options.dt)
        sizes = param_sizes(spec, self.n)
        m = self.numeric
        sym = {k: ca.SX.sym(k, m.n) for k in ("q", "theta", "dq", "dtheta", "z", "qbar0", "qd")}
        values, offset = {}, 0
        for name, size in sizes.items():
            values[name] = ca.reshape(ca.DM(params[offset:offset + size]), *f.size_in(name))
            offset += size
        out = f.call({**sym, **values, "dt": self.options.dt})
        return named_function("verify_law_tick", sym, {"tau": out["tau"], "z_dot": out["z_dot"], "qbar": out["qbar"]})


def _set_points(ctx: LawContext) -> np.ndarray:
    rng = ctx.rng(51)
    return np.vstack([ctx.qd[None], rng.uniform(-1, 1, (SET_POINTS - 1, ctx.n))])


@timed("equilibrium_qd", "(51)", "at every sampled set point the closed loop rests at q = q_d, theta = theta_d "
                                 "= q_d + K^-1 g(q_d)")
def equilibrium_qd(ctx: LawContext, done: Done):
    """The law holds the arm where it is asked: the equilibrium found by Newton from (51) is (q_d, theta_d).

    Sampled: the options' q_d and 15 seeded set points in [-1, 1]^n rad; each must converge, be
    finite, and lie within 1e-8 rad of (q_d, theta_d) in q and theta (the law state z is free).
    """
    n = ctx.n
    qds = _set_points(ctx)
    lin = ctx.linearised(qds, ctx.options.dt)
    qs = ca.SX.sym("qd", n)
    thd = np.array(named_function("verify_thd", {"qd": qs}, {"theta_d": theta_d(ctx.numeric, qs)})
                   .map(len(qds))(qds.T)).T
    off_q = np.abs(lin.x_eq[:, :n] - qds).max(axis=1)
    off_t = np.abs(lin.x_eq[:, n:2 * n] - thd).max(axis=1)
    worst = float(np.where(lin.converged, np.maximum(off_q, off_t), np.inf).max())
    ok = bool(np.all(lin.converged) and worst <= EQUILIBRIUM_TOL)
    detail = (f"{len(qds)} set points (q_d = {np.round(ctx.qd, 6).tolist()} and {len(qds) - 1} seeded in [-1, 1]^n "
              f"rad): equilibrium found at {int(lin.converged.sum())}; largest |q - q_d|, |theta - theta_d| "
              f"{worst:.3g} rad (must be <= {EQUILIBRIUM_TOL:g})")
    return Outcome("sampled", worst, ok, detail, samples=len(qds))


@timed("sampled_data_stable", "discrete",
       "the loop linearised at (51), plant discretised exactly (ZOH at dt) with the law's state update, "
       "is Schur stable")
def sampled_data_stable(ctx: LawContext, done: Done):
    """Schur stability of the law's sampled-data loop at q_d (spectral radius < 1), and the largest dt.

    Local: one linearisation at one set point, viscous friction only, exact state (see
    :mod:`fjr_symbolic.verify.sampled`); the torque limit must not bind at the equilibrium.
    """
    dt = ctx.options.dt
    loop = ctx.loop()
    lin = ctx.linearised(ctx.qd[None], dt, loop)

    def radius(h: float) -> float:
        A = ctx.linearised(ctx.qd[None], h, loop).A[0]
        return float(spectral_radius(A)) if np.all(np.isfinite(A)) else math.inf

    found = bool(lin.converged[0] and np.all(np.isfinite(lin.A[0])))
    rho = float(spectral_radius(lin.A[0])) if found else math.inf
    re = float(np.linalg.eigvals(continuous_matrix(lin)[0]).real.max()) if found else math.nan
    dt_max = largest_stable_dt(radius) if found else 0.0
    unsat = bool(np.all(np.abs(lin.tau_eq[0]) < np.asarray(ctx.numeric.torque_limit, float)))
    states = "q, theta, q', theta'" + (", z" if loop.law_state else "")
    detail = "; ".join([
        f"{ctx.law_spec.name} at q_d = {np.round(ctx.qd, 6).tolist()} rad, dt = {dt:g} s, {lin.A.shape[1]} states "
        f"({states})", "equilibrium found" if found else "no equilibrium with a finite linearisation found",
        "friction linearised viscous only", f"spectral radius {rho:.9f} (must be < 1)",
        "largest dt with spectral radius < 1 on (0, dt]: " + (f"{dt_max:.6g} s" if math.isfinite(dt_max)
                                                               else "above 1 s"),
        f"continuous-time loop: largest real part {re:.4g} 1/s",
        f"|tau| at the equilibrium {np.abs(lin.tau_eq[0]).max():.4g} Nm, below the torque limit: {unsat}"])
    return "local", max(0.0, rho - 1), found and rho < 1 and unsat, detail


@timed("actuator_bound", "actuator", "|tau| stays within torque_limit on the states between the run's start "
                                     "(rest at q = theta = 0) and the equilibrium", required=False)
def actuator_bound(ctx: LawContext, done: Done):
    """Sampled, and a finding when it fails: the law's torque at states interpolated between the run's start
    (at rest, q = theta = 0, z = 0, the step of the paper's experiment) and (q_d, theta_d), against the
    robot's ``torque_limit``.  It is not a bound over the trajectory; when it fails the law saturates at
    the start, and any global result holds for an unlimited actuator only."""
    m, n = ctx.numeric, ctx.n
    fn = ctx.tick()
    qs = ca.SX.sym("qd", n)
    thd = np.array(named_function("verify_thd", {"qd": qs}, {"theta_d": theta_d(m, qs)})(ctx.qd)).ravel()
    s = np.linspace(0.0, 1.0, ACTUATOR_SAMPLES)
    q, th = np.outer(ctx.qd, s), np.outer(thd, s)
    zeros = np.zeros((n, ACTUATOR_SAMPLES))
    tau = np.array(fn.map(ACTUATOR_SAMPLES)(q, th, zeros, zeros, zeros, q, np.tile(ctx.qd[:, None],
                                                                                    (1, ACTUATOR_SAMPLES)))[0])
    limit = np.asarray(m.torque_limit, float)
    peak = np.abs(tau).max(axis=1)
    with np.errstate(invalid="ignore"):
        margin = float(np.min(limit - peak))
    ok = bool(np.all(np.isfinite(peak)) and margin >= 0)
    detail = (f"{ACTUATOR_SAMPLES} rest states on the segment from q = theta = 0 to (q_d, theta_d): peak |tau| per "
              "joint " + ", ".join(f"{p:.4g}" for p in peak) + " Nm against the limits " +
              ", ".join(f"{x:.4g}" for x in limit) + f" Nm (margin {margin:.4g} Nm)" +
              ("" if ok else "; the law saturates: the stability result holds for an unlimited actuator only"))
    return Outcome("sampled", max(0.0, -margin), ok, detail, samples=ACTUATOR_SAMPLES)


def carrier_gains(law_gains: LawGains, n: int) -> PBCLSEGains:
    """The :class:`Context`'s ``gains`` for a law other than PBC-LSE and PBC: the paper's PBC-LSE gains
    (never read by the model obligations) with the law's Newton settings."""
    base = paper_gains(n).pbc_lse
    assert base is not None
    kw = {k: getattr(law_gains, k) for k in ("newton_tol", "newton_max_iter") if hasattr(law_gains, k)}
    return dataclasses.replace(base, **kw, source=getattr(law_gains, "source", "<api>"))


def not_checked(spec: LawSpec) -> tuple[str, ...]:
    """What verify cannot check for ``spec`` (:data:`NOT_CHECKED`, :data:`USER_NOT_CHECKED`)."""
    return USER_NOT_CHECKED if spec.file is not None else NOT_CHECKED.get(spec.name, ())


def general_obligations(spec: LawSpec) -> tuple:
    """The law-level obligations of ``spec`` (after the model's), in order."""
    out = [equilibrium_qd, sampled_data_stable, *((newton_cap,) if spec.uses_qbar else ())]
    return (*out, single_precision, actuator_bound)


__all__ = ["NOT_CHECKED", "USER_NOT_CHECKED", "LawContext", "actuator_bound", "carrier_gains", "equilibrium_qd",
           "general_obligations", "law_spec", "not_checked", "sampled_data_stable", "single_precision"]
