"""The gate between tuning and firmware: ``fjr codegen``, ``fjr simulate --pil`` and ``fjr compare --pil``
consult ``fjr verify``'s verdict (:func:`fjr_symbolic.verify.verdict`, cached) before they write anything.

Gains whose verdict fails are refused: one line naming each failed obligation, its figure and its
fix, exit status 2 (an :class:`~fjr_symbolic.errors.FJRInputError`), nothing written.  With
``--allow-unverified`` the command goes on and the generated files carry an UNVERIFIED banner.
Either way the generated header carries the verdict record (:class:`~fjr_symbolic.codegen.VerdictStamp`).
"""

from __future__ import annotations

import sys

from fjr_symbolic.codegen import VerdictStamp
from fjr_symbolic.conditions import Precision, Sensors
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import GainSet
from fjr_symbolic.laws import LawLike, ProxyScheme, law_name
from fjr_symbolic.robot import Robot
from fjr_symbolic.verify import Verdict, verdict


def stamp_of(v: Verdict) -> VerdictStamp:
    """The verdict as the generated files print it."""
    return VerdictStamp(*v.stamp_fields())


def consult(command: str, robot: Robot, gains: GainSet, law: LawLike, dt: float, precision: Precision | str,
            sensors: Sensors | None, qd: tuple[float, ...], allow_unverified: bool,
            scheme: ProxyScheme = ProxyScheme.EXPLICIT) -> tuple[Verdict, VerdictStamp]:
    """The verdict for what ``command`` is about to build; refuses a failed one unless ``allow_unverified``.

    Raises
    ------
    FJRInputError
        Naming the gains file, the law, and each failed obligation with its figure and fix.
    """
    v = verdict(robot, gains, law=law, dt=dt, precision=precision, sensors=sensors, scheme=scheme, qd=qd)
    how = "from the cache" if v.cached else "computed"
    print(f"fjr {command}: fjr verify: {v.result} ({v.counted}; {v.keys_line()}; {how})", file=sys.stderr)
    if not v.passed:
        if not allow_unverified:
            raise FJRInputError(gains.source, law_name(law), v.refusal())
        print(f"fjr {command}: warning: writing UNVERIFIED output (--allow-unverified): "
              + "; ".join(f.line() for f in v.failed), file=sys.stderr)
    if v.scope:
        print(f"fjr {command}: note: {v.scope}", file=sys.stderr)
    return v, stamp_of(v)
