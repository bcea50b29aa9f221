"""The paper's experiment (section 5) in simulation: the four laws beside Tables 1-3, and any other law beside them.

The paper's numbers come from hardware whose M(q), J and friction are unknown: the
simulation is compared for the ordering and the qualitative picture, not the digits.
:func:`run_comparison` runs the laws (the paper's four by default, or any list of laws: the
practitioners' five, a user's law file), :func:`format_tables` prints the paper's values beside
the simulated ones ("-" for a law the paper did not run), :func:`format_side_by_side` every law's
indexes and slowest mode side by side, :func:`write_plots` draws the counterparts of Figs. 2-9
(q1, q2, tau_m1, tau_m2 for both cases, every law on one axis each, q_d marked).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from types import MappingProxyType
from typing import cast

from fjr_symbolic.gains import GainSet, LawName
from fjr_symbolic.laws import LawLike, law_key, law_name, law_spec
from fjr_symbolic.metrics import RunMetrics
from fjr_symbolic.robot import Robot
from fjr_symbolic.sim.scenario import Case, Scenario
from fjr_symbolic.sim.simulator import SimResult, Simulator

LAW_ORDER = (LawName.EGC, LawName.PID, LawName.PBC, LawName.PBC_LSE)
"""Row order of the paper's tables."""

PAPER_TABLES: MappingProxyType[str, dict[LawName, dict[str, float]]] = MappingProxyType({
    "table1": {  # case 1, joint 1
        LawName.EGC: {"amp": 0.167, "e_ss": 0.011, "t_s": 1.917, "overshoot_pct": 40.577},
        LawName.PID: {"amp": 0.102, "e_ss": 0.007, "t_s": 2.410, "overshoot_pct": 37.437},
        LawName.PBC: {"amp": 0.014, "e_ss": 0.004, "t_s": 0.706, "overshoot_pct": 2.181},
        LawName.PBC_LSE: {"amp": 0.004, "e_ss": 0.001, "t_s": 0.472, "overshoot_pct": 0.005},
    },
    "table2": {  # case 1, joint 2
        LawName.EGC: {"amp": 0.025, "e_ss": 0.006, "t_s": 0.444, "overshoot_pct": 5.870},
        LawName.PID: {"amp": 0.019, "e_ss": 0.004, "t_s": 0.444, "overshoot_pct": 2.579},
        LawName.PBC: {"amp": 0.008, "e_ss": 0.002, "t_s": 0.242, "overshoot_pct": 1.594},
        LawName.PBC_LSE: {"amp": 0.002, "e_ss": 0.001, "t_s": 0.425, "overshoot_pct": 0.004},
    },
    "table3": {  # case 2, joint 1
        LawName.EGC: {"amp": 0.120, "e_ss": 0.022, "overshoot_pct": 30.622},
        LawName.PID: {"amp": 0.147, "e_ss": 0.022, "overshoot_pct": 40.193},
        LawName.PBC: {"amp": 0.028, "e_ss": 0.004, "overshoot_pct": 6.040},
        LawName.PBC_LSE: {"amp": 0.003, "e_ss": 0.001, "overshoot_pct": 0.005},
    },
})
"""Tables 1-3 of the paper (hardware): Amp, e_q [rad], t_s [s], mu [%]."""

TABLES = (("table1", Case.NOMINAL, 0, "Table 1 - case 1 (nominal), joint 1"),
          ("table2", Case.NOMINAL, 1, "Table 2 - case 1 (nominal), joint 2"),
          ("table3", Case.DISTURBANCE, 0, "Table 3 - case 2 (disturbance), joint 1"),
          (None, Case.DISTURBANCE, 1, "Case 2 (disturbance), joint 2 (no table in the paper)"))

_COLUMNS = (("amp", "Amp [rad]", "{:.3f}"), ("e_ss", "e_q [rad]", "{:.4f}"), ("t_s", "t_s [s]", "{:.3f}"),
            ("overshoot_pct", "mu [%]", "{:.3f}"))


def _fmt(value: float | None, pattern: str) -> str:
    if value is None:
        return "-"
    return pattern.format(value) if math.isfinite(value) else "never"


