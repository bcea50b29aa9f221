"""Single precision: the link deviation a float32 build causes, judged by the one precision criterion.

The criterion (:mod:`fjr_symbolic.conditions`): a float build is acceptable when the link
position its arithmetic moves, relative to the double build, stays below N = 1 link-encoder
count on every joint.  ``single_precision`` measures that deviation on the host the way PIL
measures it on the target: the reference step (from rest at q = theta = 0 to q_d, the run the
simulator and PIL start with) is run twice in the closed loop with the plant (1) integrated by
RK4 between the ticks, once with the firmware's tick (Newton (11) warm-started with the cap,
the law, ``e_p <- e_p + dt e_p'``, saturation) in double and once with the same tick replayed
instruction by instruction in float32 (:func:`float32_program`: one numpy float32 operation per
SX node, in the order the generated C executes them; inputs and state rounded to float32, as
the firmware holds them), with the sensors of the verdict (the exact state, or the robot
file's encoders: quantised positions, differenced and filtered velocities).  The largest
``|q_32 - q_64|`` per joint over the run, in link counts, must be below N.

Quantised sensors matter: where the encoders are coarse and the velocities raw differences,
a rounding difference of 1e-7 changes one reading by one count some ticks later, and the two
loops then dither differently by several counts; the float build then does not reproduce the
double one to one count on that arm, which is what PIL sees too.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import cast

import casadi as ca
import numpy as np

from fjr_symbolic.conditions import Precision, Sensors
from fjr_symbolic.functions import named_function
from fjr_symbolic.model import rk4_hold
from fjr_symbolic.verify.context import Context, Outcome, timed
from fjr_symbolic.verify.model_checks import NEWTON_CHECK_CAP
from fjr_symbolic.verify.report import ObligationResult

Done = Mapping[str, ObligationResult]
RK4_SUBSTEPS = 2
"""RK4 substeps of the plant per tick in the reference runs (both runs share the integrator) [-]."""

_F = np.float32
_BINARY = {
    ca.OP_ADD: "({a} + {b})", ca.OP_SUB: "({a} - {b})", ca.OP_MUL: "({a} * {b})", ca.OP_DIV: "({a} / {b})",
    ca.OP_POW: "np.power({a}, {b})", ca.OP_CONSTPOW: "np.power({a}, {b})", ca.OP_ATAN2: "np.arctan2({a}, {b})",
    ca.OP_COPYSIGN: "np.copysign({a}, {b})", ca.OP_FMIN: "np.fmin({a}, {b})", ca.OP_FMAX: "np.fmax({a}, {b})",
    ca.OP_LT: "F({a} < {b})", ca.OP_LE: "F({a} <= {b})", ca.OP_EQ: "F({a} == {b})", ca.OP_NE: "F({a} != {b})",
    ca.OP_AND: "F(({a} != 0) & ({b} != 0))", ca.OP_OR: "F(({a} != 0) | ({b} != 0))",
    ca.OP_IF_ELSE_ZERO: "F(np.where({a} != 0, {b}, ZERO))",
}
_UNARY = {
    ca.OP_ASSIGN: "{a}", ca.OP_NEG: "(-{a})", ca.OP_SQ: "({a} * {a})", ca.OP_TWICE: "(TWO * {a})",
    ca.OP_INV: "(ONE / {a})", ca.OP_SQRT: "np.sqrt({a})", ca.OP_SIN: "np.sin({a})", ca.OP_COS: "np.cos({a})",
    ca.OP_TAN: "np.tan({a})", ca.OP_EXP: "np.exp({a})", ca.OP_LOG: "np.log({a})", ca.OP_TANH: "np.tanh({a})",
    ca.OP_FABS: "np.abs({a})", ca.OP_SIGN: "np.sign({a})", ca.OP_NOT: "F({a} == 0)", ca.OP_ATAN: "np.arctan({a})",
    ca.OP_SINH: "np.sinh({a})", ca.OP_COSH: "np.cosh({a})",
}
"""numpy float32 text of each SX operation (operands are float32 scalars or arrays)."""


def float32_program(fn: ca.Function) -> Callable[[list[np.ndarray]], list[np.ndarray]]:
    """An SX Function as a Python function evaluating its instructions in float32, in order.

    The instruction list (``fn.instruction_*``) is translated once into straight-line Python
    source (one float32 numpy operation per SX node, constants rounded to float32) and
    compiled; ``program(inputs)`` takes one array per input (``(nnz_i,)`` or ``(nnz_i, N)``) and
    returns one float32 array per output.

    Raises
    ------
    NotImplementedError
        For an SX operation without a float32 translation.
    """
    lines, consts = [], {}
    for k in range(fn.n_instructions()):
        op, i, o = fn.instruction_id(k), fn.instruction_input(k), fn.instruction_output(k)
        if op == ca.OP_CONST:
            consts[f"c{k}"] = _F(fn.instruction_constant(k))
            lines.append(f"    w{o[0]} = c{k}")
        elif op == ca.OP_INPUT:
            lines.append(f"    w{o[0]} = ins[{i[0]}][{i[1]}]")
        elif op == ca.OP_OUTPUT:
            lines.append(f"    out[{o[0]}][{o[1]}] = w{i[0]}")
        elif op in _BINARY:
            lines.append(f"    w{o[0]} = " + _BINARY[op].format(a=f"w{i[0]}", b=f"w{i[1]}"))
        elif op in _UNARY:
            lines.append(f"    w{o[0]} = " + _UNARY[op].format(a=f"w{i[0]}"))
        else:
            raise NotImplementedError(f"SX operation {op} has no float32 replay")
    shapes = ", ".join(f"({fn.nnz_out(j)},) + tail" for j in range(fn.n_out()))
    source = "\n".join(["def program(ins):", "    ins = [np.asarray(x, dtype=F) for x in ins]",
                        "    tail = ins[0].shape[1:] if ins else ()",
                        f"    out = [np.zeros(s, dtype=F) for s in ({shapes},)]", *lines, "    return out"])
    namespace = {"np": np, "F": _F, "ZERO": _F(0), "ONE": _F(1), "TWO": _F(2), **consts}
    exec(compile(source, f"<float32 replay of {fn.name()}>", "exec"), namespace)
    program = cast(Callable[[list[np.ndarray]], list[np.ndarray]], namespace["program"])

    def run(inputs: list[np.ndarray]) -> list[np.ndarray]:
        with np.errstate(all="ignore"):
            return program(inputs)
    return run


def run_float32(fn: ca.Function, inputs: list[np.ndarray]) -> list[np.ndarray]:
    """Evaluate an SX Function in float32 (:func:`float32_program`); ``inputs[i]`` is (nnz_i, N)."""
    return float32_program(fn)(inputs)


def _plant_step(ctx: Context) -> ca.Function:
    """x(t + dt) from x(t) and the held torque: RK4 of plant (1) (the numeric model)."""
    m = ctx.numeric
    x, u = ca.SX.sym("x", 4 * m.n), ca.SX.sym("tau", m.n)

    def rhs(xx: ca.SX, uu: ca.SX) -> ca.SX:
        return ca.substitute(m.rhs(uu), m.state, xx)
    return named_function("verify_plant_step", {"x": x, "tau": u},
                          {"x_next": rk4_hold(rhs, x, ctx.options.dt / RK4_SUBSTEPS, RK4_SUBSTEPS, u)})


def reference_runs(ctx: Context, ticks: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The reference step in double and with the float32 tick: ``(q_64, q_32, |tau_32 - tau_64|)``, each (n, ticks).

    Raises
    ------
    NotImplementedError
        If the tick has an operation without a float32 replay.
    """
    m = ctx.numeric
    n, dt = m.n, ctx.options.dt
    fn = ctx.tick()
    f32 = float32_program(fn)
    out_of = [fn.name_out().index(k) for k in ("tau", "qbar", "z_dot")]
    step = _plant_step(ctx)
    theta = ca.SX.sym("theta", n)
    exact = ctx.newton(m, theta, theta, ca.SX(1e-13), ca.SX(NEWTON_CHECK_CAP), NEWTON_CHECK_CAP)[0]
    qbar_of = named_function("verify_qbar", {"theta": theta}, {"qbar": exact})
    lim = np.asarray(m.torque_limit, dtype=float)
    qd = ctx.qd
    encoders = ctx.sensors is Sensors.ENCODERS and m.sensors is not None
    if encoders:
        assert m.sensors is not None
        steps = m.encoder_steps()
        assert steps is not None
        res = np.concatenate(steps[::-1])          # link, then motor (the gear ratio included, as the simulator)
        a = dt / (float(m.sensors.velocity_filter) + dt)

    def run(single: bool) -> tuple[np.ndarray, np.ndarray]:
        x = np.zeros(4 * n)
        memory, velocity = np.zeros(2 * n), np.zeros(2 * n)
        qbar = np.array(qbar_of(np.zeros(n))).ravel()
        ep = np.zeros(n)
        if single:
            qbar, ep = qbar.astype(_F), ep.astype(_F)
        qs, taus = np.zeros((n, ticks)), np.zeros((n, ticks))
        for k in range(ticks):
            qs[:, k] = x[:n]
            if encoders:
                pos = res * np.floor(x[:2 * n] / res + 0.5)
                velocity = velocity + a * ((pos - memory) / dt - velocity)
                memory = pos
                meas = [pos[:n], pos[n:], velocity[:n], velocity[n:]]
            else:
                meas = [x[:n], x[n:2 * n], x[2 * n:3 * n], x[3 * n:]]
            if single:
                tau32, qbar, ep_dot = (f32([*meas, ep, qbar, qd])[i] for i in out_of)
                ep = (ep + _F(dt) * ep_dot).astype(_F)
                tau = tau32.astype(float)
            else:
                outs = fn(*meas, ep, qbar, qd)
                tau, qbar, ep_dot = (np.array(outs[i]).ravel() for i in out_of)
                ep = ep + dt * ep_dot
            tau = np.clip(tau, -lim, lim)
            taus[:, k] = tau
            x = np.array(step(x, tau)).ravel()
        return qs, taus

    q64, t64 = run(False)
    q32, t32 = run(True)
    return q64, q32, np.abs(t32 - t64)


