"""The plain-words reading of a comparison (``fjr_symbolic.sim.plain_words``) on a hand-made document.

Three laws, two joints: the expected rankings are read off the figures below by hand, ties included
(two laws without residual vibration share the first place; a law that is not best is never called so).
"""

from __future__ import annotations

from fjr_symbolic.sim import plain_words, side_by_side_markdown


def _law(amp: tuple[float, float], e_ss: tuple[float, float], t_s: tuple[float | None, float | None],
         effort: float = 1.0) -> dict:
    joints = [{"amp": a, "e_ss": e, "t_s": t, "overshoot_pct": 1.0, "peak_torque": 2.0}
              for a, e, t in zip(amp, e_ss, t_s, strict=True)]
    return {"joints": joints, "effort": effort, "saturated_fraction": 0.0}


DOC = {"nominal": {"pbc_lse": _law((0.0, 0.0), (0.002, 0.001), (1.0, None)),
                   "pd_cgc": _law((0.0, 0.0), (0.001, 0.001), (0.5, 0.5)),
                   "lqr": _law((0.003, 0.0), (0.004, 0.0), (2.0, 0.7))},
       "modes": {"pbc_lse": [{"name": "link 1.7 Hz", "rate": 0.02, "damping": 0.002}],
                 "pd_cgc": [{"name": "link 1.7 Hz", "rate": 0.5, "damping": 0.05}],
                 "lqr": [{"name": "motor (real)", "rate": None, "damping": 1.0}]}}


def test_a_shared_first_place_is_a_tie_not_a_win() -> None:
    lines = plain_words(DOC)
    amp = next(line for line in lines if "(Amp)" in line)
    assert amp == "Case 1 (nominal step): the smallest residual vibration (Amp): pbc_lse, pd_cgc (tied, 2 laws); " \
                  "pbc_lse ranks 1 of 3."
    best = next(line for line in lines if line.startswith("Where pbc_lse is best:"))
    assert "the smallest residual vibration (Amp) in case 1 (tied with pd_cgc)" in best


def test_a_law_behind_another_is_not_best() -> None:
    lines = plain_words(DOC)
    e_ss = next(line for line in lines if "(e_ss)" in line)       # worst joints: pbc_lse 0.002, pd_cgc 0.001, lqr 0.004
    assert e_ss.endswith(": pd_cgc; pbc_lse ranks 2 of 3.")
    t_s = next(line for line in lines if "(t_s)" in line)         # pbc_lse never settles joint 2: last
    assert t_s.endswith(": pd_cgc; pbc_lse ranks 3 of 3.")
    rate = next(line for line in lines if line.startswith("Linearised loop"))   # lqr's infinite rate is fastest
    assert rate.startswith("Linearised loop: the fastest-decaying slowest mode: lqr (inf 1/s)") and "rank 3 of 3" in rate
    not_best = next(line for line in lines if line.startswith("Where it is not:"))
    assert "the smallest static error (e_ss) in case 1 (pd_cgc)" in not_best
    assert "the shortest settling time (t_s) in case 1 (pd_cgc)" in not_best


def test_the_table_cells_are_joint_by_joint_in_the_table_s_units() -> None:
    text = side_by_side_markdown(DOC)
    row = next(line for line in text.splitlines() if line.startswith("| lqr |"))
    assert row.startswith("| lqr | 3.00 / 0.00 | 4.00 / 0.00 | 2.000 / 0.700 |")    # mrad, mrad, s
    assert "| pbc_lse | 0.00 / 0.00 | 2.00 / 1.00 | 1.000 / never |" in text
