"""The layout of ``fjr_params``: one description for the C struct, its checks and defaults,
the header's documentation and the ctypes harness.

:func:`param_layout` builds it from the law's spec (:class:`fjr_symbolic.laws.LawSpec`: its
Function's parameters in :func:`fjr_symbolic.laws.param_names` order -- the gains, or LQR's
designed feedback ``L`` -- per-joint, per-state, matrix (column-major) or scalar), then the
run-time settings ``qd, dt``, ``newton_tol, newton_max_iter`` (laws that read q_bar only) and
``torque_limit``.  Everything that lists the fields reads this object:

* ``fjr_controller.h``: the struct declaration and the documented gains (:func:`c_fields`,
  :func:`c_gain_docs`);
* ``fjr_controller.c``: ``fjr_check_params`` (:func:`c_checks`: each field's rule, and for a law
  with the proxy gains the explicit proxy bound of :mod:`fjr_symbolic.conditions`) and
  ``fjr_default_params`` (:func:`c_defaults`);
* the header's list of what the C checks itself and what only ``fjr verify`` covers
  (:func:`c_conditions`);
* :mod:`fjr_symbolic.target.host`: ``param_fields`` and the ctypes ``Params`` structure;
* :func:`fjr_symbolic.codegen.generator.build_info`: where each default comes from (``source``).

The per-field C lines below are the only C text outside ``c_templates/`` (the filler has no
loops; the lines are one-statement patterns of one field each).
"""

from __future__ import annotations

import textwrap
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from enum import Enum
from typing import Literal

from fjr_symbolic.gains import LawName, Size
from fjr_symbolic.laws import LawLike, LawSpec, law_spec

CType = Literal["fjr_real", "int"]
"""C type of a field: the controller's real type or ``int``."""


class Check(str, Enum):
    """What ``fjr_check_params`` requires of a field (else ``FJR_E_PARAM``)."""

    POSITIVE = "positive"
    """Finite and > 0."""
    NONNEGATIVE = "nonnegative"
    """Finite and >= 0."""
    FINITE = "finite"
    """Finite."""
    POSITIVE_OR_INF = "positive_or_inf"
    """> 0, +inf allowed (NaN refused)."""
    ITER_RANGE = "iter_range"
    """An integer in ``[1, FJR_NEWTON_CAP]``."""


class Source(str, Enum):
    """Where ``fjr_default_params`` takes a field's value from at generation time."""

    GAINS = "gains"
    """The law's table of the gains file (``--gains``)."""
    OPTIONS = "options"
    """:class:`fjr_symbolic.codegen.options.CodegenOptions` (``--qd``, ``--dt``)."""
    ROBOT = "robot"
    """The robot file (its per-joint vector of the same name)."""


@dataclass(frozen=True)
class ParamField:
    """One field of ``fjr_params`` (validated when built)."""

    name: str
    """C field name, also the gains-file / Function-input name [-]."""
    c_type: CType
    """C type [-]."""
    vector: bool
    """``FJR_NJ`` entries (one per joint) if true, else a scalar (or a matrix) [-]."""
    doc: str
    """What the field is (one line, no unit) [-]."""
    unit: str
    """SI unit as printed in brackets (``"-"`` for a count) [-]."""
    check: Check
    """Run-time validity rule [-]."""
    source: Source
    """Origin of the default value [-]."""
    gain: bool = False
    """A gain of the law (an input of the law Function), not a setting [-]."""
    rows: int = 1
    """Entries per joint of a vector: 1 (one per joint) or 4 (one per state: q, theta, q', theta') [-]."""
    matrix: bool = False
    """An ``FJR_NJ x 4 FJR_NJ`` matrix stored column-major in ``4 * FJR_NJ * FJR_NJ`` entries (LQR's L) [-]."""

    def __post_init__(self) -> None:
        if not self.name.isidentifier():
            raise ValueError(f"field name {self.name!r} is not a C identifier")
        allowed = {("fjr_real", True): {Check.POSITIVE, Check.NONNEGATIVE, Check.FINITE, Check.POSITIVE_OR_INF},
                   ("fjr_real", False): {Check.POSITIVE}, ("int", False): {Check.ITER_RANGE}}
        if self.matrix and (self.vector or self.check is not Check.FINITE or self.c_type != "fjr_real"):
            raise ValueError(f"field {self.name}: a matrix is a finite fjr_real field, not a vector")
        if self.rows not in (1, 4) or (self.rows == 4 and not self.vector):
            raise ValueError(f"field {self.name}: rows must be 1 or 4 (a per-state vector)")
        if not self.matrix and self.check not in allowed.get((self.c_type, self.vector), set()):
            raise ValueError(f"field {self.name}: no C check for a {'vector' if self.vector else 'scalar'} "
                             f"{self.c_type} that is {self.check.value}")


