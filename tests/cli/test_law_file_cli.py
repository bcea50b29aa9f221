"""The CLI with every law (issue 24): ``--law-file`` end to end as docs/guide/law-file.md shows it, ``fjr compare
--laws all``, ``fjr verify --law`` and ``fjr codegen --law`` for the practitioners' laws."""

from __future__ import annotations

import json

import pytest
from repo_paths import REPO

from fjr_symbolic.cli import main
from fjr_symbolic.gains import load_gains
from fjr_symbolic.laws import LAWS, law_registry

LAW = ["--law-file", str(REPO / "docs" / "examples" / "my_tomei.py")]
GAINS = ["--gains", str(REPO / "docs" / "examples" / "my_tomei_gains.toml")]
TINY = ["--study", str(REPO / "tuning" / "tiny_2dof.toml")]


@pytest.fixture(scope="module")
def tuned(tmp_path_factory) -> str:
    """``fjr tune`` of the user law (the docs' line, on the tiny study)."""
    out = tmp_path_factory.mktemp("lawfile") / "mine.toml"
    assert main(["tune", *LAW, *GAINS, *TINY, "--laws", "my_tomei", "--budget", "16", "--out", str(out),
                 "--workers", "1", "--quiet", "--no-plot"]) == 0
    return str(out)


def test_the_user_law_runs_through_every_command(tmp_path, tuned, model2, capsys):
    assert main(["simulate", *LAW, *GAINS, "--duration", "1", "--json", str(tmp_path / "s.json")]) == 0
    doc = json.loads((tmp_path / "s.json").read_text())
    assert doc["law"] == "my_tomei" and len(doc["joints"]) == 2
    assert main(["compare", *LAW, *GAINS, "--laws", "pd_cgc,my_tomei", "--case", "nominal", "--duration", "1",
                 "--json", str(tmp_path / "c.json")]) == 0
    cmp = json.loads((tmp_path / "c.json").read_text())
    assert cmp["nominal"]["my_tomei"] == cmp["nominal"]["pd_cgc"]        # the same law, run for run
    assert main(["verify", *LAW, *GAINS, "--samples", "200", "--json", str(tmp_path / "v.json")]) == 0
    ver = json.loads((tmp_path / "v.json").read_text())
    assert ver["law"] == "my_tomei" and ver["not_checked"] and ver["passed"]
    registry = law_registry(LAW[1:], model2)
    mine = load_gains(tuned, user=registry.gain_classes()).for_law("my_tomei")
    assert mine.Kp != (32.0, 28.0)                                        # tune changed the tuned gain
    assert main(["robustness", *LAW, "--gains", tuned, *TINY, "--count", "3", "--workers", "1"]) == 0
    out = tmp_path / "fw"
    assert main(["codegen", *LAW, "--gains", tuned, "--out", str(out), "--precision", "single"]) == 0
    header = (out / "fjr_controller.h").read_text()
    assert "my_tomei, Tomei (1991) PD" in header and "#define FJR_HAS_NEWTON 0" in header
    assert "my_tomei for nankai-2dof" in capsys.readouterr().out


@pytest.mark.needs_qemu
def test_the_user_law_on_the_emulated_board(tuned, capsys):
    assert main(["simulate", *LAW, "--gains", tuned, "--pil", "cortex-m4", "--duration", "0.5"]) == 0
    assert "match" in capsys.readouterr().out


def test_a_broken_law_file_is_the_documented_line(tmp_path, capsys):
    path = tmp_path / "my_law.py"
    path.write_text('GAINS = ("Kp",)\n\ndef law(model, s):\n    return model.g\n')
    assert main(["simulate", "--law-file", str(path)]) == 2
    line = capsys.readouterr().err.strip()
    documented = (REPO / "docs" / "guide" / "law-file.md").read_text().split("fjr simulate: error: my_law.py", 1)[1]
    assert line == f"fjr simulate: error: {path}" + documented.split("\n", 1)[0]


def test_compare_all_lists_every_law_with_indexes_and_modes(tmp_path, capsys):
    """Done when of issue 24: ``fjr compare --laws all --json F`` lists every law with indexes and modes."""
    path = tmp_path / "all.json"
    assert main(["compare", "--laws", "all", "--duration", "1", "--json", str(path)]) == 0
    doc = json.loads(path.read_text())
    for case in ("nominal", "disturbance"):
        assert list(doc[case]) == list(LAWS)
        assert all(len(d["joints"]) == 2 and d["joints"][0]["amp"] is not None for d in doc[case].values())
    assert list(doc["modes"]) == list(LAWS) and all(doc["modes"][k][0]["rate"] > 0 for k in LAWS)
    assert set(doc["laws"]) == set(LAWS) and doc["ablation"]
    out = capsys.readouterr().out
    assert "Beside what practitioners use" in out and "Where pbc_lse is best" in out


def test_compare_default_stays_the_papers_four(tmp_path):
    path = tmp_path / "four.json"
    assert main(["compare", "--case", "nominal", "--duration", "1", "--json", str(path)]) == 0
    assert list(json.loads(path.read_text())["nominal"]) == ["egc", "pid", "pbc", "pbc_lse"]


@pytest.mark.parametrize("law", ["pd_cgc", "pd_ogc", "pd_qbar", "torque_fb", "lqr"])
def test_verify_and_codegen_take_every_builtin_law(tmp_path, law, capsys):
    assert main(["verify", "--law", law, "--samples", "200"]) == 0
    assert main(["codegen", "--law", law, "--out", str(tmp_path / law)]) == 0
    assert (tmp_path / law / "fjr_controller.c").exists()
    assert f"{law} for nankai-2dof" in capsys.readouterr().out


def test_unknown_law_is_one_line(capsys):
    assert main(["simulate", "--law", "pdd"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown law 'pdd'" in err and "--law-file" in err

