"""`fjr compare --ablation` and the JSON (issue 10): what the energy feedback buys; and (issue 23) the
docs' comparison page against a run of the command: the simulated columns of Tables 1-3, the orderings
beside the paper's (from ``tests/data/paper_tables.toml``, not from the simulation) and the ablation
table, each figure at about twice the precision it is printed with."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import pytest
from docs_figures import markdown_table, number, page, printed_tolerance
from repo_paths import DATA

from fjr_symbolic.cli import main
from fjr_symbolic.gains import LawName
from fjr_symbolic.sim import LAW_ORDER, PAPER_TABLES, ordering, pairs_as_on_hardware

pytestmark = pytest.mark.slow  # one full `fjr compare --json` run (about 10 s)

LABELS = ("pbc_lse @ own gains", "pbc_lse @ own, K_H, rho -> 0", "pbc @ pbc_lse proxy gains", "pbc @ own gains",
          "egc @ own gains", "pid @ own gains")


@pytest.fixture(scope="module")
def doc(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """The README's run: `fjr compare --json F` (4 s, both cases, encoders, the paper's gains)."""
    out = tmp_path_factory.mktemp("compare") / "c.json"
    assert main(["compare", "--json", str(out)]) == 0
    return json.loads(Path(out).read_text())


def _row(doc: dict, label: str, case: str = "nominal") -> dict:
    return next(r for r in doc["ablation"] if r["label"] == label and r["case"] == case)


def test_json_layout(doc: dict) -> None:
    assert {"nominal", "disturbance", "modes", "ablation"} <= set(doc)
    assert set(doc["modes"]) == {"egc", "pid", "pbc", "pbc_lse"}
    for modes in doc["modes"].values():
        assert modes and all(set(m) == {"name", "rate", "damping"} for m in modes)
        rates = [m["rate"] for m in modes if m["rate"] is not None]
        assert rates == sorted(rates)
    assert [r["label"] for r in doc["ablation"] if r["case"] == "nominal"] == list(LABELS)
    for r in doc["ablation"]:
        assert {"label", "law", "gains", "joints"} <= set(r) and len(r["joints"]) == 2
    proxy = _row(doc, "pbc @ pbc_lse proxy gains")
    lse = _row(doc, "pbc_lse @ own gains")
    assert proxy["law"] == "pbc" and all(proxy["gains"][k] == lse["gains"][k] for k in ("Kp", "Kd", "S", "Gamma", "Km"))
    assert _row(doc, "pbc_lse @ own, K_H, rho -> 0")["gains"]["KH"] == pytest.approx(1e-9)


def test_gains_and_structure_finding(doc: dict) -> None:
    """The page's finding: with PBC-LSE's own proxy gains PBC beats PBC-LSE in case 1 (joint 1 Amp and mu,
    joint 2 mu), is about equal on joint 1 in case 2, and PBC-LSE has the smaller case-2 joint-2 Amp but the
    larger overshoot there: the gap of the paper's gain sets is mostly the gains, but the structure counts."""
    pbc, lse = _row(doc, "pbc @ pbc_lse proxy gains"), _row(doc, "pbc_lse @ own gains")
    assert pbc["joints"][0]["amp"] < lse["joints"][0]["amp"]
    assert pbc["joints"][0]["overshoot_pct"] < lse["joints"][0]["overshoot_pct"]
    assert pbc["joints"][1]["overshoot_pct"] < lse["joints"][1]["overshoot_pct"]
    pbc2, lse2 = _row(doc, "pbc @ pbc_lse proxy gains", "disturbance"), _row(doc, "pbc_lse @ own gains", "disturbance")
    assert lse2["joints"][1]["amp"] < 0.5 * pbc2["joints"][1]["amp"]              # the structure helps here
    assert lse2["joints"][1]["overshoot_pct"] > 2 * pbc2["joints"][1]["overshoot_pct"]   # and hurts here
    assert lse2["joints"][0]["amp"] == pytest.approx(pbc2["joints"][0]["amp"], rel=0.1)
    own = _row(doc, "pbc @ own gains")
    assert lse["joints"][0]["amp"] < 0.3 * own["joints"][0]["amp"]                # the paper's gain sets


def test_energy_feedback_helps_at_large_amplitude_not_the_link_mode(doc: dict) -> None:
    lse, bare = _row(doc, "pbc_lse @ own gains"), _row(doc, "pbc_lse @ own, K_H, rho -> 0")
    assert bare["joints"][0]["amp"] > 2 * lse["joints"][0]["amp"]          # removing K_H, rho hurts the step
    for a, b in zip(lse["modes"], bare["modes"]):                          # but the linear modes are the same
        assert a["rate"] == pytest.approx(b["rate"], rel=1e-6)
    slow = doc["modes"]["pbc_lse"][0]
    assert slow["name"].startswith("link") and slow["damping"] < 0.01      # the link mode: lightly damped
    pbc_proxy = _row(doc, "pbc @ pbc_lse proxy gains")["modes"][0]
    assert pbc_proxy["name"].startswith("link") and pbc_proxy["rate"] > 10 * slow["rate"]


