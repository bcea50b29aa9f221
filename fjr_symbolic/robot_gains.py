"""Gains for any arm: the paper's gains carried to a robot by the units of each gain.

The paper gives hand-tuned gains for its 2-joint arm only.  For another arm the workbench
derives a starting point from the robot instead of padding the paper's lists: each joint i of
the robot is matched with a joint r(i) of the paper's arm (the base joint with the paper's
joint 1, every further joint with the paper's joint 2, the outer joint) and each gain is
scaled by three per-joint ratios, robot over paper,

.. math::

    k_i = \\frac{K_i}{K_{r(i)}}, \\qquad m_i = \\frac{J_i + M_{ii}(0)}{J_{r(i)} + M_{r(i)r(i)}(0)},
    \\qquad t_i = \\frac{T_i}{T_{r(i)}},

stiffness, inertia (motor and link, at q = 0) and torque (``T_i`` the torque limit; for an
unbounded joint ``K_i T_{r(i)} / K_{r(i)}``, so ``t_i = k_i``), raised to the powers that the
gain's unit asks for (:data:`SCALING`): a stiffness [Nm/rad] scales with ``k``, a time [s]
with ``sqrt(m / k)`` (the joint's period), a damping [Nm s/rad] with ``sqrt(k m)``, a torque
[Nm] with ``t``, ``rho`` [Nm s^3/rad^3] with ``t (m / k)^{3/2}``, an integral gain
[Nm/(rad s)] with ``k sqrt(k / m)``.  The scalar ``K_H`` [1/J] of PBC-LSE scales with the
inverse of the arm's torque scale, ``sum_i T_{r(i)} / sum_i T_i``.  ``newton_tol`` [rad] and
``newton_max_iter`` are kept.  Every gain is rounded to 3 significant digits.

On the paper's arm every ratio is 1 and the derived gains are the paper's; on another arm they
are a dimensionally consistent guess to tune from (``fjr study init`` scales the search bounds
of the shipped study the same way), not a claim that they suit it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from types import MappingProxyType

import numpy as np

from fjr_symbolic.functions import named_function
from fjr_symbolic.gains import GAIN_CLASSES, GainSet, LawGains, LawName, default_gains
from fjr_symbolic.model import build_model
from fjr_symbolic.robot import Robot, RobotDescription, load_robot

Exponents = tuple[float, float, float]
"""Powers of the stiffness, inertia and torque ratios (k, m, t) a per-joint gain scales with."""

SCALING: Mapping[LawName, Mapping[str, Exponents]] = MappingProxyType({
    LawName.PBC_LSE: MappingProxyType({"Kp": (1.0, 0.0, 0.0), "Kd": (0.5, 0.5, 0.0), "S": (-0.5, 0.5, 0.0),
                                       "Gamma": (0.0, 0.0, 1.0), "Km": (0.5, 0.5, 0.0), "rho": (-1.5, 1.5, 1.0)}),
    LawName.PBC: MappingProxyType({"Kp": (1.0, 0.0, 0.0), "Kd": (0.5, 0.5, 0.0), "S": (-0.5, 0.5, 0.0),
                                   "Gamma": (0.0, 0.0, 1.0), "Km": (0.5, 0.5, 0.0)}),
    LawName.EGC: MappingProxyType({"Kp": (1.0, 0.0, 0.0), "Kd": (0.5, 0.5, 0.0)}),
    LawName.PID: MappingProxyType({"Kp": (1.0, 0.0, 0.0), "Ki": (1.5, -0.5, 0.0), "Kd": (0.5, 0.5, 0.0)}),
    LawName.PD_CGC: MappingProxyType({"Kp": (1.0, 0.0, 0.0), "Kd": (0.5, 0.5, 0.0)}),
    LawName.PD_OGC: MappingProxyType({"Kp": (1.0, 0.0, 0.0), "Kd": (0.5, 0.5, 0.0)}),
    LawName.PD_QBAR: MappingProxyType({"Kp": (1.0, 0.0, 0.0), "Kd": (0.5, 0.5, 0.0)}),
})
"""Law -> per-joint gain -> the powers of (k, m, t) of its unit (module docstring)."""

INVERSE_TORQUE_SCALARS = ("KH",)
"""Scalar gains that scale with the inverse of the arm's torque scale (``K_H`` [1/J])."""

DIGITS = 3
"""Significant digits of a derived gain."""

DERIVED_SOURCE = "<the paper's gains scaled to the robot>"
"""The ``source`` of derived gains (named by error messages and by the commands that use them)."""


