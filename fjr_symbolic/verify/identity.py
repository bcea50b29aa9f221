"""The shared shape of an identity obligation: exact (SymPy) plus numeric (sampled) check."""

from __future__ import annotations

from collections.abc import Callable
from typing import cast

import casadi as ca
import numpy as np

from fjr_symbolic.laws.common import LawSignals
from fjr_symbolic.model import FJRModel
from fjr_symbolic.verify.cas import exact_zero
from fjr_symbolic.verify.context import RTOL, Context, evaluate

Builder = Callable[[Context, FJRModel, bool], tuple[ca.SX, ca.SX, object]]
"""``builder(ctx, model, exact) -> (residual, scale, extra)``: the residual must vanish.

``extra`` is the law signals (their gains are bound to values for the samples), ``None``,
or a dict with keys ``signals`` and ``atoms`` (subexpressions SymPy may treat as atoms)."""


def sample_symbols(symbols: list, rng: np.random.Generator, n_pts: int,
                   ranges: dict[str, float] | None = None) -> np.ndarray:
    """Uniform samples for scalar symbols: ``[-r, r]`` with ``r`` by name prefix (default pi)."""
    ranges = ranges or {}
    rows = []
    for s in symbols:
        base = s.name().rsplit("_", 1)[0]
        r = ranges.get(base, np.pi)
        rows.append(rng.uniform(-r, r, n_pts))
    return np.array(rows).reshape(len(symbols), n_pts)


def numeric_residual(ctx: Context, residual: ca.SX, scale: ca.SX, salt: int,
                     ranges: dict[str, float] | None = None,
                     extra: np.ndarray | None = None) -> tuple[float, float, int]:
    """Largest |residual|, largest |residual| / (1 + |scale|), and the number of points.

    ``extra`` are additional (boundary) points, rows in the order of ``symvar``.
    """
    syms = ca.symvar(ca.vertcat(ca.vec(ca.densify(residual)), ca.vec(ca.densify(scale))))
    n_pts = ctx.options.samples
    values = sample_symbols(syms, ctx.rng(salt), n_pts, ranges)
    if extra is not None:
        values = np.hstack([values, extra])
    out = evaluate({"r": residual, "s": scale}, syms, values)
    r = np.abs(out["r"])
    s = np.abs(out["s"]).max(axis=0, keepdims=True) if out["s"].size else 0.0
    if not np.all(np.isfinite(r)):
        return float("inf"), float("inf"), values.shape[1]
    return float(r.max(initial=0.0)), float((r / (1.0 + s)).max(initial=0.0)), values.shape[1]


def check_identity(ctx: Context, builder: Builder, salt: int, opaque_minmax: bool = False,
                   ranges: dict[str, float] | None = None) -> tuple[str, float, bool, str]:
    """Run an identity obligation: SymPy on the symbolic model, samples on the numeric one.

    Returns ``(method, max_residual, passed, detail)``: ``exact`` when SymPy reduced the
    residual to 0 (and the samples agree), ``numeric`` when only the samples are within
    ``RTOL (1 + scale)``.
    """
    exact_ok, bad = None, 0
    if ctx.options.exact:
        res_sym, _, extra = builder(ctx, ctx.symbolic, True)
        at = tuple(extra.get("atoms", ())) if isinstance(extra, dict) else ()
        exact_ok, bad = exact_zero(res_sym, opaque_minmax=opaque_minmax, positive=ctx.positive, atoms=at)
    res, scale, sig = builder(ctx, ctx.numeric, False)
    sig = sig.get("signals") if isinstance(sig, dict) else sig
    if sig is not None:
        signals = cast(LawSignals, sig)
        res, scale = ctx.bind_gains(res, signals), ctx.bind_gains(scale, signals)
    worst, rel, n_pts = numeric_residual(ctx, res, scale, salt, ranges)
    num_ok = rel <= RTOL
    where = f"{n_pts} seeded random points, tolerance |r| <= {RTOL:g} (1 + scale), worst relative {rel:.2g}"
    if exact_ok:
        if num_ok:
            return "exact", 0.0, True, f"SymPy reduced the residual to 0; {where}"
        return "exact", worst, False, f"SymPy says 0 but the samples disagree ({where}): report this"
    if exact_ok is False:
        if num_ok:
            return "numeric", worst, True, (f"SymPy did not reduce {bad} entries to 0 (inconclusive); {where}")
        return "exact", worst, False, f"residual is not 0: {bad} entries nonzero after simplification; {where}"
    return "numeric", worst, num_ok, where