@dataclass(frozen=True)
class ParamLayout:
    """``fjr_params`` in declaration order (validated when built)."""

    law: str
    """The control law whose gains the struct carries (its name) [-]."""
    fields: tuple[ParamField, ...]
    """The fields, in declaration order [-]."""

    def __post_init__(self) -> None:
        names = [f.name for f in self.fields]
        if len(set(names)) != len(names):
            raise ValueError(f"duplicate fjr_params fields: {names}")

    @property
    def names(self) -> tuple[str, ...]:
        """Field names in declaration order."""
        return tuple(f.name for f in self.fields)

    @property
    def gains(self) -> tuple[ParamField, ...]:
        """The law's gains, in declaration order."""
        return tuple(f for f in self.fields if f.gain)


_GAIN_DOCS: dict[str, tuple[str, str]] = {
    "Kp": ("proxy-link stiffness", "Nm/rad"), "Kd": ("proxy-link damping", "Nm s/rad"),
    "S": ("sliding-surface time constants", "s"), "Gamma": ("sliding-mode torque bound", "Nm"),
    "Km": ("motor velocity damping", "Nm s/rad"), "rho": ("energy-rate gains of (32)", "Nm s^3/rad^3"),
    "KH": ("link-side energy feedback gain of (29)", "1/J"),
}
"""Header documentation and unit of each gain of the proxy laws (29), (28) (the units are those of the
gain classes' field docstrings in ``fjr_symbolic/gains/classes.py``; a test compares them)."""

_PD_GAIN_DOCS: dict[str, tuple[str, str]] = {
    "Kp": ("motor position gain", "Nm/rad"), "Kd": ("motor velocity gain", "Nm s/rad"),
    "Ki": ("integral gain on the link error", "Nm/(rad s)"), "B": ("desired (shaped) motor inertia", "kg m^2"),
    "D": ("joint-torque damping", "Nm s/rad"),
    "L": ("LQR state feedback, column-major n x 4n: L[i + FJR_NJ * j] multiplies state j (q, theta, dq, "
          "dtheta) in tau_i; designed from Q, R at the default qd and dt", "Nm/rad, Nm s/rad"),
}
"""Header documentation and unit of the gains of the other built-in laws (EGC, PID, the practitioners')."""

_PROXY_LAWS = (LawName.PBC_LSE.value, LawName.PBC.value)

_SETTINGS = (
    ParamField("qd", "fjr_real", True, "set point", "rad", Check.FINITE, Source.OPTIONS),
    ParamField("dt", "fjr_real", False, "control period", "s", Check.POSITIVE, Source.OPTIONS),
    ParamField("newton_tol", "fjr_real", False, "Newton stops when ||q_j - q_(j-1)|| < newton_tol", "rad",
               Check.POSITIVE, Source.GAINS),
    ParamField("newton_max_iter", "int", False, "iterations per call", "-", Check.ITER_RANGE, Source.GAINS),
    ParamField("torque_limit", "fjr_real", True, "|tau| bound of fjr_step", "Nm", Check.POSITIVE_OR_INF,
               Source.ROBOT),
)
"""The run-time settings after the gains, in declaration order (their header documentation is
the template's text; a test checks that it states each doc and unit here); ``newton_tol`` and
``newton_max_iter`` only for the laws that read q_bar."""


def _gain_field(spec: LawSpec, name: str, size: Size) -> ParamField:
    """The ``fjr_params`` field of one law parameter: its doc, unit and run-time check."""
    cls = spec.gains_class
    if spec.file is not None:
        doc, unit = f"gain of the user law {spec.name}", "-"
    elif spec.name in _PROXY_LAWS:
        doc, unit = _GAIN_DOCS[name]
    else:
        doc, unit = _PD_GAIN_DOCS[name]
    if size is Size.FEEDBACK:
        return ParamField(name, "fjr_real", False, doc, unit, Check.FINITE, Source.GAINS, gain=True, matrix=True)
    if cls is not None and name in cls.SIGNED:
        check = Check.FINITE
    elif cls is not None and name in cls.NONNEGATIVE:
        check = Check.NONNEGATIVE
    else:
        check = Check.POSITIVE
    vector = size is not Size.SCALAR
    return ParamField(name, "fjr_real", vector, doc, unit, check, Source.GAINS, gain=True,
                      rows=4 if size is Size.STATE else 1)


