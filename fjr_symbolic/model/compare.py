"""Two robot files side by side (``fjr model --robot A --against B``): how far A's model is from B's.

The rigid part is compared over ``count`` configurations drawn uniformly, with a seeded
generator, from ``[-pi, pi]`` per joint (inside a URDF joint's limits where it has finite ones),
by the largest relative errors

.. math::

    e_M = \\max_j \\frac{\\lVert M_A(q_j) - M_B(q_j) \\rVert_F}{\\lVert M_B(q_j) \\rVert_F},
    \\qquad
    e_g = \\frac{\\max_j \\lVert g_A(q_j) - g_B(q_j) \\rVert_2}{\\max_j \\lVert g_B(q_j) \\rVert_2}

(``M`` the link inertia matrix and ``g = dU_g/dq`` the gravity torque of the plant (1); ``g``
relative to its largest value over the samples, since ``g(q)`` passes through 0).  The drives are
compared per joint: ``K``, ``J``, the four frictions, the torque limit and the gear ratio, each
with ``|a - b| / |b|`` (0 when both are 0).  B is the reference (e.g. the true or the prior file).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.functions import named_function
from fjr_symbolic.model.build import build_model
from fjr_symbolic.robot import Robot, UrdfRobotDescription, chain_joint_limits

DRIVE_COMPARED = ("stiffness", "motor_inertia", "motor_viscous", "motor_coulomb", "link_viscous", "link_coulomb",
                  "torque_limit", "gear_ratio")
"""The per-joint fields compared (robot-file names)."""
DEFAULT_SAMPLES = 256
"""Configurations sampled by default [-]."""
DEFAULT_SEED = 0
"""Seed of the sampled configurations by default."""


@dataclass(frozen=True)
class FieldComparison:
    """One per-joint field of A and B."""

    name: str
    """Robot-file field name (e.g. ``motor_inertia``)."""
    a: tuple[float, ...]
    """A's values per joint [the field's unit]."""
    b: tuple[float, ...]
    """B's values per joint [the field's unit]."""

    @property
    def relative(self) -> tuple[float, ...]:
        """``|a - b| / |b|`` per joint [-] (0 when equal, inf when only b is 0)."""
        return tuple(_rel(x, y) for x, y in zip(self.a, self.b))


@dataclass(frozen=True)
class RobotComparison:
    """The comparison of robot A with reference B (module docstring)."""

    a: str
    """A's name (and file)."""
    b: str
    """B's name (and file)."""
    samples: int
    """Number of sampled configurations [-]."""
    seed: int
    """Seed of the sampled configurations."""
    mass_matrix: float
    """e_M: max relative Frobenius error of M(q) [-]."""
    gravity: float
    """e_g: max error of g(q) relative to B's largest ``|g(q)|`` over the samples [-]."""
    fields: tuple[FieldComparison, ...]
    """The drive fields per joint."""

    def __post_init__(self) -> None:
        if self.samples < 1:
            raise FJRInputError("<api>", "samples", f"must be >= 1, got {self.samples}")

    def to_dict(self) -> dict[str, object]:
        """A JSON-ready dict (joints 1-based in lists: entry i is joint i + 1)."""
        return {"a": self.a, "b": self.b, "samples": self.samples, "seed": self.seed,
                "sampling": "q uniform in [-pi, pi] per joint (URDF: within finite joint limits)",
                "max_rel_error": {"M": self.mass_matrix, "g": self.gravity},
                "joints": {f.name: {"a": list(f.a), "b": list(f.b), "rel": [_json(r) for r in f.relative]}
                           for f in self.fields}}

    def lines(self) -> list[str]:
        """The comparison as text lines."""
        out = [f"robot        {self.a}", f"against      {self.b}",
               f"sampled      {self.samples} configurations q uniform in [-pi, pi] per joint, seed {self.seed}",
               f"M(q)         max relative error {self.mass_matrix:.3e} (Frobenius, per q)",
               f"g(q)         max relative error {self.gravity:.3e} (relative to max_q |g_B(q)|)",
               "per joint    A / B (relative difference)"]
        for f in self.fields:
            cells = [f"{x:.6g} / {y:.6g} ({r:.2e})" for x, y, r in zip(f.a, f.b, f.relative)]
            out.append(f"  {f.name:<14}" + "; ".join(f"joint {i}: {c}" for i, c in enumerate(cells, start=1)))
        return out


def _rel(a: float, b: float) -> float:
    if a == b:
        return 0.0
    return abs(a - b) / abs(b) if b != 0 and math.isfinite(b) else math.inf


def _json(x: float) -> float | str:
    return x if math.isfinite(x) else "inf"


def sample_configurations(robot: Robot, count: int = DEFAULT_SAMPLES, seed: int = DEFAULT_SEED) -> np.ndarray:
    """``count`` configurations, shape (count, n) [rad], uniform in [-pi, pi] (URDF: clipped box of its limits)."""
    lo, hi = np.full(robot.n, -np.pi), np.full(robot.n, np.pi)
    if isinstance(robot, UrdfRobotDescription):
        lim = chain_joint_limits(robot)
        lo = np.maximum(lo, [x.lower for x in lim])
        hi = np.minimum(hi, [x.upper for x in lim])
    return np.random.default_rng(seed).uniform(lo, hi, size=(count, robot.n))


def compare_robots(a: Robot, b: Robot, count: int = DEFAULT_SAMPLES, seed: int = DEFAULT_SEED,
                   against: str = "--against") -> RobotComparison:
    """Compare robot ``a`` with the reference ``b`` (module docstring).

    Raises
    ------
    FJRInputError
        When the robots have different numbers of joints (naming ``against``'s file).
    """
    if a.n != b.n:
        raise FJRInputError(b.source, against, f"has {b.n} joints, the robot has {a.n}")
    if count < 1:
        raise FJRInputError("<api>", "count", f"must be >= 1, got {count}")
    qs = sample_configurations(b, count, seed)
    Ma, ga = _mg(a, qs)
    Mb, gb = _mg(b, qs)
    e_m = float(np.max(np.linalg.norm(Ma - Mb, axis=(0, 1)) / np.linalg.norm(Mb, axis=(0, 1))))
    scale = float(np.max(np.linalg.norm(gb, axis=0)))
    dg = float(np.max(np.linalg.norm(ga - gb, axis=0)))
    e_g = dg / scale if scale > 0 else (0.0 if dg == 0 else math.inf)
    fields = tuple(FieldComparison(k, tuple(float(x) for x in a.vector(k)), tuple(float(x) for x in b.vector(k)))
                   for k in DRIVE_COMPARED)
    return RobotComparison(a=f"{a.name} ({a.source})", b=f"{b.name} ({b.source})", samples=count, seed=seed,
                           mass_matrix=e_m, gravity=e_g, fields=fields)


def _mg(robot: Robot, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``M(q_j)`` stacked as (n, n, count) and ``g(q_j)`` as (n, count) [kg m^2, Nm] for the rows of ``qs``."""
    model = build_model(robot)
    fn = named_function("fjr_compare_mg", {"q": model.q}, {"M": ca.reshape(model.M, -1, 1), "g": model.g})
    out = fn.map(qs.shape[0])(qs.T)
    n, count = robot.n, qs.shape[0]
    return np.asarray(out[0], dtype=float).reshape(n, n, count, order="F"), np.asarray(out[1], dtype=float)