def format_tables(metrics: dict[Case, dict[LawName | str, RunMetrics]]) -> str:
    """The paper's tables: for each index the paper's hardware value ("paper") beside the simulated one ("sim"),
    one row per law of ``metrics`` (the paper's value is "-" for a law the paper did not run)."""
    out = []
    for key, case, joint, title in TABLES:
        if case not in metrics or joint >= len(next(iter(metrics[case].values())).joints):
            continue
        cols = [c for c in _COLUMNS if key is None or c[0] in PAPER_TABLES[key][LawName.EGC]]
        out.append(title)
        if key:
            head = f"{'law':9s}" + "".join(f" | {label + ' paper':>16s} {'sim':>9s}" for _, label, _ in cols)
        else:
            head = f"{'law':9s}" + "".join(f" | {label + ' sim':>16s}" for _, label, _ in cols)
        out.append(head)
        out.append("-" * len(head))
        for law in metrics[case]:
            sim = metrics[case][law].joints[joint]
            row = f"{law_name(law):9s}"
            for name, _, pattern in cols:
                value = _fmt(getattr(sim, name), pattern)
                if key:
                    paper = cast(dict, PAPER_TABLES[key]).get(law, {}).get(name)
                    row += f" | {_fmt(paper, pattern):>16s} {value:>9s}"
                else:
                    row += f" | {value:>16s}"
            out.append(row)
        out.append("")
    return "\n".join(out)


INDEXES = (("amp", "Amp"), ("e_ss", "e_q"), ("t_s", "t_s"), ("overshoot_pct", "mu"))
"""The paper's indexes (metrics field, the paper's name); smaller is better for each."""


def ordering(values: Mapping[LawName, float]) -> str:
    """The laws from the smallest value to the largest, e.g. ``"pbc_lse < pbc < pid < egc"`` (``=`` for a tie)."""
    laws = sorted(values, key=lambda law: (values[law], LAW_ORDER.index(law)))
    out = laws[0].value
    for a, b in zip(laws, laws[1:]):
        out += (" = " if values[a] == values[b] else " < ") + b.value
    return out


def pairs_as_on_hardware(paper: Mapping[LawName, float], sim: Mapping[LawName, float]) -> tuple[int, int]:
    """How many pairs of laws the simulation orders as the hardware does, of the pairs the hardware orders
    (a tie on the hardware orders nothing)."""
    laws = list(paper)
    same = ordered = 0
    for i, a in enumerate(laws):
        for b in laws[i + 1:]:
            if paper[a] == paper[b]:
                continue
            ordered += 1
            same += (paper[a] < paper[b]) == (sim[a] < sim[b])
    return same, ordered


def orderings(metrics: dict[Case, dict[LawName | str, RunMetrics]]) -> list[dict[str, object]]:
    """Per table of the paper and index: the hardware's ordering of the four laws, the simulation's, and the
    pairs ordered alike (:func:`ordering`, :func:`pairs_as_on_hardware`); empty for a run without all four."""
    out: list[dict[str, object]] = []
    for key, case, joint, _ in TABLES:
        if key is None or case not in metrics or not all(law in metrics[case] for law in LAW_ORDER):
            continue
        for name, label in INDEXES:
            if name not in PAPER_TABLES[key][LawName.EGC]:
                continue
            paper = {law: PAPER_TABLES[key][law][name] for law in LAW_ORDER}
            sim = {law: float(getattr(metrics[case][law].joints[joint], name)) for law in LAW_ORDER}
            same, of = pairs_as_on_hardware(paper, sim)
            out.append({"table": key, "index": label, "paper": ordering(paper), "sim": ordering(sim),
                        "pairs_as_on_hardware": same, "pairs": of})
    return out


def format_orderings(metrics: dict[Case, dict[LawName | str, RunMetrics]]) -> str:
    """:func:`orderings` as a text table (the laws from the smallest index to the largest)."""
    rows = orderings(metrics)
    lines = ["Orderings, smallest first: the paper's hardware beside the simulation",
             f"{'table':7s} {'index':5s} | {'paper':32s} | {'sim':32s} | pairs as on the hardware"]
    lines += [f"{r['table']:7s} {r['index']:5s} | {r['paper']:32s} | {r['sim']:32s} | "
              f"{r['pairs_as_on_hardware']} of {r['pairs']}" for r in rows]
    return "\n".join(lines) + "\n"


def table3_changes(metrics: dict[Case, dict[LawName | str, RunMetrics]],
                   joint: int = 0) -> dict[LawName, tuple[float, float]]:
    """Per law of the paper's four in ``metrics``: (simulated, paper) change of joint 1's Amp from case 1 to
    case 2 [rad] (``Table 3 - Table 1`` on the hardware)."""
    out = {}
    for law in (x for x in LAW_ORDER if x in metrics[Case.NOMINAL] and x in metrics[Case.DISTURBANCE]):
        sim = metrics[Case.DISTURBANCE][law].joints[joint].amp - metrics[Case.NOMINAL][law].joints[joint].amp
        out[law] = (sim, PAPER_TABLES["table3"][law]["amp"] - PAPER_TABLES["table1"][law]["amp"])
    return out


