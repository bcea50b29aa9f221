"""What the panel's sliders stand for: one scalar of a law's gains each, its range and scale.

No widgets here: :func:`slider_specs` turns a law's gains and a tuning study into a list
of :class:`SliderSpec` (the study's bounds and log flag where it tunes the gain, one decade
either side of the start value otherwise), and :func:`gains_with` puts slider values back
into the law's validated gains dataclass (eq. (28), (29), (52), (53) read them).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields

from fjr_symbolic.checks import API
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import GAIN_CLASSES, LawGains, LawName, law_gain_names
from fjr_symbolic.tune import Study

FREE_DECADES = 1.0
"""A gain the study does not tune gets a log slider over this many decades either side of its value [-]."""


@dataclass(frozen=True)
class SliderSpec:
    """One slider: one scalar of a law's gains (one joint's entry of a per-joint gain)."""

    key: str
    """Slider name: ``"KH"`` for a scalar gain, ``"Kp[1]"`` for joint 1 of a per-joint gain."""
    gain: str
    """The gain's name in the law's gains class (e.g. ``"Kp"``)."""
    joint: int | None
    """Joint index, 0-based, for a per-joint gain; ``None`` for a scalar gain [-]."""
    lower: float
    """Smallest value of the slider [gain's unit], > 0."""
    upper: float
    """Largest value of the slider [gain's unit], > lower."""
    log: bool
    """True: the slider moves in log10 of the gain (as the study searches it)."""
    from_study: bool
    """True if the range is the study's bounds, False if it is the free default range."""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.lower) and math.isfinite(self.upper) and 0 < self.lower < self.upper):
            raise FJRInputError(API, f"slider.{self.key}", f"needs 0 < lower < upper, got {self.lower}, {self.upper}")
        if self.joint is not None and self.joint < 0:
            raise FJRInputError(API, f"slider.{self.key}", f"joint must be >= 0, got {self.joint}")

    def widened(self, value: float) -> SliderSpec:
        """The same slider with its range grown (by a factor 2 past the value) to contain ``value``."""
        lo = min(self.lower, value / 2) if value < self.lower else self.lower
        hi = max(self.upper, value * 2) if value > self.upper else self.upper
        return SliderSpec(self.key, self.gain, self.joint, lo, hi, self.log, self.from_study)


def slider_keys(law: LawName | str, n: int) -> tuple[tuple[str, str, int | None], ...]:
    """(key, gain, joint) of every continuous gain of ``law`` for ``n`` joints.

    ``newton_tol`` and the integer ``newton_max_iter`` are settings of Newton (11), not
    gains of the law, and get no slider (they keep the start value).
    """
    cls = GAIN_CLASSES[LawName(law)]
    out: list[tuple[str, str, int | None]] = []
    for name in law_gain_names(law):
        if name in cls.VECTOR:
            out.extend((f"{name}[{i + 1}]", name, i) for i in range(n))
        elif name != "newton_max_iter":
            out.append((name, name, None))
    return tuple(out)


def value_of(gains: LawGains, gain: str, joint: int | None) -> float:
    """One scalar of a gains dataclass."""
    v = getattr(gains, gain)
    return float(v if joint is None else v[joint])


def slider_specs(law: LawName | str, gains: LawGains, study: Study | None = None) -> tuple[SliderSpec, ...]:
    """The sliders of ``law``'s gains, ranged by ``study`` where it tunes the gain.

    Parameters
    ----------
    law : LawName or str
    gains : LawGains
        Start gains of ``law`` (the slider ranges are widened to contain them).
    study : Study, optional
        A study of the same law and number of joints; its :class:`~fjr_symbolic.tune.GainBounds`
        give the range and the log flag.  Gains it does not tune (or no study): a log
        slider over :data:`FREE_DECADES` decades either side of the start value.
    """
    law = LawName(law)
    bounds = {}
    if study is not None and study.law is law and study.n == gains.n:
        bounds = {b.name: b for b in study.tune}
    specs = []
    for key, gain, joint in slider_keys(law, gains.n):
        value = value_of(gains, gain, joint)
        b = bounds.get(gain)
        if b is not None:
            spec = SliderSpec(key, gain, joint, b.lower[joint or 0], b.upper[joint or 0], b.log, True)
        else:
            f = 10.0 ** FREE_DECADES
            spec = SliderSpec(key, gain, joint, value / f, value * f, True, False)
        specs.append(spec.widened(value))
    return tuple(specs)


def gains_with(base: LawGains, values: Mapping[str, float]) -> LawGains:
    """``base`` with the slider values ``{key: value}`` put in (validated by the gains class).

    Raises
    ------
    FJRInputError
        For a key that is not a slider of the law, or a value the gains class refuses.
    """
    law = base.LAW
    law_name = base.law
    keys = {key: (gain, joint) for key, gain, joint in slider_keys(law, base.n)}
    kw = {f.name: getattr(base, f.name) for f in fields(base) if f.name != "source"}
    vectors = {name: list(kw[name]) for name in type(base).VECTOR}
    for key, value in values.items():
        if key not in keys:
            raise FJRInputError(API, key, f"is not a slider of {law_name} (sliders: {', '.join(keys)})")
        gain, joint = keys[key]
        if joint is None:
            kw[gain] = float(value)
        else:
            vectors[gain][joint] = float(value)
    kw.update({name: tuple(v) for name, v in vectors.items()})
    return type(base)(**kw)
