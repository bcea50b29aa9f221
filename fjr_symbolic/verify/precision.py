"""Single precision: the law's torque error in float32 near the equilibrium, against the torque that moves the arm.

The tick (Newton (11) warm-started, then the law) is one SX Function; its algorithm (one
instruction per SX node, the order the generated C executes) is replayed in numpy float32
over 10^5 states (at the default samples) near equilibria (51), and compared with the same Function in double.  The
largest difference is reported as the measured bound; the torque quantum is the constant
motor-torque error that moves a link by one link-encoder count in the linearised loop
(:func:`fjr_symbolic.linear.static_torque_gain`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import casadi as ca
import numpy as np

from fjr_symbolic.energy import theta_d
from fjr_symbolic.functions import named_function
from fjr_symbolic.laws import LawSignals
from fjr_symbolic.linear import static_torque_gain
from fjr_symbolic.verify.context import Context, timed
from fjr_symbolic.verify.model_checks import NEWTON_CHECK_CAP
from fjr_symbolic.verify.report import ObligationResult
from fjr_symbolic.verify.sampled import loop_at, verified_loop

Done = Mapping[str, ObligationResult]
PRECISION_FACTOR = 10
"""States of the float32 measurement per numeric sample: 10^5 at the default 10^4."""

_F = np.float32
_BINARY: dict[int, Callable[[np.ndarray, np.ndarray], np.ndarray]] = {
    ca.OP_ADD: np.add, ca.OP_SUB: np.subtract, ca.OP_MUL: np.multiply, ca.OP_DIV: np.divide,
    ca.OP_POW: np.power, ca.OP_CONSTPOW: np.power, ca.OP_ATAN2: np.arctan2, ca.OP_COPYSIGN: np.copysign,
    ca.OP_FMIN: np.fmin, ca.OP_FMAX: np.fmax,
    ca.OP_LT: lambda a, b: (a < b).astype(_F), ca.OP_LE: lambda a, b: (a <= b).astype(_F),
    ca.OP_EQ: lambda a, b: (a == b).astype(_F), ca.OP_NE: lambda a, b: (a != b).astype(_F),
    ca.OP_AND: lambda a, b: ((a != 0) & (b != 0)).astype(_F), ca.OP_OR: lambda a, b: ((a != 0) | (b != 0)).astype(_F),
    ca.OP_IF_ELSE_ZERO: lambda c, x: np.where(c != 0, x, _F(0)).astype(_F),
}
_UNARY: dict[int, Callable[[np.ndarray], np.ndarray]] = {
    ca.OP_ASSIGN: lambda a: a, ca.OP_NEG: np.negative, ca.OP_SQ: np.square, ca.OP_TWICE: lambda a: _F(2) * a,
    ca.OP_INV: lambda a: _F(1) / a, ca.OP_SQRT: np.sqrt, ca.OP_SIN: np.sin, ca.OP_COS: np.cos, ca.OP_TAN: np.tan,
    ca.OP_EXP: np.exp, ca.OP_LOG: np.log, ca.OP_TANH: np.tanh, ca.OP_FABS: np.abs, ca.OP_SIGN: np.sign,
    ca.OP_NOT: lambda a: (a == 0).astype(_F), ca.OP_ATAN: np.arctan, ca.OP_SINH: np.sinh, ca.OP_COSH: np.cosh,
}


def run_float32(fn: ca.Function, inputs: list[np.ndarray]) -> list[np.ndarray]:
    """Evaluate an SX Function in float32 by replaying its instructions; ``inputs[i]`` is (nnz_i, N)."""
    n_pts = inputs[0].shape[1]
    ins = [np.asarray(x, dtype=_F) for x in inputs]
    outs = [np.zeros((fn.nnz_out(i), n_pts), dtype=_F) for i in range(fn.n_out())]
    work: dict[int, np.ndarray] = {}
    with np.errstate(all="ignore"):
        for k in range(fn.n_instructions()):
            op = fn.instruction_id(k)
            i = fn.instruction_input(k)
            o = fn.instruction_output(k)
            if op == ca.OP_CONST:
                work[o[0]] = np.full(n_pts, _F(fn.instruction_constant(k)))
            elif op == ca.OP_INPUT:
                work[o[0]] = ins[i[0]][i[1]]
            elif op == ca.OP_OUTPUT:
                outs[o[0]][o[1]] = work[i[0]]
            elif op in _BINARY:
                work[o[0]] = _BINARY[op](work[i[0]], work[i[1]]).astype(_F)
            elif op in _UNARY:
                work[o[0]] = _UNARY[op](work[i[0]]).astype(_F)
            else:
                raise NotImplementedError(f"SX operation {op} has no float32 replay")
    return outs


def tick_function(ctx: Context) -> ca.Function:
    """One firmware tick as a Function: Newton (11) from ``qbar0`` with the cap, then the law's tau."""
    m = ctx.numeric
    n = m.n
    s0 = ctx.signals(m)
    qbar0 = ca.SX.sym("qbar0", n)
    cap = ctx.newton_max_iter
    qbar = ctx.newton(m, m.theta, qbar0, ca.SX(ctx.gains.newton_tol), ca.SX(cap), cap)[0]
    s = LawSignals(q=m.q, theta=m.theta, dq=m.dq, dtheta=m.dtheta, z=s0.z, qbar=qbar, qd=s0.qd,
                   dt=ca.SX(ctx.options.dt), gains=s0.gains)
    tau = ctx.bind_gains(ctx.law(m, s, ctx.options.scheme).tau, s0)
    return named_function("verify_tick", {"q": m.q, "theta": m.theta, "dq": m.dq, "dtheta": m.dtheta, "ep": s0.z,
                                          "qbar0": qbar0, "qd": s0.qd}, {"tau": tau})


