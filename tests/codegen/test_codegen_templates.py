"""fjr codegen's template files and the fjr_params layout (C in template files, one parameter layout, the Newton cap default).

* The template move changed no byte: the committed ``codegen/`` directories are compared byte
  for byte in ``test_codegen.py::test_committed_codegen_is_up_to_date``; the outputs for the
  3-joint robot (PBC-LSE and PBC, double and single) and the 2-joint PBC, which are not
  committed, are pinned by digests of the files the pre-move generator wrote (commit 161e45f).
* The renderer refuses an unfilled placeholder; every template ships as package data.
* One layout feeds the header struct, the ctypes harness and the defaults; its units are the
  gain classes' units.
* The generation-time Newton cap follows the gains file unless given.
"""

from __future__ import annotations

import argparse
import ast
import ctypes
import dataclasses
import fnmatch
import hashlib
import re
import tomllib

import pytest
from repo_paths import REPO

from fjr_symbolic.cli import codegen_cmd, main
from fjr_symbolic.codegen import CodegenOptions, generate
from fjr_symbolic.codegen.layout import Check, ParamField, Source, param_layout
from fjr_symbolic.codegen.render import PLACEHOLDER, fill, render, template_names, template_text
from fjr_symbolic.defaults import NEWTON_CAP
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import GainSet, paper_gains
from fjr_symbolic.robot import builtin_robot_path, load_robot
from fjr_symbolic.target.host import param_fields, params_struct

ROOT = REPO

PRE_MOVE_DIGESTS = {
    (3, "pbc_lse", "double"): "fd3c7d8c11546070644d71341fac3019f9f55dbea73272858b1c074ee6fa8028",
    (3, "pbc_lse", "single"): "1bfa8696fcfe955783bbf3302533c0c656dba310ca9376ae2cd5706d8bf89b7e",
    (3, "pbc", "double"): "f00318912a79c566d3745cc47a0ba6aa48c43656a6c05709e74203251c8c5043",
    (3, "pbc", "single"): "f9688c83f23970167458727725f43c8f0fa4445efa943c875c61180cc370c7ef",
    (2, "pbc", "double"): "37baa4576608e2b348ffe4f0efa069026afcc2fcbef3269f65ac5e9754e3bd15",
    (2, "pbc", "single"): "57cf78a233bb9d06dfddbe356bf56145f1f86db52322cdceeceacf2ff066a8dc",
}
"""SHA-256 of ``name NUL bytes NUL`` over :data:`PRE_MOVE_FILES`, as written by the generator before the
templates moved to files (commit 161e45f; paper gains, q_d = (0.6, 0.5[, 0.4]), default cap 8), updated
deliberately for issue 25 (the verdict record's place in the header and README, the list of conditions the C
checks, the explicit proxy bound and the Newton certificate's premise in ``fjr_check_params``) and issue 24
(the header line ``#define FJR_HAS_NEWTON 1``: C for every law) and issue 21 (the generated README's build
section and the firmware's signal conventions, the CMake toolchain file named in CMakeLists.txt); each change
was checked by a diff of the generated files against issue 25's output.
After a deliberate change of the generated code, print the new digests with :func:`_digest`
and review the diff of the committed ``codegen/`` directories."""

PRE_MOVE_FILES = ("fjr_controller.h", "fjr_controller.c", "Makefile", "README.md")
"""The files the generator wrote before the move (``CMakeLists.txt`` came later, with the PIL work)."""


def _digest(files: dict[str, str]) -> str:
    h = hashlib.sha256()
    for name in PRE_MOVE_FILES:
        h.update(name.encode() + b"\0" + files[name].encode("utf-8") + b"\0")
    return h.hexdigest()


def _generate(n: int, law: str = "pbc_lse", precision: str = "double", gains: GainSet | None = None, **kw):
    robot = load_robot(builtin_robot_path("planar_3dof") if n == 3 else None)
    qd = tuple(round(0.6 - 0.1 * i, 10) for i in range(n))
    return generate(robot, gains or paper_gains(n), CodegenOptions(precision=precision, law=law, qd=qd, **kw))


# ---- byte identity with the pre-move generator ------------------------------------------------

@pytest.mark.parametrize("n, law, precision", sorted(PRE_MOVE_DIGESTS))
def test_output_is_byte_identical_to_the_pre_move_generator(n, law, precision):
    assert _digest(_generate(n, law, precision).files) == PRE_MOVE_DIGESTS[(n, law, precision)]


def test_digest_sees_a_one_byte_change():
    files = dict(_generate(3, "pbc").files)
    files["fjr_controller.c"] = files["fjr_controller.c"].replace("mn > 0", "mn >= 0", 1)
    assert _digest(files) != PRE_MOVE_DIGESTS[(3, "pbc", "double")]


# ---- the renderer and the template directory ---------------------------------------------------

