"""The control laws, the builder of their named Functions, their gain vector and the law registry.

==========  =====================  ==========================================
law         equation / source      module
==========  =====================  ==========================================
PBC-LSE     (29)                   :mod:`fjr_symbolic.laws.pbc_lse`
PBC         (28)                   :mod:`fjr_symbolic.laws.pbc`
EGC         (52)                   :mod:`fjr_symbolic.laws.egc`
PID         (53)                   :mod:`fjr_symbolic.laws.pid`
pd_cgc      Tomei 1991             :mod:`fjr_symbolic.laws.pd_cgc`
pd_ogc      De Luca et al. 2005    :mod:`fjr_symbolic.laws.pd_ogc`
pd_qbar     Ott et al. 2004        :mod:`fjr_symbolic.laws.pd_qbar`
torque_fb   Albu-Schaffer 2007     :mod:`fjr_symbolic.laws.torque_fb`
lqr         LQR on (1) linearised  :mod:`fjr_symbolic.laws.lqr`
user law    your file              :mod:`fjr_symbolic.laws.user` (``--law-file``)
==========  =====================  ==========================================

A law is named by its :class:`LawSpec`; ``law`` arguments below take a spec, a
:class:`LawName` or a built-in law's name (:func:`law_spec`).  A law's gains as one vector
(the ``gains`` input of the simulator's horizon and of the linearised loop,
:mod:`fjr_symbolic.linear`) stack its gains in the order of :func:`gain_names`: per-joint (n
entries each), per-state (4 n), scalars, then -- for the laws that solve (11) for q_bar --
``newton_tol`` [rad] and ``newton_max_iter`` [-].  The law *Function* takes its parameters
(:func:`param_names`): the gains themselves, except for a law with a design step (LQR: the
feedback L from Q and R, :func:`fjr_symbolic.linear.law_parameters`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from types import MappingProxyType

import casadi as ca
import numpy as np

from fjr_symbolic.defaults import CONTROL_PERIOD, NEWTON_CAP, NEWTON_TOL
from fjr_symbolic.energy import newton_qbar
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.functions import named_function
from fjr_symbolic.gains import LawGains, LawName
from fjr_symbolic.laws import egc, lqr, pbc, pbc_lse, pd_cgc, pd_ogc, pd_qbar, pid, torque_fb
from fjr_symbolic.laws.common import Design, LawOutput, LawSignals, LawSpec, ProxyScheme, sat
from fjr_symbolic.laws.registry import LawRegistry
from fjr_symbolic.laws.registry import law_registry as _registry
from fjr_symbolic.laws.user import load_law_file
from fjr_symbolic.model import FJRModel

LAWS: Mapping[str, LawSpec] = MappingProxyType({s.name: s for s in (
    pbc_lse.SPEC, pbc.SPEC, egc.SPEC, pid.SPEC, pd_cgc.SPEC, pd_ogc.SPEC, pd_qbar.SPEC, torque_fb.SPEC, lqr.SPEC)})
"""Every built-in law by name (:class:`LawName` keys; a plain name string finds the same entry)."""

PRACTITIONER_LAWS = (LawName.PD_CGC, LawName.PD_OGC, LawName.PD_QBAR, LawName.TORQUE_FB, LawName.LQR)
"""The laws practitioners use (the paper's introduction, refs. [6], [34], [35], and the LQR)."""

LawLike = LawName | str | LawSpec
"""A law: its spec, or a built-in law's name."""

__all__ = ["LAWS", "PRACTITIONER_LAWS", "Design", "LawLike", "LawName", "LawOutput", "LawRegistry", "LawSignals",
           "LawSpec", "ProxyScheme", "build_law_function", "gain_names", "gain_sizes", "gain_symbols", "gain_vector",
           "is_designed", "law_key", "law_name", "law_registry", "law_signals", "law_spec", "load_law_file",
           "param_names", "param_sizes", "sat", "split_params"]


def law_spec(law: LawLike) -> LawSpec:
    """The spec of ``law``: a spec as it is, a built-in law by its name.

    Raises
    ------
    FJRInputError
        For a name that is not a built-in law (a user law is known through its law file).
    """
    if isinstance(law, LawSpec):
        return law
    key = str(getattr(law, "value", law))
    if key not in LAWS:
        raise FJRInputError("<api>", "law", f"unknown law {key!r} (built-in: {', '.join(LAWS)}; a law of your own "
                                            "is loaded from its law file, fjr_symbolic.laws.load_law_file)")
    return LAWS[key]


def law_name(law: LawLike) -> str:
    """The name of ``law`` (a spec's ``name``, a :class:`LawName`'s value, or the string itself)."""
    if isinstance(law, LawSpec):
        return law.name
    return str(getattr(law, "value", law))


def law_key(law: LawLike) -> LawName | str:
    """How results label a law: the :class:`LawName` of a built-in law, the name of a user law."""
    name = law_name(law)
    return LawName(name) if name in {m.value for m in LawName} else name


def law_registry(files: Sequence[str | Path] = (), model: FJRModel | None = None,
                 source: str = "<command line>") -> LawRegistry:
    """The built-in laws and one per law file (checked on ``model``, required with files)."""
    return _registry(LAWS, files, model, source)


def _newton(spec: LawSpec) -> dict[str, int]:
    return {"newton_tol": 1, "newton_max_iter": 1} if spec.uses_qbar else {}


def gain_names(law: LawLike) -> tuple[str, ...]:
    """Names of the law's gains in the ``gains`` vector (per-joint, per-state, scalars, then Newton's)."""
    spec = law_spec(law)
    return (*spec.gain_sizes, *_newton(spec))


def gain_sizes(law: LawLike, n: int) -> dict[str, int]:
    """Length of each gain in the ``gains`` vector of an n-joint robot, in :func:`gain_names` order."""
    spec = law_spec(law)
    return {**{k: s.length(n) for k, s in spec.gain_sizes.items()}, **_newton(spec)}


def param_names(law: LawLike) -> tuple[str, ...]:
    """Names of the law Function's parameters in the ``params`` vector (the gains, or the designed ones)."""
    spec = law_spec(law)
    return (*spec.param_sizes, *_newton(spec))


def param_sizes(law: LawLike, n: int) -> dict[str, int]:
    """Length of each parameter in the ``params`` vector (the compiled tick's and loop's ``gains`` input)."""
    spec = law_spec(law)
    return {**{k: s.length(n) for k, s in spec.param_sizes.items()}, **_newton(spec)}


def gain_symbols(law: LawLike, n: int) -> dict[str, ca.SX]:
    """Fresh SX symbols for a law's parameters: per-joint n x 1, per-state 4n x 1, scalars 1 x 1, L n x 4n."""
    spec = law_spec(law)
    return {k: ca.SX.sym(k, *s.shape(n)) for k, s in spec.param_sizes.items()}


def gain_vector(law: LawLike, gains: LawGains, n: int) -> np.ndarray:
    """Pack a law's gain dataclass (e.g. :class:`~fjr_symbolic.gains.PBCLSEGains`) as the ``gains`` vector."""
    spec = law_spec(law)
    if spec.gains_class is None or not isinstance(gains, spec.gains_class):
        want = spec.gains_class.__name__ if spec.gains_class is not None else "?"
        raise TypeError(f"gains for {spec.name} must be {want}, got {type(gains).__name__}")
    gains.check_joints(n)
    return np.concatenate([np.atleast_1d(np.asarray(getattr(gains, k), dtype=float)) for k in gain_names(spec)])


def split_params(law: LawLike, vector: ca.SX, n: int) -> dict[str, ca.SX]:
    """The entries of a symbolic ``params`` vector by name (:func:`param_sizes` order), each in its
    shape (:func:`gain_symbols`; a matrix column-major)."""
    spec = law_spec(law)
    shapes = {k: s.shape(n) for k, s in spec.param_sizes.items()}
    out, offset = {}, 0
    for name, size in param_sizes(spec, n).items():
        rows, cols = shapes.get(name, (1, 1))
        out[name] = ca.reshape(vector[offset:offset + size], rows, cols)
        offset += size
    if offset != vector.numel():
        raise ValueError(f"the parameter vector of {spec.name} for {n} joints has {offset} entries, "
                         f"got {vector.numel()}")
    return out


def law_signals(model: FJRModel, law: LawLike) -> LawSignals:
    """Fresh symbols for every signal a law reads (``q_bar`` free, not yet solved)."""
    n = model.n
    return LawSignals(q=ca.SX.sym("q", n), theta=ca.SX.sym("theta", n), dq=ca.SX.sym("dq", n),
                      dtheta=ca.SX.sym("dtheta", n), z=ca.SX.sym("z", n), qbar=ca.SX.sym("qbar", n),
                      qd=ca.SX.sym("qd", n), dt=ca.SX.sym("dt"), gains=gain_symbols(law, n))


def build_law_function(model: FJRModel, law: LawLike,
                       scheme: ProxyScheme = ProxyScheme.EXPLICIT,
                       newton_cap: int = NEWTON_CAP) -> ca.Function:
    """One control tick of a law as a named Function ``fjr_<law>``, Newton (11) included.

    Inputs: ``q, theta, dq, dtheta`` (measured), ``z`` (law state: e_p, the PID integral, a
    user law's state), ``qbar0`` (Newton warm start), ``qd``, ``dt``, the law's parameters by
    name (:func:`param_names`: its gains, or LQR's ``L``), and for the laws that read q_bar
    ``newton_tol``, ``newton_max_iter``.  Outputs: ``tau`` (unsaturated), ``z_dot``, ``qbar``
    (the Newton iterate, or ``qbar0`` for laws without q_bar), ``converged`` (1 if Newton met
    the tolerance), ``H`` (link-side energy (30) for PBC-LSE, else 0).  Left-out inputs
    default to 0, except ``dt`` (1 ms), ``newton_tol`` (1e-3 rad) and ``newton_max_iter`` (the cap).

    Parameters
    ----------
    model : FJRModel
        The controller's model (numeric parameters).
    law : LawSpec, LawName or str
    scheme : ProxyScheme
        Proxy discretisation (ignored by the laws without a proxy).
    newton_cap : int
        Unrolled Newton iterations (the worst case); ``newton_max_iter`` may lower it.
    """
    spec = law_spec(law)
    sig = law_signals(model, spec)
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
    tau, z_dot, H = (ca.substitute([ca.SX(e)], [sig.qbar], [qbar])[0]
                     for e in (out.tau, out.z_dot, out.terms.get("H", ca.SX(0))))
    # An input left out of a call defaults to 0 in CasADi; for these a 0 would be wrong
    # (newton_max_iter = 0 would silently skip Newton), so they default to safe values.
    defaults = {"dt": CONTROL_PERIOD, "newton_tol": NEWTON_TOL, "newton_max_iter": float(newton_cap)}
    return named_function(f"fjr_{spec.name}", inputs,
                          {"tau": tau, "z_dot": z_dot, "qbar": qbar, "converged": converged, "H": H},
                          default_in=[defaults.get(name, 0.0) for name in inputs])


def is_designed(law: LawLike) -> bool:
    """Whether the law's parameters are designed from its gains (LQR)."""
    return law_spec(law).design is not Design.NONE

