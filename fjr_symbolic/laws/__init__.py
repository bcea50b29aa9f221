"""The four control laws of the paper and the builder of their named Functions.

=========  ==========  ==========================================
law        equation    module
=========  ==========  ==========================================
PBC-LSE    (29)        :mod:`fjr_symbolic.laws.pbc_lse`
PBC        (28)        :mod:`fjr_symbolic.laws.pbc`
EGC        (52)        :mod:`fjr_symbolic.laws.egc`
PID        (53)        :mod:`fjr_symbolic.laws.pid`
=========  ==========  ==========================================
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

import casadi as ca

from fjr_symbolic.defaults import CONTROL_PERIOD, NEWTON_CAP, NEWTON_TOL
from fjr_symbolic.energy import newton_qbar
from fjr_symbolic.functions import named_function
from fjr_symbolic.gains import GAIN_CLASSES, LawName, law_gain_names
from fjr_symbolic.laws import egc, pbc, pbc_lse, pid
from fjr_symbolic.laws.common import LawOutput, LawSignals, LawSpec, ProxyScheme, sat
from fjr_symbolic.model import FJRModel

LAWS: Mapping[LawName, LawSpec] = MappingProxyType({s.name: s for s in (pbc_lse.SPEC, pbc.SPEC, egc.SPEC, pid.SPEC)})
"""Every law by name."""

__all__ = ["LAWS", "LawName", "LawOutput", "LawSignals", "LawSpec", "ProxyScheme", "build_law_function",
           "gain_symbols", "law_signals", "sat"]


def gain_symbols(law: LawName | str, n: int) -> dict[str, ca.SX]:
    """Fresh SX symbols for a law's gains: per-joint gains length n, scalars 1x1."""
    vector = GAIN_CLASSES[LawName(law)].VECTOR
    return {k: ca.SX.sym(k, n) if k in vector else ca.SX.sym(k) for k in law_gain_names(law)}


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
