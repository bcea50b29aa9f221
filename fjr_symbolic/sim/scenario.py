"""What one closed-loop run is: the case, set point, horizon, control period, disturbance.

A :class:`Scenario` is only data (frozen, validated); :mod:`fjr_symbolic.sim.closed_loop`
turns it, with a robot and a law, into the one-tick step function.  Fields split in two:

* *structural* fields change the generated code (number of ticks, RK4 substeps, proxy
  scheme, ideal sensors, Newton cap, EGC's state source): a new compile (cached on disk);
* *numeric* fields are inputs of the compiled function (set point, initial position,
  control period, disturbance magnitude/start/duration, velocity filter): changing them
  costs nothing.

The disturbance (case 2 of the paper, section 5) is the workbench's choice; the paper
says only "an external torque applied to the second link".  Three kinds
(:class:`Disturbance`), each switched on at ``disturbance_start`` for
``disturbance_duration`` seconds during the transient, on the ticks with
``start <= t_k < start + duration``.  With relative joint angles (link k's absolute angle
is ``q_1 + ... + q_k``) they enter the plant (1) as different generalised forces:

* ``joint`` (the default): a torque ``T = disturbance_torque`` [Nm] *across* joint k
  (``disturbance_joint``, default the last), acting on link k with its reaction on link
  k - 1, like an extra motor at that joint: the generalised force ``T e_k``, e.g. (0, T)
  for k = 2.  It reaches the other joints only through the inertia coupling M_12;
* ``couple``: an external couple ``T`` on link k (a pure moment from outside the arm, e.g.
  a hand twisting the link), with no reaction on the arm: by virtual work
  ``T (dq_1 + ... + dq_k)``, the generalised force ``T`` on joints 1..k, e.g. (T, T) for
  k = 2 (tested against the push model: a force pair on the link gives the same);
* ``force``: a Cartesian push ``F = disturbance_force`` [N] (x horizontal, y up) at a point
  of the last link (``disturbance_point``, a fraction of its length), entering as
  ``J_p(q)^T F`` with ``J_p`` the Jacobian of that point, evaluated along the motion inside
  the RK4 steps; it loads every joint, as a hand pushing link 2 does.

The ``couple`` and ``force`` kinds need a planar chain.  Which reproduces the paper's
Table 3 changes of joint 1 (case 2 minus case 1) best is measured by
:func:`fjr_symbolic.sim.compare.disturbance_fidelity` (the docs' comparison page, tested).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import Enum
from typing import Any

import numpy as np

from fjr_symbolic.checks import API, enum_value, integer, is_finite, number, vector
from fjr_symbolic.defaults import CONTROL_PERIOD, SIM_NEWTON_CAP
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import LawName
from fjr_symbolic.laws import LAWS, LawLike, law_spec
from fjr_symbolic.laws.common import ProxyScheme


class Case(str, Enum):
    """The two experiments of the paper, section 5."""

    NOMINAL = "nominal"
    """Case 1: a set-point step, no external torque."""
    DISTURBANCE = "disturbance"
    """Case 2: the same step with an external torque on the last link during the transient."""


class Disturbance(str, Enum):
    """Kind of external load in the disturbance case (module docstring)."""

    FORCE = "force"
    """A Cartesian push at a point of the last link, J_p(q)^T F."""
    JOINT = "joint"
    """A torque across joint k, between links k - 1 and k: the generalised force T e_k."""
    COUPLE = "couple"
    """An external couple on link k: the generalised force T on joints 1..k (relative angles)."""


DEFAULT_SUBSTEPS: tuple[tuple[LawName, int], ...] = tuple((LawName(k), s.substeps) for k, s in LAWS.items())
"""RK4 substeps per 1 ms control tick by law (:attr:`fjr_symbolic.laws.LawSpec.substeps`), chosen so that
max |q - q_ref| <= 1e-6 rad over the paper's runs with the paper's gains (and the practitioners' laws with
their starting gains), q_ref from 64 substeps (measured in ``tests/sim/test_sim_accuracy.py`` and
``benchmarks/bench_sim.py``).  The error is set by the fast transients right after the step (largest
near t = 0.07 s); PBC-LSE's smooth start needs the fewest.  A user law sets its own (``SUBSTEPS``)."""