@timed("single_precision", "discrete",
       "a float32 build moves the links by less than N = 1 link-encoder count from the double build on the "
       "reference step (the precision criterion)")
def single_precision(ctx: Context, done: Done):
    """The reference step with the float32 tick against double (module docstring), judged in link counts.

    Not applicable to a double build (``precision = "double"``, the default): its rounding is
    2e-16 relative and the criterion is met by a margin of many orders.
    """
    if ctx.options.precision is Precision.DOUBLE:
        return Outcome("n/a", float("nan"), False, "a double build: run with precision 'single' (fjr verify "
                                                   "--precision single) to check a float build")
    crit = ctx.criterion
    ticks = int(round(ctx.options.precision_duration / ctx.options.dt)) + 1
    try:
        q64, q32, dtau = reference_runs(ctx, ticks)
    except NotImplementedError as exc:
        return Outcome("sampled", float("inf"), False, f"no float32 replay: {exc}", samples=1,
                       figure="no float32 replay", fix="use --precision double")
    with np.errstate(invalid="ignore"):
        dev = np.where(np.isfinite(q32).all(axis=1) & np.isfinite(q64).all(axis=1),
                       np.abs(q32 - q64).max(axis=1), np.inf)
    counts = crit.in_counts(dev)
    ok = crit.accepts(dev)
    worst = float(np.max(counts))
    sensors = ("the robot's encoders (quantised, differenced, filtered)" if ctx.sensors is Sensors.ENCODERS
               else "the exact state")
    detail = (f"reference step from rest at q = 0 to q_d = {np.round(ctx.qd, 6).tolist()} rad, {ticks} ticks at "
              f"dt = {ctx.options.dt:g} s, {sensors}, plant (1) by RK4 ({RK4_SUBSTEPS} substeps); the tick "
              "(capped Newton (11), the law, e_p update) in double and replayed in float32: "
              + crit.describe(dev) + "; largest |tau_32 - tau_64| per joint along the runs "
              + ", ".join(f"{x:.3g}" for x in dtau.max(axis=1)) + f" Nm; criterion: {crit.statement()}")
    fix = "" if ok else ("use --precision double" + (" (or finer encoders / a velocity filter: the quantised "
                                                     "sensors amplify the rounding)" if ctx.sensors is
                                                     Sensors.ENCODERS else ""))
    return Outcome("sampled", worst, ok, detail, samples=ticks,
                   figure=f"float32 link deviation {worst:.3g} link counts (must be < {crit.n_counts:g})", fix=fix)