def param_layout(law: LawLike) -> ParamLayout:
    """The ``fjr_params`` layout of ``law`` (any law: its parameters, then the settings).

    Raises
    ------
    KeyError
        If a gain of a built-in law has no entry in the documentation tables (a new gain needs a
        doc and a unit before it can reach the C header).
    """
    spec = law_spec(law)
    gains = []
    for k, size in spec.param_sizes.items():
        try:
            gains.append(_gain_field(spec, k, size))
        except KeyError:
            raise KeyError(f"gain {k!r} of {spec.name} has no documentation in codegen.layout") from None
    settings = tuple(f for f in _SETTINGS if spec.uses_qbar or not f.name.startswith("newton_"))
    return ParamLayout(spec.name, (*gains, *settings))


def _decl(f: ParamField) -> str:
    if f.matrix:
        return f"{f.name}[4 * FJR_NJ * FJR_NJ]"
    if f.vector:
        return f"{f.name}[{'4 * ' if f.rows == 4 else ''}FJR_NJ]"
    return f.name


def c_fields(layout: ParamLayout) -> str:
    """The body of ``typedef struct { ... } fjr_params;``: the per-joint gains on one line,
    then one line per field."""
    lines, group = [], []
    for f in layout.fields:
        if f.gain and f.vector and f.rows == 1:
            group.append(_decl(f))
            continue
        if group:
            lines.append(f"    fjr_real {', '.join(group)};")
            group = []
        lines.append(f"    {f.c_type} {_decl(f)};")
    if group:
        lines.append(f"    fjr_real {', '.join(group)};")
    return "\n".join(lines)


_RULE = {Check.POSITIVE: ", > 0", Check.NONNEGATIVE: ", >= 0", Check.FINITE: ", finite"}


def c_gain_docs(layout: ParamLayout) -> str:
    """Comment lines documenting the gains (name, what, unit, rule)."""
    return "\n".join(f" *   {f.name:<13}{f.doc} [{f.unit}]{_RULE[f.check]}" for f in layout.gains)


PROXY_GAINS = ("Kp", "Kd", "S")
"""The per-joint gains of the proxy (25): a law with all three gets the explicit proxy bound checked in C."""


def has_proxy(layout: ParamLayout) -> bool:
    """Whether the law has the proxy gains (Kp, Kd, S per joint) and the run-time ``dt``."""
    vec = {f.name for f in layout.gains if f.vector}
    return set(PROXY_GAINS) <= vec and "dt" in layout.names


def c_checks(layout: ParamLayout) -> dict[str, str]:
    """``fjr_check_params``: ``INT_CHECKS`` (the initial ``ok``), ``VECTOR_CHECKS`` (inside the
    joint loop, index ``i``) and ``SCALAR_CHECKS``.  ``acc`` sums ``x - x`` (0 iff finite),
    ``mn`` keeps the smallest value that must be > 0, ``ok`` the other rules.  A law with the proxy
    gains also gets ``dt < 2 S_i`` and ``dt Kp_i < 2 Kd_i`` per joint, i.e. the explicit proxy
    bound ``dt < 2 min(S_i, Kd_i / Kp_i)`` (:func:`fjr_symbolic.conditions.explicit_proxy_limit`)."""
    vec, sca, ints = [], [], []
    for f in layout.fields:
        k = f.name
        if f.matrix or f.rows == 4:   # row i of a column-major n x 4n matrix, or joint i of each state block
            test = "acc += x - x;" if f.check is Check.FINITE else "acc += x - x; mn = x < mn ? x : mn;"
            count = "4 * FJR_NJ" if f.matrix else "4"
            vec.append(f"        {{ int j; for (j = 0; j < {count}; ++j) {{ x = p->{k}[i + FJR_NJ * j]; {test} }} }}")
        elif f.check is Check.ITER_RANGE:
            ints.append(f"(p->{k} >= 1) & (p->{k} <= FJR_NEWTON_CAP)")
        elif f.vector and f.check is Check.POSITIVE:
            vec.append(f"        x = p->{k}[i]; acc += x - x; mn = x < mn ? x : mn;")
        elif f.vector and f.check is Check.NONNEGATIVE:
            vec.append(f"        x = p->{k}[i]; acc += x - x; ok &= x >= 0;")
        elif f.vector and f.check is Check.FINITE:
            vec.append(f"        acc += p->{k}[i] - p->{k}[i];")
        elif f.vector and f.check is Check.POSITIVE_OR_INF:
            vec.append(f"        ok &= p->{k}[i] > 0;")
        else:  # scalar, POSITIVE (the only other combination ParamField allows)
            sca.append(f"    x = p->{k}; acc += x - x; mn = x < mn ? x : mn;")
    if has_proxy(layout):
        vec.append("        ok &= (p->dt < 2 * p->S[i]) & (p->dt * p->Kp[i] < 2 * p->Kd[i]);  /* proxy bound */")
    return {"INT_CHECKS": " & ".join(ints) or "1", "VECTOR_CHECKS": "\n".join(vec), "SCALAR_CHECKS": "\n".join(sca)}