@dataclass(frozen=True)
class Scenario:
    """One closed-loop run of the firmware-rate simulation.

    Raises
    ------
    FJRInputError
        For a non-positive duration/dt, a duration shorter than one tick, a negative
        disturbance window or filter constant, a wrong-length vector, a non-finite value.
    """

    qd: tuple[float, ...]
    """Constant set point q_d [rad], one entry per joint."""
    name: str = ""
    """Label in tables and plots (a study's ``[[scenario]]`` name; empty for a one-off run)."""
    case: Case = Case.NOMINAL
    """Nominal step or step with the external torque."""
    q0: tuple[float, ...] | None = None
    """Initial link (and motor) position [rad]; ``None`` means q = theta = 0.  The arm starts at rest."""
    duration: float = 4.0
    """Simulated time [s]; the run has ``round(duration / dt)`` periods and ``ticks = that + 1`` samples."""
    dt: float = CONTROL_PERIOD
    """Control period [s] (zero-order hold of the torque over each period)."""
    disturbance: Disturbance = Disturbance.JOINT
    """Kind of external load in the disturbance case: a torque across a joint, a couple on a link or a push
    on the last link (module docstring)."""
    disturbance_torque: float = 1.0
    """``joint`` kind: the torque across ``disturbance_joint``; ``couple`` kind: the couple on link
    ``disturbance_joint`` [Nm] (the workbench's choice)."""
    disturbance_force: tuple[float, ...] = (5.0, 0.0)
    """``force`` kind: the push (F_x horizontal, F_y up) [N] (the workbench's choice: a firm 5 N
    horizontal push, chosen before any run was looked at)."""
    disturbance_point: float = 1.0
    """``force`` kind: where the push acts, as a fraction of the last link's length from its joint [-]."""
    disturbance_start: float = 0.3
    """When the external torque is switched on [s] (during the transient)."""
    disturbance_duration: float = 0.1
    """How long it stays on [s]."""
    disturbance_joint: int | None = None
    """``joint`` kind: the joint k (1-based) the torque acts across; ``couple`` kind: the link k the couple
    acts on; ``None`` = the last (the paper's "second link")."""
    scheme: ProxyScheme = ProxyScheme.EXPLICIT
    """Discretisation of the proxy relation (24): explicit (25) or backward Euler resolved by sat."""
    ideal_sensors: bool = False
    """True: the controller sees the exact state.  False: encoder quantisation and
    backward-difference velocities, if the robot has a ``[sensors]`` table."""
    velocity_filter: float | None = None
    """Time constant of the first-order low-pass on the differenced velocities [s]; 0 = none;
    ``None`` = the robot's (``[sensors] velocity_filter``, 0 if absent)."""
    substeps: int | None = None
    """Fixed RK4 steps of the plant (1) per control period [-]; ``None`` = the law's
    default (:data:`DEFAULT_SUBSTEPS`), scaled up with dt for periods above 1 ms."""
    newton_cap: int = SIM_NEWTON_CAP
    """Unrolled Newton (11) iterations in the compiled controller; the gains' ``newton_max_iter``
    (an input) applies at most this many [-].  Warm-started from the last tick, the paper's
    stopping rule (step < newton_tol) ends after 1-2 iterations, so 3 gives the same run
    as 5 (tested) at lower cost."""
    egc_exact_state: bool = True
    """EGC (52) needs q'' and q''' from exact model knowledge and the full state: it reads the
    true plant state (not the encoders) when True, as the paper assumes."""
    source: str = API
    """Where the scenario came from (for error messages)."""

    def __post_init__(self) -> None:
        src = self.source
        if not isinstance(self.name, str):
            raise FJRInputError(src, "name", f"must be a string, got {self.name!r}")
        object.__setattr__(self, "case", enum_value(Case, self.case, src, "case"))
        object.__setattr__(self, "scheme", enum_value(ProxyScheme, self.scheme, src, "scheme"))
        object.__setattr__(self, "disturbance", enum_value(Disturbance, self.disturbance, src, "disturbance"))
        object.__setattr__(self, "disturbance_force", vector(self.disturbance_force, src, "disturbance_force", 2))
        number(self.disturbance_point, src, "disturbance_point", 0.0, hi=1.0)
        qd = vector(self.qd, src, "qd")
        object.__setattr__(self, "qd", qd)
        if self.q0 is not None:
            object.__setattr__(self, "q0", vector(self.q0, src, "q0", len(qd)))
        for name in ("duration", "dt"):
            v = getattr(self, name)
            if not is_finite(v) or v <= 0:
                raise FJRInputError(src, name, f"must be a finite number > 0 s, got {v!r}")
        if self.dt > self.duration:
            raise FJRInputError(src, "dt", f"control period {self.dt} s is longer than the duration {self.duration} s")
        if self.duration / self.dt > 10_000_000:
            raise FJRInputError(src, "duration", f"{self.duration / self.dt:.3g} ticks is too many (max 1e7)")
        for name in ("disturbance_torque", "disturbance_start", "disturbance_duration", "velocity_filter"):
            v = getattr(self, name)
            if v is None and name == "velocity_filter":
                continue
            if not is_finite(v):
                raise FJRInputError(src, name, f"must be a finite number, got {v!r}")
            if name != "disturbance_torque" and v < 0:
                raise FJRInputError(src, name, f"must be >= 0, got {v!r}")
        if self.substeps is not None:
            integer(self.substeps, src, "substeps", 1, 1000)
        integer(self.newton_cap, src, "newton_cap", 1, 1000)
        j = self.disturbance_joint
        if j is not None and (isinstance(j, bool) or not isinstance(j, int) or not 1 <= j <= len(qd)):
            raise FJRInputError(src, "disturbance_joint", f"must be a joint number in 1..{len(qd)}, got {j!r}")

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.qd)

    @property
    def periods(self) -> int:
        """Control periods in the run, ``round(duration / dt)``."""
        return max(1, int(round(self.duration / self.dt)))

    @property
    def ticks(self) -> int:
        """Samples in the record: one per tick, t = 0 ... periods * dt inclusive."""
        return self.periods + 1

    def substeps_for(self, law: LawLike) -> int:
        """RK4 substeps per tick for ``law``: the field, or the law's default scaled with dt / 1 ms."""
        if self.substeps is not None:
            return self.substeps
        base = law_spec(law).substeps
        return max(base, int(math.ceil(base * self.dt / CONTROL_PERIOD - 1e-9)))

    def q0_array(self) -> np.ndarray:
        """Initial position as an array [rad]."""
        return np.zeros(self.n) if self.q0 is None else np.asarray(self.q0, dtype=float)

    def disturbance_vector(self) -> np.ndarray:
        """The generalised force per joint while a ``joint`` or ``couple`` disturbance is on [Nm] (zeros
        otherwise): ``T e_k`` for a torque across joint k, ``T`` on joints 1..k for a couple on link k."""
        out = np.zeros(self.n)
        k = self.disturbance_joint or self.n
        if self.case is Case.DISTURBANCE and self.disturbance is Disturbance.JOINT:
            out[k - 1] = self.disturbance_torque
        elif self.case is Case.DISTURBANCE and self.disturbance is Disturbance.COUPLE:
            out[:k] = self.disturbance_torque
        return out

    def push_vector(self) -> np.ndarray:
        """``(F_x, F_y, point)`` of a ``force`` disturbance [N, N, -] (zero force otherwise)."""
        on = self.case is Case.DISTURBANCE and self.disturbance is Disturbance.FORCE
        force = np.asarray(self.disturbance_force, dtype=float) if on else np.zeros(2)
        return np.concatenate([force, [self.disturbance_point]])

    def disturbance_input(self) -> np.ndarray:
        """The simulator's ``disturbance`` input, shape (n + 5,): the joint torque per joint [Nm], the
        start [s] and the length [s] of the pulse, then the push F_x, F_y [N] and its point on the last
        link [fraction of its length].  In the nominal case torque and force are zero."""
        return np.concatenate([self.disturbance_vector(), [self.disturbance_start, self.disturbance_duration],
                               self.push_vector()])

    def disturbance_label(self, robot_n: int) -> str:
        """One phrase for tables and headers, e.g. ``1 Nm across joint 2 (between links 1 and 2)``,
        ``1 Nm couple on link 2``, ``push (5, 0) N at the end of link 2``."""
        k = self.disturbance_joint or robot_n
        if self.disturbance is Disturbance.JOINT:
            between = "the base and link 1" if k == 1 else f"links {k - 1} and {k}"
            return f"{self.disturbance_torque:g} Nm across joint {k} (between {between})"
        if self.disturbance is Disturbance.COUPLE:
            return f"{self.disturbance_torque:g} Nm couple on link {k}"
        fx, fy = self.disturbance_force
        where = "the end" if self.disturbance_point == 1.0 else f"{self.disturbance_point:g} of the length"
        return f"push ({fx:g}, {fy:g}) N at {where} of link {robot_n}"

    def with_(self, **changes: Any) -> Scenario:
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)
