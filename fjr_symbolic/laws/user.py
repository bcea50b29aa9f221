"""A user's own law from a Python file: the contract and its loader (``--law-file FILE.py``).

The contract (docs: "Your own law")::

    GAINS = ("Kp", "Kd")          # gain names: each a per-joint vector in the gains file,
                                  # in a table named after the file's stem ([my_law] for my_law.py)

    def law(model, s):            # the motor torque tau_m (n x 1 casadi.SX) before saturation
        g_d = model.at(model.g, q=s.qd)
        return s.gains["Kp"] * (s.qd + g_d / model.K - s.theta) - s.gains["Kd"] * s.dtheta + g_d

``model`` is the workbench's :class:`~fjr_symbolic.model.FJRModel` of the robot (``model.g``,
``model.M``, ``model.J_g`` are expressions in the model's own state symbols: evaluate them at
the signals with ``model.at(model.g, q=s.q)``; ``model.K``, ``model.J`` are the diagonals of
K and J), ``s`` a :class:`~fjr_symbolic.laws.LawSignals`: ``q, theta, dq, dtheta`` (measured),
``qd`` (set point), ``qbar`` (the static link position q_bar(theta) of (9): a law that reads
it gets the warm-started Newton iteration (11) and the gains file's ``newton_tol`` and
``newton_max_iter``), ``z`` (the law's own state, below), ``dt`` (the control period) and
``gains`` (name -> n x 1 SX).  Optional names:

* ``def state_rate(model, s)`` -- a state of its own (PID's integral, a proxy): z (n entries,
  0 at reset) is updated every tick by ``z <- z + dt state_rate(model, s)``, and ``law`` reads
  it as ``s.z``;
* ``TITLE`` -- one line naming the law (tables, the C header);
* ``SUBSTEPS`` -- RK4 substeps of the plant per 1 ms tick in the simulator (default 8).

:func:`load_law_file` imports the file once, checks the contract on the robot's model (the
torque is n x 1 and depends only on the signals and the declared gains) and returns a
:class:`~fjr_symbolic.laws.LawSpec` that simulate, compare, tune, robustness, verify,
codegen and PIL accept like a built-in law's.  A broken file is one line naming the file,
the name and the reason.
"""

from __future__ import annotations

import hashlib
import importlib.util
import inspect
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

import casadi as ca

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import LawName, user_gains_class
from fjr_symbolic.laws.common import LawOutput, LawSignals, LawSpec, ProxyScheme
from fjr_symbolic.model import FJRModel

DEFAULT_SUBSTEPS = 8
"""RK4 substeps per 1 ms tick of a user law without ``SUBSTEPS`` [-]."""


@dataclass(frozen=True)
class UserLaw:
    """The expression builder of a user law: its ``law`` and ``state_rate`` wrapped as a :data:`LawExpr`."""

    law: Any
    """The file's ``law(model, s)``."""
    state_rate: Any = None
    """The file's ``state_rate(model, s)``, or ``None``."""

    def __call__(self, model: FJRModel, s: LawSignals, scheme: ProxyScheme = ProxyScheme.EXPLICIT) -> LawOutput:
        tau = ca.SX(self.law(model, s))
        z_dot = ca.SX(self.state_rate(model, s)) if self.state_rate is not None else ca.SX.zeros(model.n)
        return LawOutput(tau=tau, z_dot=z_dot, terms={})


@dataclass(frozen=True)
class UserLawSpec(LawSpec):
    """The :class:`LawSpec` of a law file; pickled as (file, digest) and re-imported, e.g. in a worker process."""

    def __reduce__(self) -> tuple:
        return (_reload, (self.file, self.digest, self.uses_qbar, self.has_state))


def _import(path: Path) -> ModuleType:
    """The file as a module, not entered in ``sys.modules`` (a law file is data, not a package)."""
    spec = importlib.util.spec_from_file_location(f"fjr_user_law_{path.stem}", path)
    if spec is None or spec.loader is None:
        raise FJRInputError(str(path), "<file>", "cannot be imported as a Python file")
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except Exception as exc:  # noqa: BLE001 - any error in the user's file is bad input
        raise FJRInputError(str(path), "<file>", f"cannot be imported: {type(exc).__name__}: {exc}") from None
    return module


def _callable(module: ModuleType, path: Path, name: str, required: bool) -> Any:
    fn = getattr(module, name, None)
    if fn is None:
        if required:
            raise FJRInputError(str(path), name, f"the file must define {name}(model, s)")
        return None
    if not callable(fn):
        raise FJRInputError(str(path), name, f"must be a function {name}(model, s), got {type(fn).__name__}")
    try:
        inspect.signature(fn).bind(None, None)
    except (TypeError, ValueError):
        raise FJRInputError(str(path), name, f"must take two arguments (model, s): {name}{inspect.signature(fn)}") \
            from None
    return fn


def _gain_names(module: ModuleType, path: Path) -> tuple[str, ...]:
    names = getattr(module, "GAINS", None)
    if not isinstance(names, (tuple, list)) or not names or not all(isinstance(k, str) for k in names):
        raise FJRInputError(str(path), "GAINS", f"must be a non-empty tuple of gain names, got {names!r}")
    bad = [k for k in names if not k.isidentifier() or k in ("source", "newton_tol", "newton_max_iter")]
    if bad:
        raise FJRInputError(str(path), "GAINS", f"{bad[0]!r} is not a usable gain name (an identifier other than "
                                                "source, newton_tol, newton_max_iter)")
    if len(set(names)) != len(names):
        raise FJRInputError(str(path), "GAINS", f"lists a name twice: {list(names)}")
    return tuple(names)