def c_conditions(layout: ParamLayout, newton_speed: float | None) -> str:
    """Comment lines of the header: what ``fjr_check_params`` refuses itself, and what only ``fjr verify`` covers.

    ``newton_speed``: the |theta'|_max [rad/s] whose Newton certificate premise the C checks (a closed form
    of the arm), or ``None`` when the C does not check it."""
    newton = any(f.name == "newton_max_iter" for f in layout.fields)
    gains = [f for f in layout.fields if f.gain]
    if all(f.check is Check.POSITIVE for f in gains):
        first = "every gain, dt" + (" and newton_tol" if newton else "") + " finite and > 0;"
    else:  # e.g. LQR's L (any finite entry) or a damping that may be 0: each as fjr_params documents it
        first = ("every gain finite and within the range fjr_params states for it (> 0, >= 0 or any finite value); "
                 "dt" + (" and newton_tol" if newton else "") + " finite and > 0;")
    rules = [first + " qd finite; torque_limit > 0 (INFINITY allowed);"] + (
        ["newton_max_iter in 1..FJR_NEWTON_CAP;"] if newton else [])
    if has_proxy(layout):
        rules.append("the explicit proxy bound dt < 2 min(S_i, Kd_i/Kp_i): the update e_p += dt e_p' of (25) is a "
                     "contraction;")
    if newton_speed is not None:
        rules.append("the Newton certificate's premise (fjr verify's newton_cap; a closed form of this chain): "
                     "newton_tol, newton_max_iter and dt reach newton_tol every tick while |theta'| <= "
                     f"{newton_speed:g} rad/s.")
    if has_proxy(layout):
        only = ["the proof obligations (4)-(51)", "the sampled-data stability at dt", "the precision criterion (float)",
                "the actuator bound on {V <= V(0)}", "A3 (44)"]
        if newton_speed is None:
            only.insert(1, "the Newton certificate (no closed form for this arm)")
    else:
        only = ["the plant's obligations", "the equilibrium at q_d", "the law's stability condition (where its "
                "source proves one)", "the sampled-data stability at dt", "the precision criterion (float)",
                "the actuator"] + (["the Newton certificate"] if newton and newton_speed is None else [])
    lines = [" * What fjr_check_params refuses with FJR_E_PARAM (the C checks it on every call):"]
    for rule in rules:
        lines += textwrap.wrap(rule, 104, initial_indent=" *   ", subsequent_indent=" *     ")
    lines += textwrap.wrap("Only `fjr verify` covers (see the record above): " + ", ".join(only) + ".", 104,
                           initial_indent=" * ", subsequent_indent=" *   ")
    return "\n".join(lines)


def c_defaults(layout: ParamLayout, values: Mapping[str, tuple[float, ...]], literal: Callable[[float], str]) -> str:
    """The body of ``fjr_default_params``: the ``fjr_real`` fields in declaration order, then
    the ``int`` fields; ``literal(x)`` prints a real as C.

    Raises
    ------
    KeyError
        If ``values`` lacks a field.
    """
    lines = []
    for f in [f for f in layout.fields if f.c_type == "fjr_real"] + [f for f in layout.fields if f.c_type == "int"]:
        v = values[f.name]
        if f.c_type == "int":
            lines.append(f"    p->{f.name} = {int(v[0])};")
        elif f.vector or f.matrix:
            lines += [f"    p->{f.name}[{i}] = {literal(x)};" for i, x in enumerate(v)]
        else:
            lines.append(f"    p->{f.name} = {literal(v[0])};")
    return "\n".join(lines)
