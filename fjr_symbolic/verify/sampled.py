"""The sampled-data loop at the equilibrium (51): Schur stability under the exact zero-order hold.

The loop is the package's one linearisation (:mod:`fjr_symbolic.linear`), here with the law
under verification (``ctx.law``, which a negative test may replace), the numeric model (with
any ``model_variant``) as both controller and plant, and the gains of ``ctx.gains``: plant
(1) and law linearised with CasADi Jacobians at the loop's equilibrium (found by Newton from
(51); for a law that keeps (51) at rest it is (51)), q_bar(theta) through J_qbar (14), the
plant discretised exactly under the zero-order hold (``expm`` of the augmented matrix, not
the simulator's RK4), the proxy updated as the firmware does it, ``e_p <- e_p + dt e_p'``
with the law's own e_p' (explicit (25) or the implicit scheme).

Friction is linearised with its **viscous part only** (the slope of tau_f far outside the
Coulomb transition, :func:`fjr_symbolic.linear.viscous_matrices`): the Coulomb term's slope
F / w at rest is the smoothing of stiction, not a damper, and the margins below never count
on it.  With the robot's encoders (the verdict's sensors) the law reads the differenced,
low-pass-filtered velocities (unquantised); with the exact state, the state.  The result is a
local, small-signal statement about the linear loop at one set point (method ``local``); it
says nothing about large deviations or about the Coulomb and Stribeck terms themselves.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from fjr_symbolic.gains import LawName
from fjr_symbolic.laws import gain_vector
from fjr_symbolic.linear import (
    Linearisation,
    LinearLoop,
    build_loop,
    continuous_matrix,
    largest_stable_dt,
    linearise,
    spectral_radius,
)
from fjr_symbolic.verify.context import Context, Outcome, timed
from fjr_symbolic.verify.report import ObligationResult

Done = Mapping[str, ObligationResult]


def verified_loop(ctx: Context) -> LinearLoop:
    """The loop under verification: ``ctx.law`` on ``ctx.numeric`` (controller and plant), the
    options' proxy scheme, gains in PBC-LSE's layout (what :meth:`Context.signals` gives the law)."""
    return build_loop(ctx.numeric, ctx.numeric, ctx.law, ctx.options.scheme, layout=LawName.PBC_LSE)


def loop_at(ctx: Context, loop: LinearLoop, dt: float) -> Linearisation:
    """:func:`fjr_symbolic.linear.linearise` of the verified loop at ``ctx.qd`` and control period dt (one column)."""
    gains = gain_vector(LawName.PBC_LSE, ctx.gains, ctx.n)
    return linearise(loop, ctx.qd[None], gains[None], None, dt, np.asarray(ctx.numeric.torque_limit, float),
                     velocity_filter=ctx.velocity_filter)


@timed("sampled_data_stable", "discrete",
       "the loop linearised at (51), plant discretised exactly (ZOH at dt) with the firmware's proxy update, "
       "is Schur stable")
def sampled_data_stable(ctx: Context, done: Done):
    """Schur stability of the sampled-data loop at the set point (spectral radius < 1), and the largest dt.

    Linearised with the viscous friction only (see the module docstring); the equilibrium must
    be found and the torque limit must not bind there (checked).  The continuous-time loop's
    eigenvalues are reported alongside.
    """
    dt = ctx.options.dt
    qd = ctx.qd
    n = ctx.n
    loop = verified_loop(ctx)
    lin = loop_at(ctx, loop, dt)

    def radius(h: float) -> float:
        A = loop_at(ctx, loop, h).A[0]
        return float(spectral_radius(A)) if np.all(np.isfinite(A)) else math.inf

    found = bool(lin.converged[0] and np.all(np.isfinite(lin.A[0])))
    rho = float(spectral_radius(lin.A[0])) if found else math.inf
    re = float(np.linalg.eigvals(continuous_matrix(lin)[0]).real.max()) if found else math.nan
    dt_max = largest_stable_dt(radius) if found else 0.0
    limit = np.asarray(ctx.numeric.torque_limit, float)
    tau = lin.tau_eq[0]
    unsat = bool(np.all(np.abs(tau) < limit))
    offset = float(np.max(np.abs(lin.x_eq[0, :n] - qd)))
    states = "q, theta, q', theta'" + (", e_p" if loop.law_state else "")
    vf = ctx.velocity_filter
    reads = "the exact state" if vf is None else f"the encoders' differenced velocities (filter T_f = {vf:g} s)"
    notes = [(f"q_d = {np.round(qd, 6).tolist()} rad, dt = {dt:g} s, scheme {ctx.options.scheme.value}, "
              f"{lin.A.shape[1]} states ({states}{', sensor memory' if vf is not None else ''}), the law reads "
              f"{reads}"),
             (f"equilibrium found (|q - q_d| = {offset:.3g} rad)" if found
              else "no equilibrium with a finite linearisation found by Newton from (51)"),
             "friction linearised viscous only (link " + ", ".join(f"{b:.3g}" for b in lin.viscous[0, :n]) +
             "; motor " + ", ".join(f"{b:.3g}" for b in lin.viscous[0, n:]) + " Nm s/rad); Coulomb omitted "
             "(its slope F/w at rest smooths stiction and is not counted as damping)",
             f"spectral radius {rho:.9f} (must be < 1)",
             "largest dt with spectral radius < 1 on (0, dt]: " + (f"{dt_max:.6g} s" if math.isfinite(dt_max)
                                                                    else "above 1 s"),
             f"continuous-time loop: largest real part of the eigenvalues {re:.4g} 1/s",
             f"|tau| at the equilibrium {np.abs(tau).max():.4g} Nm, below the torque limit: {unsat}"]
    ok = found and rho < 1 and unsat
    fix = ""
    if not ok:
        fix = (f"lower dt below {dt_max:.3g} s or change the gains (more damping on the slow mode)" if found and unsat
               and math.isfinite(dt_max) else "change the gains or the set point (no unsaturated equilibrium)")
    return Outcome("local", max(0.0, rho - 1), ok, "; ".join(notes),
                   figure=f"spectral radius {rho:.9f} at dt = {dt:g} s (must be < 1)", fix=fix)