def _checked(path: Path, name: str, value: object, model: FJRModel, s: LawSignals, allowed: ca.SX) -> ca.SX:
    """``value`` as an n x 1 SX of the signals and gains only (else an error naming ``name``)."""
    if isinstance(value, ca.MX):
        raise FJRInputError(str(path), name, "must return casadi.SX (or numbers), got casadi.MX")
    try:
        expr = ca.SX(value)
    except Exception:  # noqa: BLE001 - anything not convertible is bad input
        raise FJRInputError(str(path), name, f"must return an n x 1 casadi.SX, got {type(value).__name__}") from None
    if expr.shape != (model.n, 1):
        raise FJRInputError(str(path), name, f"must return an n x 1 vector ({model.n} x 1 for this robot), "
                                             f"got {expr.shape[0]} x {expr.shape[1]}")
    try:
        ca.Function("fjr_user_law_check", [allowed], [expr])
    except RuntimeError:
        free = sorted({str(v) for v in ca.symvar(expr)} - {str(v) for v in ca.symvar(allowed)})
        raise FJRInputError(str(path), name, f"depends on symbols that are neither signals nor gains ({', '.join(free)}"
                            "): evaluate model expressions at the signals, e.g. model.at(model.g, q=s.q)") from None
    return expr


def load_law_file(path: str | Path, model: FJRModel) -> LawSpec:
    """Import a law file, check the contract (module docstring) on ``model`` and return its spec.

    Parameters
    ----------
    path : str or Path
        The law file ``NAME.py``; NAME (an identifier, not a built-in law's name) is the law's name
        and its gains-file table.
    model : FJRModel
        The robot's model: the contract is checked on it (torque n x 1, signals and gains only),
        and whether the law reads q_bar (then Newton (11) runs) is read from its expression.

    Raises
    ------
    FJRInputError
        For a missing or unimportable file, a missing or malformed ``GAINS`` / ``law``, a torque
        of the wrong shape or one that depends on anything but the signals and gains.
    """
    path = Path(path)
    if path.suffix != ".py" or not path.is_file():
        raise FJRInputError(str(path), "--law-file", "must be an existing Python file NAME.py")
    stem = path.stem
    if not stem.isidentifier():
        raise FJRInputError(str(path), "--law-file", f"the file's stem {stem!r} names the law and its gains table: "
                                                     "it must be a Python identifier")
    if stem in {law.value for law in LawName}:
        raise FJRInputError(str(path), "--law-file", f"{stem!r} is a built-in law; name the file otherwise")
    try:
        text = path.read_bytes()
    except OSError as exc:
        raise FJRInputError(str(path), "<file>", f"cannot be read: {exc.strerror or exc}") from None
    module = _import(path)
    names = _gain_names(module, path)
    law, rate = _callable(module, path, "law", True), _callable(module, path, "state_rate", False)
    n = model.n
    # probe symbols with names of their own, so that a leftover model symbol (q_0, ...) is named in the error
    sym = {k: ca.SX.sym(f"s.{k}", n) for k in ("q", "theta", "dq", "dtheta", "z", "qbar", "qd")}
    s = LawSignals(**sym, dt=ca.SX.sym("s.dt"), gains={k: ca.SX.sym(f"s.gains.{k}", n) for k in names})
    allowed = ca.vertcat(s.q, s.theta, s.dq, s.dtheta, s.qbar, s.qd, s.dt, *s.gains.values(),
                         *([s.z] if rate is not None else []))
    outputs = {}
    for name, fn in (("law", law), ("state_rate", rate)):
        if fn is None:
            continue
        try:
            value = fn(model, s)
        except Exception as exc:  # noqa: BLE001 - an error in the user's law is bad input
            raise FJRInputError(str(path), name, f"raised {type(exc).__name__}: {exc}") from None
        outputs[name] = _checked(path, name, value, model, s, allowed)
    uses_qbar = bool(ca.depends_on(ca.vertcat(*outputs.values()), s.qbar))
    return _spec(path, hashlib.sha256(text).hexdigest(), module, names, uses_qbar, rate is not None)


def _spec(path: Path, digest: str, module: ModuleType, names: tuple[str, ...], uses_qbar: bool,
          has_state: bool) -> LawSpec:
    title = getattr(module, "TITLE", None)
    substeps = getattr(module, "SUBSTEPS", DEFAULT_SUBSTEPS)
    if title is not None and not isinstance(title, str):
        raise FJRInputError(str(path), "TITLE", f"must be a string, got {title!r}")
    if isinstance(substeps, bool) or not isinstance(substeps, int) or not 1 <= substeps <= 64:
        raise FJRInputError(str(path), "SUBSTEPS", f"must be an integer in [1, 64], got {substeps!r}")
    expr = UserLaw(module.law, getattr(module, "state_rate", None))
    return UserLawSpec(path.stem, path.name, expr, uses_qbar, gains_class=user_gains_class(path.stem, names, uses_qbar),
                       title=title or f"user law {path.stem} ({path.name})", has_state=has_state, substeps=substeps,
                       file=str(path.resolve()), digest=digest)


def _reload(file: str, digest: str, uses_qbar: bool, has_state: bool) -> LawSpec:
    """The spec of a law file again (unpickling in another process): the file must be unchanged."""
    path = Path(file)
    try:
        now = hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError as exc:
        raise FJRInputError(file, "<file>", f"cannot be read: {exc.strerror or exc}") from None
    if now != digest:
        raise FJRInputError(file, "<file>", "changed while the workbench was using it")
    module = _import(path)
    return _spec(path, digest, module, _gain_names(module, path), uses_qbar, has_state)
