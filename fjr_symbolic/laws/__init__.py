"""The four control laws of the paper, the builder of their named Functions and their gain vector.

=========  ==========  ==========================================
law        equation    module
=========  ==========  ==========================================
PBC-LSE    (29)        :mod:`fjr_symbolic.laws.pbc_lse`
PBC        (28)        :mod:`fjr_symbolic.laws.pbc`
EGC        (52)        :mod:`fjr_symbolic.laws.egc`
PID        (53)        :mod:`fjr_symbolic.laws.pid`
=========  ==========  ==========================================

A law's gains as one vector (the ``gains`` input of the simulator's tick and of the
linearised loop, :mod:`fjr_symbolic.linear`) stack the law Function's gain inputs in the
order of :func:`gain_names`: the per-joint gains (n entries each), then the scalars, then --
for the laws that solve (11) for q_bar -- ``newton_tol`` [rad] and ``newton_max_iter`` [-].
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

import casadi as ca
import numpy as np

from fjr_symbolic.defaults import CONTROL_PERIOD, NEWTON_CAP, NEWTON_TOL
from fjr_symbolic.energy import newton_qbar
from fjr_symbolic.functions import named_function
from fjr_symbolic.gains import GAIN_CLASSES, LawGains, LawName, law_gain_names
from fjr_symbolic.laws import egc, pbc, pbc_lse, pid
from fjr_symbolic.laws.common import LawOutput, LawSignals, LawSpec, ProxyScheme, sat
from fjr_symbolic.model import FJRModel

LAWS: Mapping[LawName, LawSpec] = MappingProxyType({s.name: s for s in (pbc_lse.SPEC, pbc.SPEC, egc.SPEC, pid.SPEC)})
"""Every law by name."""

__all__ = ["LAWS", "LawName", "LawOutput", "LawSignals", "LawSpec", "ProxyScheme", "build_law_function",
           "gain_names", "gain_sizes", "gain_symbols", "gain_vector", "law_signals", "sat", "split_gains"]


def gain_symbols(law: LawName | str, n: int) -> dict[str, ca.SX]:
    """Fresh SX symbols for a law's gains: per-joint gains length n, scalars 1x1."""
    vector = GAIN_CLASSES[LawName(law)].VECTOR
    return {k: ca.SX.sym(k, n) if k in vector else ca.SX.sym(k) for k in law_gain_names(law)}


def gain_names(law: LawName | str) -> tuple[str, ...]:
    """Names of the law's gains in the ``gains`` vector (vectors of n first, then scalars, then Newton's)."""
    names = list(law_gain_names(law))
    if LAWS[LawName(law)].uses_qbar:
        names += ["newton_tol", "newton_max_iter"]
    return tuple(names)


def gain_sizes(law: LawName | str, n: int) -> dict[str, int]:
    """Length of each gain in the ``gains`` vector of an n-joint robot, in :func:`gain_names` order."""
    cls = GAIN_CLASSES[LawName(law)]
    return {k: (n if k in cls.VECTOR else 1) for k in gain_names(law)}


def gain_vector(law: LawName | str, gains: LawGains, n: int) -> np.ndarray:
    """Pack a law's gain dataclass (e.g. :class:`~fjr_symbolic.gains.PBCLSEGains`) as the ``gains`` vector."""
    law = LawName(law)
    if not isinstance(gains, GAIN_CLASSES[law]):
        raise TypeError(f"gains for {law.value} must be {GAIN_CLASSES[law].__name__}, got {type(gains).__name__}")
    gains.check_joints(n)
    return np.concatenate([np.atleast_1d(np.asarray(getattr(gains, k), dtype=float)) for k in gain_names(law)])