def test_fill_substitutes_once_and_refuses_a_missing_value():
    assert fill("a @X@ b @Y@ @X@", {"X": "@Y@", "Y": "2", "UNUSED": "z"}) == "a @Y@ b 2 @Y@"  # one pass
    with pytest.raises(RuntimeError, match=r"without a value \['Y'\]"):
        fill("@X@ @Y@", {"X": "1"})
    with pytest.raises(RuntimeError, match="must be text"):
        fill("@X@", {"X": 1})
    assert fill("$@ make's automatic variable, a@b.c", {}) == "$@ make's automatic variable, a@b.c"


def test_unknown_template_is_named():
    with pytest.raises(FileNotFoundError, match="no template 'nope.in.c'"):
        render("nope.in.c", {})


def test_every_template_ships_as_package_data_and_is_used():
    """The template directory holds only templates that pyproject.toml's package-data patterns
    ship, and every one of them is rendered by the generator or the benchmark driver (target/host_measure.py)."""
    patterns = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"][
        "fjr_symbolic"]
    names = template_names()
    assert names == ["Makefile.in", "README.in.md", "array_helpers.in.c", "bench_harness.in.c", "fjr_controller.in.c",
                     "fjr_controller.in.h", "fjr_controller_direct.in.c", "fjr_controller_direct.in.h"]
    for name in names:
        assert any(fnmatch.fnmatch(f"codegen/c_templates/{name}", p) for p in patterns), name
    src = "".join(p.read_text() for d in ("codegen", "target") for p in (ROOT / "fjr_symbolic" / d).glob("*.py"))
    for name in names:
        assert f'"{name}"' in src, f"{name} is not rendered anywhere"


def test_no_placeholder_left_in_the_generated_files():
    for files in (_generate(2).files, _generate(3, "pbc", "single").files):
        for name, text in files.items():
            assert not PLACEHOLDER.search(text), name


def test_no_c_in_python_strings():
    """The wrapper, header, Makefile and README text live in c_templates/: the Python modules
    hold no C function bodies (a C function has ``) {`` or ``)\\n{``)."""
    for path in (ROOT / "fjr_symbolic" / "codegen").glob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str):
                assert not re.search(r"\)\s*\n?\{\s*\n", node.value), f"{path.name}: C text {node.value[:60]!r}"
    assert re.search(r"\)\s*\n?\{\s*\n", template_text("fjr_controller.in.c"))  # the check can fail


# ---- one layout: struct, harness, defaults, units ---------------------------------------------

def _struct_names(header: str) -> list[str]:
    body = re.search(r"typedef struct \{([^{}]*)\}\s*fjr_params;", re.sub(r"/\*.*?\*/", " ", header, flags=re.S))
    return re.findall(r"(\w+)(?:\[FJR_NJ\])?\s*[,;]", body.group(1))


@pytest.mark.parametrize("law", ["pbc_lse", "pbc"])
def test_layout_is_the_header_struct_and_the_ctypes_struct(law):
    g = _generate(2, law)
    layout = param_layout(law)
    assert _struct_names(g.files["fjr_controller.h"]) == list(layout.names)
    params = params_struct(law, 2, ctypes.c_float)
    assert [f[0] for f in params._fields_] == list(layout.names)
    assert dict(params._fields_)["newton_max_iter"] is ctypes.c_int
    assert dict(params._fields_)["Kp"] is ctypes.c_float * 2 and dict(params._fields_)["dt"] is ctypes.c_float
    assert [k for k, _ in param_fields(law, 2)] == list(layout.names)
    assert set(g.info.defaults) == set(layout.names)
    assert ("KH" in layout.names) == (law == "pbc_lse") and ("rho" in layout.names) == (law == "pbc_lse")


@pytest.mark.parametrize("law", ["pbc_lse", "pbc"])
def test_header_documents_every_layout_field(law):
    """The comment above fjr_params states each field's doc and unit as the layout has them."""
    hdr = _generate(2, law).files["fjr_controller.h"]
    comment = hdr[hdr.index("/* Run-time parameters."):hdr.index("typedef struct {")]
    layout = param_layout(law)
    for f in layout.fields:
        text = f.doc if f.unit == "-" else f"{f.doc} [{f.unit}]"
        assert re.search(rf"\*   {re.escape(f.name)}\s+{re.escape(text)}", comment) or (
            f.name == "dt" and f"dt  {text}" in comment), f.name
    assert "rho" not in comment or law == "pbc_lse"
    assert not re.search(r"\*   Kp\s+proxy-link stiffness \[Nm s/rad\]", comment)  # a wrong unit would not match


def _gain_units() -> dict[str, set[str]]:
    """Units in brackets of the gain classes' field docstrings in fjr_symbolic/gains/classes.py."""
    tree = ast.parse((ROOT / "fjr_symbolic" / "gains" / "classes.py").read_text())
    units: dict[str, set[str]] = {}
    for cls in (n for n in tree.body if isinstance(n, ast.ClassDef) and n.name in ("PBCLSEGains", "PBCGains")):
        for a, b in zip(cls.body, cls.body[1:]):
            if isinstance(a, ast.AnnAssign) and isinstance(b, ast.Expr) and isinstance(b.value, ast.Constant):
                m = re.search(r"\[([^\]]+)\]\.?\s*$", b.value.value)
                if m:
                    units.setdefault(a.target.id, set()).add(m.group(1))
    return units


