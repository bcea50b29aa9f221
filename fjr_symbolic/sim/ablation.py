"""What the energy feedback of PBC-LSE buys: the law against PBC at the same proxy gains, without its energy terms.

Structurally PBC-LSE (29) is PBC (28) plus ``(K_H H - 1) K (q - q_bar) + u`` with the
link energy H of (30) and the energy-rate term u of (32).  H is quadratic in the
deviations from the equilibrium and u cubic, so near the equilibrium the energy terms are
of third order in the loop's equations and the linear modes do not see K_H or rho; a
difference between the two laws at *their own* gain sets (the paper's Tables 1-3) may
come from the gains, not from the structure.  :func:`ablation_variants` separates them:

* each law at its own gains (the paper's tables);
* PBC with PBC-LSE's proxy gains (Kp, Kd, S, Gamma, Km, the Newton settings): the
  structure without the energy terms, gains held;
* PBC-LSE with ``K_H -> 0`` and ``rho -> 0`` (both 1e-9, the gains must be positive): what
  is left of (29) is PBC plus ``-K (q - q_bar)``, which changes the proxy's equilibrium
  coupling, not the energy feedback.

:func:`run_ablation` simulates each variant on the requested cases and linearises it
(:func:`~fjr_symbolic.sim.modes.law_modes`); ``fjr compare --ablation`` prints
:func:`format_ablation` and writes :func:`ablation_json`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields
from typing import cast

from fjr_symbolic.gains import GainSet, LawGains, LawName, PBCGains, PBCLSEGains
from fjr_symbolic.metrics import RunMetrics
from fjr_symbolic.robot import Robot
from fjr_symbolic.sim.modes import Mode, law_modes
from fjr_symbolic.sim.scenario import Case, Scenario
from fjr_symbolic.sim.simulator import Simulator

VANISHING = 1e-9
"""The value standing for K_H -> 0 and rho -> 0 (the gain classes refuse 0) [1/J], [Nm s^3/rad^3]."""


@dataclass(frozen=True)
class Variant:
    """One row of the ablation: a law with a gain set."""

    label: str
    """Row label, e.g. ``"pbc @ pbc_lse proxy gains"``."""
    law: LawName
    """The control law."""
    gains: LawGains
    """Its gains (the law's gain dataclass)."""


@dataclass(frozen=True)
class AblationRow:
    """A variant's indexes on one case and its linear modes at the equilibrium."""

    variant: Variant
    """The law and gains."""
    case: Case
    """Which of the paper's cases."""
    metrics: RunMetrics
    """The paper's indexes per joint."""
    modes: tuple[Mode, ...]
    """Modes of the sampled loop, slowest first (:func:`~fjr_symbolic.sim.modes.law_modes`)."""


def ablation_variants(gains: GainSet, n: int) -> tuple[Variant, ...]:
    """The six rows: PBC-LSE own, PBC-LSE with K_H, rho -> 0, PBC at PBC-LSE's proxy gains, PBC, EGC, PID own."""
    lse = cast(PBCLSEGains, gains.for_law(LawName.PBC_LSE, n))
    proxy = PBCGains(Kp=lse.Kp, Kd=lse.Kd, S=lse.S, Gamma=lse.Gamma, Km=lse.Km, newton_tol=lse.newton_tol,
                     newton_max_iter=lse.newton_max_iter)
    bare = dataclasses.replace(lse, KH=VANISHING, rho=tuple([VANISHING] * n))
    own = {law: gains.for_law(law, n) for law in (LawName.PBC, LawName.EGC, LawName.PID)}
    return (Variant("pbc_lse @ own gains", LawName.PBC_LSE, lse),
            Variant("pbc_lse @ own, K_H, rho -> 0", LawName.PBC_LSE, bare),
            Variant("pbc @ pbc_lse proxy gains", LawName.PBC, proxy),
            Variant("pbc @ own gains", LawName.PBC, own[LawName.PBC]),
            Variant("egc @ own gains", LawName.EGC, own[LawName.EGC]),
            Variant("pid @ own gains", LawName.PID, own[LawName.PID]))


def run_ablation(robot: Robot, gains: GainSet, scenario_for: Callable[[Case], Scenario],
                 cases: Sequence[Case] = (Case.NOMINAL, Case.DISTURBANCE), backend: str = "auto",
                 ) -> list[AblationRow]:
    """Simulate and linearise every variant of :func:`ablation_variants` on each case."""
    rows = []
    for variant in ablation_variants(gains, robot.n):
        sc0 = scenario_for(cases[0])
        ms = law_modes(robot, variant.law, variant.gains, sc0.qd, sc0.dt)
        for case in cases:
            run = Simulator(robot, variant.law, scenario_for(case), backend=backend).run(variant.gains)
            rows.append(AblationRow(variant, case, run.metrics(), ms))
    return rows


def gains_dict(gains: LawGains) -> dict[str, object]:
    """The gain values by name (lists for per-joint gains), JSON-ready."""
    return {f.name: (list(v) if isinstance(v := getattr(gains, f.name), tuple) else v)
            for f in fields(gains) if f.name != "source"}


def mode_name(mode: Mode) -> str:
    """A mode's label: where it lives and its frequency, e.g. ``"link 1.747 Hz"`` or ``"motor (real)"``."""
    return f"{mode.dominant} {mode.frequency:.3f} Hz" if mode.frequency > 0 else f"{mode.dominant} (real)"


def modes_json(modes: Sequence[Mode]) -> list[dict[str, object]]:
    """``[{"name", "rate", "damping"}, ...]``, slowest first (rate = decay rate [1/s], ``None`` if infinite)."""
    return [{"name": mode_name(m), "rate": float(m.decay_rate) if math.isfinite(m.decay_rate) else None,
             "damping": float(m.damping)} for m in modes]


def ablation_json(rows: Sequence[AblationRow]) -> list[dict[str, object]]:
    """``[{"label", "law", "case", "gains", "joints": [per-joint indexes], "modes": [...]}, ...]``."""
    return [{"label": r.variant.label, "law": r.variant.law.value, "case": r.case.value,
             "gains": gains_dict(r.variant.gains), "joints": r.metrics.to_dict()["joints"],
             "modes": modes_json(r.modes[:4])} for r in rows]


def format_ablation(rows: Sequence[AblationRow]) -> str:
    """The ablation table: per variant and case, joint 1 and 2 Amp [rad] and mu [%], and the two
    slowest modes (where they live, frequency, decay rate [1/s], damping ratio)."""
    head = (f"{'variant':30s} | {'case':11s} | {'Amp1':>6s} {'mu1 %':>7s} | {'Amp2':>6s} {'mu2 %':>7s} | "
            f"{'slowest mode (rate 1/s, damping)':34s} | second slowest mode")
    out = [head, "-" * len(head)]
    for r in rows:
        j = r.metrics.joints
        j2 = f"{j[1].amp:6.3f} {j[1].overshoot_pct:7.2f}" if len(j) > 1 else f"{'-':>6s} {'-':>7s}"
        slow, second = r.modes[0], r.modes[min(1, len(r.modes) - 1)]
        out.append(f"{r.variant.label:30s} | {r.case.value:11s} | {j[0].amp:6.3f} {j[0].overshoot_pct:7.2f} | {j2} | "
                   f"{mode_name(slow) + f' ({slow.decay_rate:.3g}, {slow.damping:.3f})':34s} | "
                   f"{mode_name(second)} ({second.decay_rate:.3g}, {second.damping:.3f})")
    return "\n".join(out)