def disturbance_fidelity(changes: dict[LawName, tuple[float, float]]) -> tuple[float, int]:
    """How well a disturbance reproduces Table 3's joint-1 changes: (sum over the laws of
    ``|simulated - paper|`` change of Amp [rad], number of laws whose change has the paper's sign)."""
    err = sum(abs(s - p) for s, p in changes.values())
    signs = sum(1 for s, p in changes.values() if math.copysign(1, s) == math.copysign(1, p))
    return float(err), signs


def format_changes(changes: dict[LawName, tuple[float, float]], label: str) -> str:
    """One table of :func:`table3_changes` with its :func:`disturbance_fidelity`."""
    err, signs = disturbance_fidelity(changes)
    lines = [f"Joint 1 Amp change, case 2 - case 1 [rad] ({label}); paper = Table 3 - Table 1",
             f"{'law':9s} | {'paper':>8s} | {'sim':>8s}"]
    lines += [f"{law.value:9s} | {p:8.4f} | {s:8.4f}" for law, (s, p) in changes.items()]
    lines.append(f"sum |sim - paper| = {err:.4f} rad; sign as on the hardware for {signs} of {len(changes)} laws")
    return "\n".join(lines) + "\n"


def write_plots(results: dict[Case, dict[LawName | str, SimResult]], directory: Path) -> list[Path]:
    """Per case: q1, q2, tau_m1, tau_m2 (every law of ``results`` each, q_d dashed); and one grid figure."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    directory.mkdir(parents=True, exist_ok=True)
    written = []
    cases = list(results)
    n = next(iter(results[cases[0]].values())).q.shape[0]
    signals = [("q", j) for j in range(min(n, 2))] + [("tau", j) for j in range(min(n, 2))]
    grid, gaxes = plt.subplots(len(cases), len(signals), figsize=(4.2 * len(signals), 3.3 * len(cases)),
                               squeeze=False)
    for ci, case in enumerate(cases):
        number = 1 if case is Case.NOMINAL else 2
        for si, (kind, j) in enumerate(signals):
            fig, ax = plt.subplots(figsize=(6.4, 4))
            for axis in (ax, gaxes[ci][si]):
                for law, r in results[case].items():
                    y = r.q[j] if kind == "q" else r.tau[j]
                    axis.plot(r.t, y, lw=0.9 if kind == "q" else 0.6, label=law_name(law))
                if kind == "q":
                    axis.axhline(next(iter(results[case].values())).qd[j], color="k", ls="--", lw=0.8, label="q_d")
                axis.set_xlabel("t [s]")
                axis.set_ylabel(f"q{j + 1} [rad]" if kind == "q" else f"tau_m{j + 1} [Nm]")
                axis.set_title(f"case {number} ({case.value}): {'q' if kind == 'q' else 'tau_m'}{j + 1}")
                axis.grid(alpha=0.3)
                axis.legend(fontsize=7, loc="best")
            fig.tight_layout()
            path = directory / f"case{number}_{kind}{j + 1}.png"
            fig.savefig(path, dpi=110)
            plt.close(fig)
            written.append(path)
    grid.tight_layout()
    path = directory / "comparison.png"
    grid.savefig(path, dpi=90)
    plt.close(grid)
    written.append(path)
    return written


def run_comparison(robot: Robot, gains: GainSet, scenario_for: Callable[[Case], Scenario],
                   cases: Sequence[Case] = (Case.NOMINAL, Case.DISTURBANCE), backend: str = "auto",
                   laws: Sequence[LawLike] = LAW_ORDER,
                   ) -> tuple[dict[Case, dict[LawName | str, SimResult]], dict[Case, dict[LawName | str, RunMetrics]]]:
    """Simulate the laws on each case; returns the runs and their indexes, keyed by
    :func:`~fjr_symbolic.laws.law_key` (a :class:`LawName`, or a user law's name).

    Parameters
    ----------
    robot : RobotDescription or UrdfRobotDescription
    gains : GainSet
        Must hold every law's gains for ``robot.n`` joints.
    scenario_for : callable
        The scenario of each case (set point, duration, dt, sensors, disturbance).
    cases : sequence of Case
    backend : str
        Simulator backend (``"auto"``, ``"compiled"``, ``"interpreted"``).
    laws : sequence of LawSpec or names
        The laws, in table order (default: the paper's four, :data:`LAW_ORDER`).
    """
    specs = [law_spec(law) for law in laws]
    law_gains = {s.name: gains.for_law(s.name, robot.n) for s in specs}
    results = {case: {law_key(s): Simulator(robot, s, scenario_for(case), backend=backend).run(law_gains[s.name])
                      for s in specs} for case in cases}
    metrics = {case: {law: r.metrics() for law, r in per.items()} for case, per in results.items()}
    return results, metrics