@timed("single_precision", "discrete",
       "in float32 the tick's torque error near the equilibrium is below the torque quantum that moves the arm")
def single_precision(ctx: Context, done: Done):
    """Measured float32 torque error over 10 x samples states near equilibria, against the torque quantum.

    States: q_d uniform in [-1, 1]^n rad, q = q_d + U(-0.05, 0.05), theta = theta_d(q_d) + U(-0.05,
    0.05), velocities U(-0.5, 0.5) rad/s, e_p U(-0.01, 0.01) rad, Newton warm-started at the exact
    q_bar.  The quantum for joint j is ``min_i res_i / |G_ij|`` with G the static link offset per
    motor-torque error of the linearised loop at the reference set point and res the link
    encoder count.
    """
    m = ctx.numeric
    n = m.n
    fn = tick_function(ctx)
    rng = ctx.rng(32)
    N = PRECISION_FACTOR * ctx.options.samples
    qd = rng.uniform(-1, 1, (n, N))
    qd_sym = ca.SX.sym("qd", n)
    thd = np.array(named_function("verify_thd", {"qd": qd_sym}, {"theta_d": theta_d(m, qd_sym)}).map(N)(qd))
    q = qd + rng.uniform(-0.05, 0.05, (n, N))
    th = thd + rng.uniform(-0.05, 0.05, (n, N))
    dq, dth = rng.uniform(-0.5, 0.5, (n, N)), rng.uniform(-0.5, 0.5, (n, N))
    ep = rng.uniform(-0.01, 0.01, (n, N))
    theta = ca.SX.sym("theta", n)
    exact = ctx.newton(m, theta, theta, ca.SX(1e-13), ca.SX(NEWTON_CHECK_CAP), NEWTON_CHECK_CAP)[0]
    qbar = np.array(named_function("verify_qbar", {"theta": theta}, {"qbar": exact}).map(N)(th))
    args = [q, th, dq, dth, ep, qbar, qd]
    ref = np.array(fn.map(N)(*args))
    try:
        single = run_float32(fn, args)[0].astype(float)
    except NotImplementedError as exc:
        return "numeric", np.inf, False, f"no float32 replay: {exc}"
    err = np.abs(single - ref).max(axis=1)
    finite = bool(np.all(np.isfinite(err)))
    G = static_torque_gain(loop_at(ctx, verified_loop(ctx), ctx.options.dt))[0]
    res = ctx.link_resolution
    with np.errstate(divide="ignore", invalid="ignore"):
        quantum = (res[:, None] / np.abs(G)).min(axis=0)      # 0 where no static offset bounds the error
        ratio = float(np.where(quantum > 0, err / quantum, np.inf).max()) if finite else np.inf
    ok = finite and ratio < 1
    detail = (f"{N} states near equilibria, float32 replay of the tick's {fn.n_instructions()} instructions vs "
              f"double: max |tau_32 - tau_64| per joint " + ", ".join(f"{e:.3g}" for e in err) + " Nm; torque "
              "quantum (one link count, static loop gain at q_d = " + f"{np.round(ctx.qd, 6).tolist()}) "
              + ", ".join(f"{x:.3g}" for x in quantum) + f" Nm; worst error/quantum {ratio:.3g} (must be < 1)")
    return "numeric", float(err.max()) if finite else np.inf, ok, detail