PAPER = tomllib.loads((DATA / "paper_tables.toml").read_text())
"""The paper's Tables 1-3, transcribed from PAPER.md independently of the package."""
FIELDS = {"amp": "amp", "e_q": "e_ss", "t_s": "t_s", "mu": "overshoot_pct"}
"""Data file's index name -> the metrics field."""
SIM_TABLES = {"Table 1 (case 1, joint 1)": ("table1", "nominal", 0), "Table 2 (case 1, joint 2)": ("table2", "nominal", 1),
              "Table 3 (case 2, joint 1)": ("table3", "disturbance", 0)}
LAWS = {"EGC": "egc", "PID": "pid", "PBC": "pbc", "PBC-LSE": "pbc_lse"}


def test_package_tables_are_the_papers() -> None:
    """The package's transcription of Tables 1-3 equals the test data file's (transcribed apart)."""
    for table, rows in PAPER.items():
        for law, values in rows.items():
            assert PAPER_TABLES[table][LawName(law)] == {FIELDS[k]: v for k, v in values.items()}
        assert set(PAPER_TABLES[table]) == set(LAW_ORDER)


def test_papers_orderings() -> None:
    """The hardware's orderings, from the data file alone (issue 23: Amp of Table 1 is PBC-LSE < PBC < PID < EGC)."""
    amp = {LawName(law): v["amp"] for law, v in PAPER["table1"].items()}
    assert ordering(amp) == "pbc_lse < pbc < pid < egc"
    ts = {LawName(law): v["t_s"] for law, v in PAPER["table2"].items()}
    assert ordering(ts) == "pbc < pbc_lse < egc = pid"
    assert pairs_as_on_hardware(amp, amp) == (6, 6) and pairs_as_on_hardware(ts, ts) == (5, 5)


def test_docs_tables_1_3_are_the_paper_and_this_run(doc: dict) -> None:
    text = page("comparison/simulation.md")
    for title, (table, case, joint) in SIM_TABLES.items():
        rows = markdown_table(text, title)
        assert [r[0] for r in rows] == list(LAWS)
        header = next(line for line in text.splitlines() if line.startswith("| " + title))
        cols = [c.strip() for c in header.strip("|").split("|")][1:]
        for r in rows:
            law = LAWS[r[0]]
            for head, cell in zip(cols, r[1:]):
                index, who = head.split()
                index = {"Amp": "amp"}.get(index, index)
                if who == "paper":
                    assert number(cell) == PAPER[table][law][index], (title, law, head)
                else:
                    sim = doc[case][law]["joints"][joint][FIELDS[index]]
                    assert sim == pytest.approx(number(cell), abs=printed_tolerance(cell)), (title, law, head)


def test_docs_orderings_are_the_paper_and_this_run(doc: dict) -> None:
    """Each row of the page's ordering table: the paper's column from the data file, the simulation's and the
    count of pairs from this run."""
    rows = markdown_table(page("comparison/simulation.md"), "table, index")
    assert len(rows) == len(doc["orderings"]) == 11
    for (label, paper, sim, pairs), got in zip(rows, doc["orderings"]):
        table, index = label.replace("Table ", "table").split(", ")
        assert (table, index) == (got["table"], got["index"])
        hardware = {LawName(law): v[{"Amp": "amp"}.get(index, index)] for law, v in PAPER[table].items()}
        assert paper == ordering(hardware) == got["paper"]
        assert sim == got["sim"]
        assert pairs == f"{got['pairs_as_on_hardware']} of {got['pairs']}"


ABLATION = {"PBC-LSE, own gains": "pbc_lse @ own gains", "PBC-LSE, own gains, K_H, rho -> 0": "pbc_lse @ own, K_H, rho -> 0",
            "PBC with PBC-LSE's proxy gains": "pbc @ pbc_lse proxy gains", "PBC, own gains": "pbc @ own gains",
            "EGC, own gains": "egc @ own gains", "PID, own gains": "pid @ own gains"}


def test_docs_ablation_table_is_this_run(doc: dict) -> None:
    rows = markdown_table(page("comparison/simulation.md"), "variant | case")
    assert len(rows) == 12
    for variant, case, amp1, mu1, amp2, mu2, mode in rows:
        got = _row(doc, ABLATION[variant], {"1": "nominal", "2": "disturbance"}[case])
        for cell, j, key in ((amp1, 0, "amp"), (mu1, 0, "overshoot_pct"), (amp2, 1, "amp"), (mu2, 1, "overshoot_pct")):
            assert got["joints"][j][key] == pytest.approx(number(cell), abs=printed_tolerance(cell)), (variant, case, key)
        if mode:
            parts = [p.strip() for p in mode.split(",")]
            slow = got["modes"][0]
            assert slow["name"] == parts[0], variant
            rate = next(p for p in parts if p.endswith("1/s"))
            assert slow["rate"] == pytest.approx(number(rate), abs=printed_tolerance(rate)), variant