@dataclass(frozen=True)
class JointScales:
    """The ratios of a robot's joints to the matching joints of the paper's arm (module docstring)."""

    reference: tuple[int, ...]
    """r(i): the paper's joint (1-based) each joint is matched with."""
    stiffness: np.ndarray
    """k_i = K_i / K_r(i) [-]."""
    inertia: np.ndarray
    """m_i = (J_i + M_ii(0)) / (J_r(i) + M_r(i)r(i)(0)) [-]."""
    torque: np.ndarray
    """t_i = T_i / T_r(i) [-] (T the torque limit, K T_r / K_r for an unbounded joint)."""
    torque_sum: float
    """sum_i T_r(i) / sum_i T_i [-]: the factor of the scalar K_H."""

    def factor(self, exponents: Exponents) -> np.ndarray:
        """``k^a m^b t^c`` per joint for ``exponents = (a, b, c)``."""
        a, b, c = exponents
        return self.stiffness ** a * self.inertia ** b * self.torque ** c


def joint_inertia(robot: Robot) -> np.ndarray:
    """``J_i + M_ii(0)`` [kg m^2]: what motor i moves when the spring is stiff, at q = 0."""
    model = build_model(robot)
    M = named_function("fjr_mass_matrix", {"q": model.q}, {"M": model.M})(q=np.zeros(robot.n))["M"]
    return robot.vector("motor_inertia") + np.diag(np.array(M, dtype=float))


def torque_scale(robot: Robot) -> np.ndarray:
    """``T_i`` [Nm]: the torque limit, or for an unbounded joint ``K_i`` times the paper's limit over stiffness
    of its matching joint."""
    limits, K = robot.vector("torque_limit"), robot.vector("stiffness")
    ref = load_robot(None)
    r = reference_joints(robot.n)
    ratio = ref.vector("torque_limit")[r] / ref.vector("stiffness")[r]
    return np.where(np.isfinite(limits), limits, K * ratio)


def reference_joints(n: int) -> np.ndarray:
    """r(i) - 1: the paper's joint each of ``n`` joints is matched with (0 for the base, 1 for the others)."""
    return np.minimum(np.arange(n), 1)


def joint_scales(robot: Robot) -> JointScales:
    """The ratios of ``robot`` to the paper's arm (the built-in robot)."""
    ref = load_robot(None)
    r = reference_joints(robot.n)
    t_robot, t_ref = torque_scale(robot), torque_scale(ref)[r]
    return JointScales(reference=tuple(int(x) + 1 for x in r),
                       stiffness=robot.vector("stiffness") / ref.vector("stiffness")[r],
                       inertia=joint_inertia(robot) / joint_inertia(ref)[r],
                       torque=t_robot / t_ref, torque_sum=float(np.sum(t_ref) / np.sum(t_robot)))


def significant(x: float, digits: int = DIGITS) -> float:
    """``x`` rounded to ``digits`` significant digits."""
    if x == 0 or not math.isfinite(x):
        return x
    return round(x, digits - 1 - int(math.floor(math.log10(abs(x)))))


def scale_gains(gains: LawGains, scales: JointScales) -> LawGains:
    """The paper's gains of one law (2 joints) carried to the joints of ``scales``."""
    law = LawName(gains.LAW)
    rules = SCALING[law]
    r = np.asarray(scales.reference) - 1
    kw: dict[str, object] = {f.name: getattr(gains, f.name) for f in fields(gains) if f.name != "source"}
    for name in gains.VECTOR:
        base = np.asarray(getattr(gains, name), dtype=float)[r]
        kw[name] = tuple(significant(float(v)) for v in base * scales.factor(rules[name]))
    for name in INVERSE_TORQUE_SCALARS:
        if name in kw:
            kw[name] = significant(float(getattr(gains, name)) * scales.torque_sum)
    return GAIN_CLASSES[law](**kw, source=DERIVED_SOURCE)  # type: ignore[call-arg]



def derived_gains(robot: Robot) -> GainSet:
    """Default gains for ``robot``: the paper's four laws and the practitioners' PD laws (whose starting
    gains are the paper's EGC gains) scaled by :func:`joint_scales`; ``torque_fb`` and ``lqr`` keep
    :func:`~fjr_symbolic.gains.default_gains` (LQR's weights are per state, torque_fb's gains are not
    scaled here).

    Returns
    -------
    GainSet
        For the paper's own arm, exactly :func:`~fjr_symbolic.gains.default_gains` (the paper's gains).
    """
    if is_paper_arm(robot):
        return default_gains(2)
    base = default_gains(2)
    scales = joint_scales(robot)
    rest = default_gains(robot.n)
    return replace(rest, source=DERIVED_SOURCE).with_gains(
        *(scale_gains(base.for_law(law), scales) for law in SCALING))


def is_paper_arm(robot: Robot) -> bool:
    """Whether ``robot`` is the paper's arm, the built-in robot (its derived gains are the paper's)."""
    builtin = load_robot(None)
    return isinstance(robot, RobotDescription) and robot.joints == builtin.joints and robot.gravity == builtin.gravity


def describe_scales(robot: Robot) -> list[str]:
    """One line per joint: the paper's joint it is matched with and the three ratios (for reports)."""
    s = joint_scales(robot)
    return [f"joint {i + 1} <- paper joint {s.reference[i]}: stiffness x{s.stiffness[i]:.3g}, "
            f"inertia x{s.inertia[i]:.3g}, torque x{s.torque[i]:.3g}" for i in range(robot.n)]