def test_layout_units_are_the_gain_classes_units():
    units = _gain_units()
    layout = param_layout("pbc_lse")
    for f in layout.fields:
        if f.name in units:
            assert units[f.name] == {f.unit}, f.name
    assert {f.name for f in layout.gains} <= set(units)
    assert units["Kp"] != {"Nm s/rad"}  # the parse finds distinct units (the check can fail)


def test_layout_refuses_what_the_c_cannot_check(monkeypatch):
    with pytest.raises(ValueError, match="no C check"):
        ParamField("x", "int", True, "a count", "-", Check.ITER_RANGE, Source.OPTIONS)
    with pytest.raises(ValueError, match="no C check"):
        ParamField("x", "fjr_real", False, "a bound", "Nm", Check.POSITIVE_OR_INF, Source.ROBOT)
    from fjr_symbolic.codegen import layout
    monkeypatch.delitem(layout._GAIN_DOCS, "Km")
    with pytest.raises(KeyError, match="'Km' of pbc"):
        layout.param_layout("pbc")


def test_defaults_follow_the_layout_sources():
    g = _generate(3, "pbc_lse", newton_cap=None)
    gains, robot = paper_gains(3).pbc_lse, load_robot(builtin_robot_path("planar_3dof"))
    d = g.info.defaults
    assert d["Kp"] == tuple(float(x) for x in gains.Kp) and d["KH"] == (float(gains.KH),)
    assert d["newton_max_iter"] == (gains.newton_max_iter,) and isinstance(d["newton_max_iter"][0], int)
    assert d["torque_limit"] == tuple(float(x) for x in robot.vector("torque_limit"))
    assert d["qd"] == (0.6, 0.5, 0.4) and d["dt"] == (1e-3,)


# ---- the Newton cap follows the gains file ------------------------------------------------------

def _gains_with_iter(n: int, it: int) -> GainSet:
    g = paper_gains(n)
    return dataclasses.replace(g, pbc_lse=dataclasses.replace(g.pbc_lse, newton_max_iter=it),
                               pbc=dataclasses.replace(g.pbc, newton_max_iter=it))


@pytest.mark.parametrize("it, cap", [(5, NEWTON_CAP), (NEWTON_CAP, NEWTON_CAP), (12, 12)])
def test_default_cap_is_max_of_newton_cap_and_the_gains(it, cap):
    g = _generate(2, gains=_gains_with_iter(2, it))
    assert g.info.newton_cap == cap
    assert f"#define FJR_NEWTON_CAP {cap} " in g.files["fjr_controller.h"]
    assert f"p->newton_max_iter = {it};" in g.files["fjr_controller.c"]
    assert f"Worst case per tick: {cap} Newton iterations" in g.files["README.md"]


def test_explicit_cap_is_kept_and_too_small_is_refused():
    assert _generate(2, gains=_gains_with_iter(2, 12), newton_cap=20).info.newton_cap == 20
    assert _generate(2, newton_cap=5).info.newton_cap == 5  # exactly the gains' 5: accepted
    with pytest.raises(FJRInputError) as exc:
        _generate(2, gains=_gains_with_iter(2, 12), newton_cap=8)
    assert exc.value.field == "pbc_lse.newton_max_iter"
    assert "12 exceeds the generation-time Newton cap 8" in str(exc.value)


def _cli_args(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="fjr")
    codegen_cmd.register(parser.add_subparsers())
    return parser.parse_args(["codegen", *argv])


def test_cli_cap_follows_the_gains_file_and_refuses_a_small_explicit_cap(tmp_path, capsys):
    gains = tmp_path / "gains.toml"
    gains.write_text(_gains_with_iter(2, 12).to_toml())
    assert _cli_args([]).newton_cap is None
    assert main(["codegen", "--gains", str(gains), "--out", str(tmp_path / "a")]) == 0
    assert "#define FJR_NEWTON_CAP 12 " in (tmp_path / "a" / "fjr_controller.h").read_text()
    assert "Newton cap 12" in capsys.readouterr().out
    assert main(["codegen", "--gains", str(gains), "--newton-cap", "10", "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pbc_lse.newton_max_iter: 12 exceeds the generation-time Newton cap 10" in err
    assert "Traceback" not in err and not (tmp_path / "b").exists()


def test_cli_help_states_the_cap_rule(capsys):
    with pytest.raises(SystemExit):
        main(["codegen", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert f"Default: max({NEWTON_CAP}, the gains file's newton_max_iter)" in text
    assert "explicit N is refused" in text and "(default 0.001)" in text
