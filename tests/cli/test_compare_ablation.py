"""`fjr compare --ablation` and the JSON (issue 10): what the energy feedback buys, and the
orderings the README states, asserted from a run of the command."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from fjr_symbolic.cli import main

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


def test_gains_not_structure_finding(doc: dict) -> None:
    """Finding 1: with PBC-LSE's own proxy gains PBC beats PBC-LSE (Table 1 joint 1 Amp and mu, Table 2 mu)."""
    pbc, lse = _row(doc, "pbc @ pbc_lse proxy gains"), _row(doc, "pbc_lse @ own gains")
    assert pbc["joints"][0]["amp"] < lse["joints"][0]["amp"]
    assert pbc["joints"][0]["overshoot_pct"] < lse["joints"][0]["overshoot_pct"]
    assert pbc["joints"][1]["overshoot_pct"] < lse["joints"][1]["overshoot_pct"]


def test_energy_feedback_helps_at_large_amplitude_not_the_link_mode(doc: dict) -> None:
    lse, bare = _row(doc, "pbc_lse @ own gains"), _row(doc, "pbc_lse @ own, K_H, rho -> 0")
    assert bare["joints"][0]["amp"] > 2 * lse["joints"][0]["amp"]          # removing K_H, rho hurts the step
    for a, b in zip(lse["modes"], bare["modes"]):                          # but the linear modes are the same
        assert a["rate"] == pytest.approx(b["rate"], rel=1e-6)
    slow = doc["modes"]["pbc_lse"][0]
    assert slow["name"].startswith("link") and slow["damping"] < 0.01      # the link mode: lightly damped
    pbc_proxy = _row(doc, "pbc @ pbc_lse proxy gains")["modes"][0]
    assert pbc_proxy["name"].startswith("link") and pbc_proxy["rate"] > 10 * slow["rate"]


def test_readme_table_orderings(doc: dict) -> None:
    """The README's ordering of Table 1 (joint 1 Amp): pbc_lse < pbc < egc < pid, the paper's own gain sets."""
    amp = {law: doc["nominal"][law]["joints"][0]["amp"] for law in ("pbc_lse", "pbc", "egc", "pid")}
    assert amp["pbc_lse"] < amp["pbc"] < amp["egc"] < amp["pid"]
