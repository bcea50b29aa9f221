"""The layout of ``fjr_params``: one description for the C struct, its checks and defaults,
the header's documentation and the ctypes harness.

:func:`param_layout` builds it from the gain classes (:data:`fjr_symbolic.gains.GAIN_CLASSES`:
the law's gains in :func:`fjr_symbolic.gains.law_gain_names` order, per-joint ones from
``VECTOR``), then the run-time settings ``qd, dt, newton_tol, newton_max_iter,
torque_limit``.  Everything that lists the fields reads this object:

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

from fjr_symbolic.gains import GAIN_CLASSES, LawName, law_gain_names

CType = Literal["fjr_real", "int"]
"""C type of a field: the controller's real type or ``int``."""


class Check(str, Enum):
    """What ``fjr_check_params`` requires of a field (else ``FJR_E_PARAM``)."""

    POSITIVE = "positive"
    """Finite and > 0."""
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
    """``FJR_NJ`` entries (one per joint) if true, else a scalar [-]."""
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

    def __post_init__(self) -> None:
        if not self.name.isidentifier():
            raise ValueError(f"field name {self.name!r} is not a C identifier")
        allowed = {("fjr_real", True): {Check.POSITIVE, Check.FINITE, Check.POSITIVE_OR_INF},
                   ("fjr_real", False): {Check.POSITIVE}, ("int", False): {Check.ITER_RANGE}}
        if self.check not in allowed.get((self.c_type, self.vector), set()):
            raise ValueError(f"field {self.name}: no C check for a {'vector' if self.vector else 'scalar'} "
                             f"{self.c_type} that is {self.check.value}")


@dataclass(frozen=True)
class ParamLayout:
    """``fjr_params`` in declaration order (validated when built)."""

    law: LawName
    """The control law whose gains the struct carries [-]."""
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
"""Header documentation and unit of each gain (the units are those of the gain classes'
field docstrings in ``fjr_symbolic/gains.py``; a test compares them)."""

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
the template's text; a test checks that it states each doc and unit here)."""


def param_layout(law: LawName | str) -> ParamLayout:
    """The ``fjr_params`` layout of ``law`` (``pbc_lse`` (29) or ``pbc`` (28)).

    Raises
    ------
    KeyError
        If a gain of the law has no entry in the documentation table (a new gain needs a
        doc and a unit before it can reach the C header).
    """
    name = LawName(law)
    vector = GAIN_CLASSES[name].VECTOR
    gains = []
    for k in law_gain_names(name):
        if k not in _GAIN_DOCS:
            raise KeyError(f"gain {k!r} of {name.value} has no documentation in codegen.layout._GAIN_DOCS")
        doc, unit = _GAIN_DOCS[k]
        gains.append(ParamField(k, "fjr_real", k in vector, doc, unit, Check.POSITIVE, Source.GAINS, gain=True))
    return ParamLayout(name, (*gains, *_SETTINGS))


def _decl(f: ParamField) -> str:
    return f"{f.name}[FJR_NJ]" if f.vector else f.name


def c_fields(layout: ParamLayout) -> str:
    """The body of ``typedef struct { ... } fjr_params;``: the per-joint gains on one line,
    then one line per field."""
    lines, group = [], []
    for f in layout.fields:
        if f.gain and f.vector:
            group.append(_decl(f))
            continue
        if group:
            lines.append(f"    fjr_real {', '.join(group)};")
            group = []
        lines.append(f"    {f.c_type} {_decl(f)};")
    if group:
        lines.append(f"    fjr_real {', '.join(group)};")
    return "\n".join(lines)


def c_gain_docs(layout: ParamLayout) -> str:
    """Comment lines documenting the gains (name, what, unit, rule)."""
    return "\n".join(f" *   {f.name:<13}{f.doc} [{f.unit}], > 0" for f in layout.gains)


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
        if f.check is Check.ITER_RANGE:
            ints.append(f"(p->{k} >= 1) & (p->{k} <= FJR_NEWTON_CAP)")
        elif f.vector and f.check is Check.POSITIVE:
            vec.append(f"        x = p->{k}[i]; acc += x - x; mn = x < mn ? x : mn;")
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
    rules = ["every gain, dt and newton_tol finite and > 0; qd finite; torque_limit > 0 (INFINITY allowed);",
             "newton_max_iter in 1..FJR_NEWTON_CAP;"]
    if has_proxy(layout):
        rules.append("the explicit proxy bound dt < 2 min(S_i, Kd_i/Kp_i): the update e_p += dt e_p' of (25) is a "
                     "contraction;")
    if newton_speed is not None:
        rules.append("the Newton certificate's premise (fjr verify's newton_cap; a closed form of this chain): "
                     "newton_tol, newton_max_iter and dt reach newton_tol every tick while |theta'| <= "
                     f"{newton_speed:g} rad/s.")
    only = ["the proof obligations (4)-(51)", "the sampled-data stability at dt", "the precision criterion (float)",
            "the actuator bound on {V <= V(0)}", "A3 (44)"]
    if newton_speed is None and has_proxy(layout):
        only.insert(1, "the Newton certificate (no closed form for this arm)")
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
        elif f.vector:
            lines += [f"    p->{f.name}[{i}] = {literal(x)};" for i, x in enumerate(v)]
        else:
            lines.append(f"    p->{f.name} = {literal(v[0])};")
    return "\n".join(lines)
