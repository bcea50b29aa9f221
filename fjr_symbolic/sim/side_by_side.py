"""Every law beside the others: the tables and the plain-words reading of ``fjr compare --laws ... --json F``.

The input is the comparison's JSON document (what ``fjr compare --json`` writes, so that the
docs' table can be regenerated from the committed file and a test can keep them equal)::

    {"nominal": {law: {"joints": [{"amp", "e_ss", "t_s", "overshoot_pct", "peak_torque"}, ...],
                        "effort", "saturated_fraction"}},
     "disturbance": {...}, "modes": {law: [{"name", "rate", "damping"}, ...]}, ...}

:func:`side_by_side_markdown` renders one Markdown table per case (each cell ``joint 1 / joint 2
/ ...``) and one of the slowest modes; :func:`plain_words` ranks the laws on each index (the
worst joint of each law counts) and says, for one law (PBC-LSE by default), where it is best and
where it is not, and who is.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

CASES = (("nominal", "Case 1 (nominal step)"), ("disturbance", "Case 2 (step with the disturbance)"))
"""The cases of a comparison document and their headings."""

INDEXES = (("amp", "Amp [mrad]", 1e3, "{:.2f}"), ("e_ss", "e_ss [mrad]", 1e3, "{:.2f}"),
           ("t_s", "t_s [s]", 1.0, "{:.3f}"), ("overshoot_pct", "overshoot [%]", 1.0, "{:.2f}"),
           ("peak_torque", "peak torque [Nm]", 1.0, "{:.2f}"))
"""Per-joint columns: key, heading, scale, format."""

WORDS = {"amp": "the smallest residual vibration (Amp)", "e_ss": "the smallest static error (e_ss)",
         "t_s": "the shortest settling time (t_s)", "overshoot_pct": "the smallest overshoot",
         "peak_torque": "the smallest peak torque", "effort": "the smallest control effort",
         "saturated_fraction": "the least time at the torque limit", "rate": "the fastest-decaying slowest mode"}
"""How :func:`plain_words` names each index."""


def _cell(values: Sequence[float | None], scale: float, pattern: str) -> str:
    return " / ".join("never" if v is None else pattern.format(v * scale) for v in values)


def _worst(law_doc: Mapping, key: str) -> float:
    """The law's worst joint on a per-joint index (``None``, i.e. never settled, is infinite)."""
    vals = [j[key] for j in law_doc["joints"]]
    return max(math.inf if v is None else float(v) for v in vals)


def side_by_side_markdown(doc: Mapping, titles: Mapping[str, str] | None = None) -> str:
    """The Markdown tables of a comparison document (module docstring), laws in the document's order."""
    out = []
    for case, heading in CASES:
        if case not in doc:
            continue
        laws = list(doc[case])
        out += [f"**{heading}**", "", "| law | " + " | ".join(h for _, h, _, _ in INDEXES)
                + " | effort [Nm^2 s] | at the torque limit [%] |",
                "|---" * (len(INDEXES) + 3) + "|"]
        for law in laws:
            d = doc[case][law]
            cells = [_cell([j[k] for j in d["joints"]], scale, pat) for k, _, scale, pat in INDEXES]
            tail = f" | {d['effort']:.3g} | {100 * d['saturated_fraction']:.2f} |"
            out.append(f"| {law} | " + " | ".join(cells) + tail)
        out.append("")
    modes = doc.get("modes", {})
    if modes:
        out += ["**Slowest modes of each law's sampled loop, linearised at its equilibrium** (local; viscous "
                "friction only, exact state)", "", "| law | slowest mode | decay rate [1/s] | damping [-] | "
                "second mode | decay rate [1/s] |", "|---|---|---|---|---|---|"]
        for law, ms in modes.items():
            cells = []
            for m in list(ms[:2]) + [None] * (2 - len(ms[:2])):
                cells += (["-", "-", "-"] if m is None else
                          [m["name"], "inf" if m["rate"] is None else f"{m['rate']:.4g}", f"{m['damping']:.3f}"])
            del cells[-1]
            out.append(f"| {law} | " + " | ".join(cells) + " |")
        out.append("")
    if titles:
        out += ["Laws: " + "; ".join(f"`{k}` {v}" for k, v in titles.items() if k in doc.get("nominal", titles)), ""]
    return "\n".join(out).rstrip() + "\n"


def _ranking(doc: Mapping, case: str, key: str) -> list[tuple[str, float]]:
    """Laws by one index, best first (per-joint indexes by their worst joint)."""
    rows = []
    for law, d in doc[case].items():
        if key in ("effort", "saturated_fraction"):
            rows.append((law, float(d[key])))
        else:
            rows.append((law, _worst(d, key)))
    return sorted(rows, key=lambda r: r[1])


def plain_words(doc: Mapping, focus: str = "pbc_lse") -> list[str]:
    """What the comparison says in words: per case, the best law on each index and where ``focus`` ranks;
    then the slowest modes; then, for ``focus``, where it wins and where it does not.

    Laws with exactly equal values (e.g. several without residual vibration, Amp = 0) share a rank
    (competition ranking: 1, 1, 3, ...); a first place shared is said so ("tied with ...")."""
    lines: list[str] = []
    wins: list[tuple[str, str]] = []
    losses: list[tuple[str, str]] = []
    for case, heading in CASES:
        if case not in doc or focus not in doc[case]:
            continue
        n_laws = len(doc[case])
        for key in ("amp", "e_ss", "t_s", "overshoot_pct", "peak_torque", "saturated_fraction"):
            ranking = dict(_ranking(doc, case, key))
            low = min(ranking.values())
            best = [law for law, v in ranking.items() if v == low]          # exact ties share the first place
            rank = 1 + sum(v < ranking[focus] for v in ranking.values())    # competition ranking: ties share a rank
            what = f"{WORDS[key]} in {heading.split(' (')[0].lower()}"
            others = [law for law in best if law != focus]
            if rank == 1:
                wins.append((what + (f" (tied with {', '.join(others)})" if others else ""), focus))
            else:
                losses.append((what, ", ".join(best)))
            tie = f" (tied, {len(best)} laws)" if len(best) > 1 else ""
            lines.append(f"{heading}: {WORDS[key]}: {', '.join(best)}{tie}; {focus} ranks {rank} of {n_laws}.")
    modes = doc.get("modes", {})
    if focus in modes and modes[focus]:
        rates = sorted(((law, ms[0]["rate"] if ms and ms[0]["rate"] is not None else math.inf)
                        for law, ms in modes.items()), key=lambda r: -r[1])
        rank = 1 + sum(r > dict(rates)[focus] for _, r in rates)
        lines.append(f"Linearised loop: {WORDS['rate']}: {rates[0][0]} ({rates[0][1]:.3g} 1/s); {focus}'s slowest "
                     f"mode decays at {dict(rates)[focus]:.3g} 1/s, rank {rank} of {len(rates)}.")
        (wins if rank == 1 else losses).append((WORDS["rate"] + " of the linearised loop", rates[0][0]))
    lines.append(f"Where {focus} is best: " + ("; ".join(w for w, _ in wins) if wins else "nowhere") + ".")
    lines.append("Where it is not: " + ("; ".join(f"{w} ({b})" for w, b in losses) if losses else "nowhere") + ".")
    return lines