def split_gains(law: LawName | str, vector: ca.SX, n: int) -> dict[str, ca.SX]:
    """The entries of a symbolic ``gains`` vector by name (n x 1 slices, 1 x 1 scalars), :func:`gain_sizes` order."""
    out, offset = {}, 0
    for name, size in gain_sizes(law, n).items():
        out[name] = vector[offset:offset + size]
        offset += size
    if offset != vector.numel():
        raise ValueError(f"the gains vector of {LawName(law).value} for {n} joints has {offset} entries, "
                         f"got {vector.numel()}")
    return out


def law_signals(model: FJRModel, law: LawName | str) -> LawSignals:
    """Fresh symbols for every signal a law reads (``q_bar`` free, not yet solved)."""
    n = model.n
    return LawSignals(q=ca.SX.sym("q", n), theta=ca.SX.sym("theta", n), dq=ca.SX.sym("dq", n),
                      dtheta=ca.SX.sym("dtheta", n), z=ca.SX.sym("z", n), qbar=ca.SX.sym("qbar", n),
                      qd=ca.SX.sym("qd", n), dt=ca.SX.sym("dt"), gains=gain_symbols(law, n))


def build_law_function(model: FJRModel, law: LawName | str,
                       scheme: ProxyScheme = ProxyScheme.EXPLICIT,
                       newton_cap: int = NEWTON_CAP) -> ca.Function:
    """One control tick of a law as a named Function, Newton (11) included.

    Inputs: ``q, theta, dq, dtheta`` (measured), ``z`` (law state: e_p or the PID
    integral), ``qbar0`` (Newton warm start), ``qd``, ``dt``, the law's gains by name
    (see :mod:`fjr_symbolic.gains`), and for the proxy laws ``newton_tol``,
    ``newton_max_iter``.  Outputs: ``tau`` (unsaturated), ``z_dot``, ``qbar`` (the Newton
    iterate, or ``qbar0`` for laws without q_bar), ``converged`` (1 if Newton met the
    tolerance), ``H`` (link-side energy (30) for PBC-LSE, else 0).  Left-out inputs default
    to 0, except ``dt`` (1 ms), ``newton_tol`` (1e-3 rad) and ``newton_max_iter`` (the cap).

    Parameters
    ----------
    model : FJRModel
        The controller's model (numeric parameters).
    law : LawName or str
    scheme : ProxyScheme
        Proxy discretisation (ignored by EGC and PID).
    newton_cap : int
        Unrolled Newton iterations (the worst case); ``newton_max_iter`` may lower it.
    """
    spec = LAWS[LawName(law)]
    sig = law_signals(model, law)
    qbar0 = ca.SX.sym("qbar0", model.n)
    inputs = {"q": sig.q, "theta": sig.theta, "dq": sig.dq, "dtheta": sig.dtheta, "z": sig.z,
              "qbar0": qbar0, "qd": sig.qd, "dt": sig.dt, **sig.gains}
    if spec.uses_qbar:
        tol, max_iter = ca.SX.sym("newton_tol"), ca.SX.sym("newton_max_iter")
        inputs.update({"newton_tol": tol, "newton_max_iter": max_iter})
        qbar, converged, _ = newton_qbar(model, sig.theta, qbar0, tol, max_iter, newton_cap)
    else:
        qbar, converged = qbar0, ca.SX(1)
    # The law reads the Newton iterate in place of the free q_bar symbol.
    out = spec.expr(model, sig, scheme)
    tau, z_dot, H = (ca.substitute([e], [sig.qbar], [qbar])[0]
                     for e in (out.tau, out.z_dot, out.terms.get("H", ca.SX(0))))
    # An input left out of a call defaults to 0 in CasADi; for these a 0 would be wrong
    # (newton_max_iter = 0 would silently skip Newton), so they default to safe values.
    defaults = {"dt": CONTROL_PERIOD, "newton_tol": NEWTON_TOL, "newton_max_iter": float(newton_cap)}
    return named_function(f"fjr_{spec.name.value}", inputs,
                          {"tau": tau, "z_dot": z_dot, "qbar": qbar, "converged": converged, "H": H},
                          default_in=[defaults.get(name, 0.0) for name in inputs])
