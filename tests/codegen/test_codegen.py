"""fjr codegen, Python side: options, float rewriting, the header contract, determinism,
the committed output, the command line.  (Compiled checks: test_codegen_c.py.)"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys

import pytest
from repo_paths import DATA, REPO

from fjr_symbolic.cli import codegen_cmd
from fjr_symbolic.codegen import FILES, CodegenOptions, Precision, generate, write_files
from fjr_symbolic.codegen.cfloat import check_single, double_constructs, to_single
from fjr_symbolic.codegen.templates import c_literal
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import default_gains, paper_gains
from fjr_symbolic.robot import load_robot

ROOT = REPO
DATA = DATA / "codegen"
COMMITTED = {"nankai_2dof": Precision.DOUBLE, "nankai_2dof_single": Precision.SINGLE}
"""Committed output directories under codegen/ and their precision (paper gains, q_d = (0.6, 0.5))."""

CONTRACT_LSE = """
#define FJR_NJ 2
typedef double fjr_real;
typedef struct { fjr_real Kp[FJR_NJ], Kd[FJR_NJ], S[FJR_NJ], Gamma[FJR_NJ], Km[FJR_NJ], rho[FJR_NJ];
                 fjr_real KH; fjr_real qd[FJR_NJ]; fjr_real dt; fjr_real newton_tol;
                 int newton_max_iter; fjr_real torque_limit[FJR_NJ]; } fjr_params;
void fjr_default_params(fjr_params *p);
int  fjr_reset(fjr_state *s, const fjr_params *p, const fjr_real q[FJR_NJ], const fjr_real theta[FJR_NJ]);
int  fjr_step(fjr_state *s, const fjr_params *p, const fjr_real q[FJR_NJ], const fjr_real theta[FJR_NJ],
              const fjr_real dq[FJR_NJ], const fjr_real dtheta[FJR_NJ], fjr_real tau[FJR_NJ]);
int  fjr_law(const fjr_params *p, const fjr_real q[FJR_NJ], const fjr_real theta[FJR_NJ],
             const fjr_real dq[FJR_NJ], const fjr_real dtheta[FJR_NJ], const fjr_real ep[FJR_NJ],
             fjr_real qbar[FJR_NJ], fjr_real tau[FJR_NJ], fjr_real ep_dot[FJR_NJ]);
"""
"""The public API of the generated header, verbatim (whitespace-insensitive)."""


def _tokens(text: str) -> str:
    text = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
    return " ".join(re.findall(r"[A-Za-z_]\w*|\d+|[^\s\w]", text))


def _struct_fields(header: str, name: str) -> list[str]:
    """Declarators of a typedef'd struct, flattened: ['fjr_real Kp[FJR_NJ]', ...]."""
    m = re.search(r"typedef struct \{([^{}]*)\}\s*" + name + ";", re.sub(r"/\*.*?\*/", " ", header, flags=re.S), re.S)
    assert m, f"no struct {name}"
    out = []
    for decl in m.group(1).split(";"):
        decl = " ".join(decl.split())
        if not decl:
            continue
        typ, rest = decl.split(" ", 1)
        out += [f"{typ} {d.strip()}" for d in rest.split(",")]
    return out


def _contract_ok(header: str, contract: str) -> bool:
    """Every prototype, define and typedef of ``contract`` is in ``header`` (token-wise), and
    ``fjr_params`` has exactly the contract's fields in the contract's order."""
    m = re.search(r"typedef struct \{.*?\}\s*fjr_params;", contract, re.S)
    rest = contract[:m.start()] + contract[m.end():]
    hdr = _tokens(header)
    pieces = [line for line in rest.splitlines() if line.startswith("#define")]
    pieces += [p for p in _tokens(" ".join(line for line in rest.splitlines()
                                         if not line.startswith("#"))).split(";") if p.strip()]
    if not all(_tokens(p) in hdr for p in pieces):
        return False
    return _struct_fields(header, "fjr_params") == _struct_fields(m.group(0), "fjr_params")


@pytest.fixture(scope="module")
def gen2():
    return generate(load_robot(None), paper_gains(2), CodegenOptions(qd=(0.6, 0.5)))


# ---- options -------------------------------------------------------------------------

@pytest.mark.parametrize("kwargs, field", [
    ({"precision": "half"}, "precision"), ({"law": "egcc"}, "law"), ({"newton_cap": 0}, "newton_cap"),
    ({"newton_cap": 51}, "newton_cap"), ({"newton_cap": 2.0}, "newton_cap"), ({"dt": 0.0}, "dt"),
    ({"dt": float("nan")}, "dt"), ({"qd": (0.1, float("inf"))}, "qd"), ({"qd": ()}, "qd"),
])
def test_options_refuse_bad_values(kwargs, field):
    with pytest.raises(FJRInputError) as exc:
        CodegenOptions(**kwargs)
    assert exc.value.field == field


def test_options_accept_strings_and_defaults():
    o = CodegenOptions(precision="single", law="pbc")
    assert o.precision is Precision.SINGLE and o.precision.c_type == "float" and o.newton_cap is None
    assert o.dt == 1e-3  # the paper's 1 kHz loop (defaults.CONTROL_PERIOD)


def test_generate_refuses_mismatches():
    robot = load_robot(None)
    with pytest.raises(FJRInputError, match="newton_max_iter"):
        generate(robot, paper_gains(2), CodegenOptions(newton_cap=3))
    with pytest.raises(FJRInputError, match="qd"):
        generate(robot, paper_gains(2), CodegenOptions(qd=(0.1, 0.2, 0.3)))
    with pytest.raises(FJRInputError, match="entries but the robot has"):
        generate(robot, paper_gains(3))


# ---- single-precision rewriting --------------------------------------------------------

def test_to_single_rewrites_calls_and_literals():
    src = "a=sin(x)*2.5000000000000000e+00; b=cos(a)+1.; c=sqrt(b)/fmax(a,-3.); /* sin(1.5) */ d=a01+arg[1][0];"
    out = to_single(src)
    assert out == ("a=sinf(x)*2.5000000000000000e+00f; b=cosf(a)+1.f; c=sqrtf(b)/fmaxf(a,-3.f); "
                   "/* sin(1.5) */ d=a01+arg[1][0];")
    check_single(out)


@pytest.mark.parametrize("bad", ["a=sin(x);", "a=x*0.5;", "a=1e-3f*tanh(b);", "a=b/2.;"])
def test_check_single_finds_double_constructs(bad):
    assert double_constructs(bad)
    with pytest.raises(RuntimeError):
        check_single(bad)


def test_generated_single_has_no_double_constructs():
    g = generate(load_robot(None), paper_gains(2), CodegenOptions(precision="single"))
    assert double_constructs(g.files["fjr_controller.c"]) == []
    assert "typedef float fjr_real;" in g.files["fjr_controller.h"]
    d = generate(load_robot(None), paper_gains(2))
    assert double_constructs(d.files["fjr_controller.c"])  # the check is not vacuous


def test_c_literal():
    assert c_literal(55.0, "double") == "55.0" and c_literal(0.31, "float") == "0.31f"
    assert c_literal(1e-5, "float") == "1e-05f" and c_literal(float("inf"), "double") == "INFINITY"
    with pytest.raises(ValueError):
        c_literal(float("nan"), "double")


# ---- the header is the contract ---------------------------------------------------------

def test_header_matches_contract(gen2):
    hdr = gen2.files["fjr_controller.h"]
    assert _contract_ok(hdr, CONTRACT_LSE)
    assert _struct_fields(hdr, "fjr_state")[:2] == ["fjr_real ep[FJR_NJ]", "fjr_real qbar[FJR_NJ]"]
    for code in ("FJR_OK", "FJR_E_PARAM", "FJR_E_INPUT", "FJR_E_STATE", "FJR_E_NEWTON", "FJR_E_NUMERIC"):
        assert re.search(rf"#define {code}\s+\d+\s+/\*", hdr), code  # each code is documented


def test_header_contract_check_can_fail(gen2):
    hdr = gen2.files["fjr_controller.h"]
    assert not _contract_ok(hdr.replace("fjr_real KH;", "fjr_real KH2;"), CONTRACT_LSE)
    assert not _contract_ok(hdr.replace("int newton_max_iter;", "fjr_real newton_max_iter;"), CONTRACT_LSE)
    assert not _contract_ok(hdr.replace("fjr_real ep_dot[FJR_NJ]", "fjr_real epdot[FJR_NJ]"), CONTRACT_LSE)


def test_pbc_header_drops_kh_and_rho():
    hdr = generate(load_robot(None), paper_gains(2), CodegenOptions(law="pbc")).files["fjr_controller.h"]
    contract = CONTRACT_LSE.replace(", rho[FJR_NJ]", "").replace("fjr_real KH; ", "")
    assert _contract_ok(hdr, contract) and not _contract_ok(hdr, CONTRACT_LSE)


def test_defaults_are_the_gains(gen2):
    c = gen2.files["fjr_controller.c"]
    g = paper_gains(2).pbc_lse
    body = c[c.index("void fjr_default_params"):]
    body = body[:body.index("}")]
    for k in g.VECTOR:
        for i, v in enumerate(getattr(g, k)):
            assert f"p->{k}[{i}] = {float(v)!r};" in body
    assert f"p->KH = {float(g.KH)!r};" in body and f"p->newton_max_iter = {g.newton_max_iter};" in body
    assert "p->torque_limit[0] = 15.0;" in body and "p->qd[1] = 0.5;" in body and "p->dt = 0.001;" in body


def test_no_forbidden_constructs_in_source(gen2):
    c = gen2.files["fjr_controller.c"]
    code = re.sub(r"/\*.*?\*/", "", c, flags=re.S)
    assert re.findall(r"#include\s*[<\"]([^>\"]+)", code) == ["float.h", "math.h", "fjr_controller.h"]
    for word in ("malloc", "calloc", "realloc", "free", "printf", "while", "goto", "static fjr_real ",
                 "static int casadi_", "static double", "static float"):
        if word.startswith("static fjr_real "):
            # only functions may be static fjr_real (no static variables)
            assert all("(" in line for line in code.splitlines() if line.startswith(word)), word
            continue
        assert not re.search(rf"\b{re.escape(word)}\b", code), word
    for m in re.finditer(r"^static\b.*$", code, flags=re.M):
        assert "(" in m.group(0) or m.group(0).startswith("static const"), m.group(0)


# ---- determinism and the committed output ----------------------------------------------

def test_generation_is_deterministic(gen2, tmp_path):
    """The same inputs give the same bytes: through the API, and through the CLI in fresh processes (whose
    header also carries fjr verify's record, so the API run is given the same record to compare with)."""
    from fjr_symbolic.codegen import VerdictStamp
    from fjr_symbolic.verify import verdict

    again = generate(load_robot(None), paper_gains(2), CodegenOptions(qd=(0.6, 0.5)))
    assert again.files == gen2.files
    # without --gains the CLI's gains are default_gains (the paper's and the practitioners' tables): the record
    # carries the digest of that set
    record = verdict(load_robot(None), default_gains(2), qd=(0.6, 0.5))
    stamped = generate(load_robot(None), default_gains(2), CodegenOptions(qd=(0.6, 0.5)),
                       stamp=VerdictStamp(*record.stamp_fields())).files
    script = ("import sys; from fjr_symbolic.cli import codegen_cmd as c; import argparse; "
              "p = argparse.ArgumentParser(); s = p.add_subparsers(); c.register(s); "
              "a = p.parse_args(['codegen', '--out', sys.argv[1]]); c.run(a)")
    for seed in ("1", "2"):
        out = tmp_path / f"seed{seed}"
        subprocess.run([sys.executable, "-c", script, str(out)], check=True, capture_output=True,
                       env={"PYTHONHASHSEED": seed, "PATH": "/usr/bin:/bin"})
        for name in FILES:
            assert (out / name).read_text() == stamped[name], name


def test_options_change_the_bytes(gen2):
    other = generate(load_robot(None), paper_gains(2), CodegenOptions(qd=(0.6, 0.5), newton_cap=7))
    assert other.files["fjr_controller.h"] != gen2.files["fjr_controller.h"]
    other = generate(load_robot(None), paper_gains(2), CodegenOptions(qd=(0.6, 0.4)))
    assert other.files["fjr_controller.c"] != gen2.files["fjr_controller.c"]


@pytest.mark.parametrize("dirname", sorted(COMMITTED))
def test_committed_codegen_is_up_to_date(dirname):
    """codegen/<dir> must be what `fjr codegen` writes now, fjr verify's record included (regenerate: see
    codegen/README.md)."""
    from fjr_symbolic.codegen import VerdictStamp
    from fjr_symbolic.verify import verdict

    precision = COMMITTED[dirname]
    record = verdict(load_robot(None), paper_gains(2), precision=precision, qd=(0.6, 0.5))
    g = generate(load_robot(None), paper_gains(2), CodegenOptions(precision=precision, qd=(0.6, 0.5)),
                 stamp=VerdictStamp(*record.stamp_fields()))
    for name in FILES:
        path = ROOT / "codegen" / dirname / name
        assert path.exists(), f"{path} is missing: run `fjr codegen --out codegen/{dirname}`"
        assert path.read_bytes() == g.files[name].encode("utf-8"), (  # byte for byte
            f"{path} is out of date with the generator: run "
            f"`fjr codegen --out codegen/{dirname}"
            f"{' --precision single' if COMMITTED[dirname] is Precision.SINGLE else ''}`")


def test_write_files_atomic(gen2, tmp_path):
    paths = write_files(gen2, tmp_path / "a" / "b")
    assert [p.name for p in paths] == list(FILES)
    assert not list((tmp_path / "a" / "b").glob("*.tmp"))
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(FJRInputError, match="--out"):
        write_files(gen2, blocker / "sub")


# ---- command line -------------------------------------------------------------------------

def _cli(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="fjr")
    sub = parser.add_subparsers()
    codegen_cmd.register(sub)
    args = parser.parse_args(["codegen", *argv])
    return args.func(args)


def test_cli_writes_files(tmp_path, capsys):
    out = tmp_path / "ctl"
    assert _cli(["--out", str(out), "--precision", "single", "--law", "pbc", "--newton-cap", "6"]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(FILES)
    hdr = (out / "fjr_controller.h").read_text()
    assert "typedef float fjr_real;" in hdr and "#define FJR_NEWTON_CAP 6" in hdr and "KH" not in hdr.split(
        "typedef struct")[1]
    assert "wrote" in capsys.readouterr().out


@pytest.mark.parametrize("argv, field", [
    (["--qd", "0.1"], "--qd"), (["--dt", "-1"], "dt"), (["--newton-cap", "2"], "newton_max_iter"),
    (["--robot", str(DATA / "missing.toml")], "<file>"),
])
def test_cli_bad_input(tmp_path, argv, field):
    with pytest.raises(FJRInputError) as exc:
        _cli(["--out", str(tmp_path / "x"), *argv])
    assert field in exc.value.field


def test_cli_registered():
    from fjr_symbolic.cli import SUBCOMMANDS
    assert "codegen" in SUBCOMMANDS


# ---- trigonometry reuse ------------------------------------------------------------------------

@pytest.mark.parametrize("c_type", ["double", "float"])
@pytest.mark.parametrize("tier, bound", [("tiny", "SHIFT_TINY"), ("small", "SHIFT_SMALL"), ("large", "SHIFT_MAX")])
def test_trig_polynomials_accurate_within_their_bound(c_type, tier, bound):
    """Truncation error of the Taylor series (evaluated exactly, 40 digits) far below the rounding
    of fjr_real (2^-53 = 1.1e-16, 2^-24 = 6e-8) over the tier's range; one term fewer is not."""
    import math

    import mpmath

    from fjr_symbolic.codegen import wrapper_c
    mpmath.mp.dps = 40
    sin_e, cos_e = wrapper_c.trig_polynomials(c_type, tier)
    sin_e, cos_e = (e.replace("f", "") if c_type == "float" else e for e in (sin_e, cos_e))
    tol = 1e-18 if c_type == "double" else 1e-10
    lim = getattr(wrapper_c, bound)
    worst = mpmath.mpf(0)
    for k in range(-200, 201):
        d = mpmath.mpf(lim) * k / 200
        env = {"d": d, "d2": d * d}
        worst = max(worst, abs(eval(sin_e, env) - mpmath.sin(d)), abs(eval(cos_e, env) - (mpmath.cos(d) - 1)))
    assert worst < tol, worst
    n_sin, _ = wrapper_c.TERMS[(c_type, tier)]
    short = [(-1) ** k / math.factorial(2 * k + 1) for k in range(1, n_sin)]
    d = mpmath.mpf(lim)
    approx = d * (1 + sum(c * d ** (2 * (i + 1)) for i, c in enumerate(short)))
    assert abs(approx - mpmath.sin(d)) > tol  # negative: one term fewer is not enough


def test_lift_trig_equals_original_and_shares_angles():
    import casadi as ca
    import numpy as np

    from fjr_symbolic.codegen.trig import lift_trig
    from fjr_symbolic.functions import named_function
    q, qbar, y = ca.SX.sym("q", 2), ca.SX.sym("qbar", 2), ca.SX.sym("y")
    f = named_function("f", {"q": q, "qbar": qbar, "y": y},
                       {"o": ca.sin(q[0] + q[1]) * ca.cos(qbar[0]) + ca.cos(y * q[0]) + ca.sin(qbar[0] + qbar[1])},
                       cse=True)
    g = named_function("g", {"qbar": qbar}, {"o": ca.cos(qbar[0] + qbar[1])}, cse=True)
    lifted = lift_trig([f, g])
    assert lifted.angles.size1_out(0) == 2  # q0+q1 and q0 (y*q0 depends on y: not lifted)
    fl, gl = lifted.functions
    assert fl.name_in() == ["q", "qbar", "y", "sin_q", "cos_q", "sin_qbar", "cos_qbar"]
    assert gl.name_in() == ["qbar", "sin_qbar", "cos_qbar"]
    rng = np.random.default_rng(1)
    qv, qbv, yv = rng.normal(size=2), rng.normal(size=2), 0.7
    aq, ab = (np.array(lifted.angles(v)).ravel() for v in (qv, qbv))
    want = float(f(qv, qbv, yv))
    got = float(fl(qv, qbv, yv, np.sin(aq), np.cos(aq), np.sin(ab), np.cos(ab)))
    assert got == pytest.approx(want, rel=1e-14, abs=1e-14)
    # negative: the lifted function reads the sin/cos inputs (wrong values, wrong result)
    bad = float(fl(qv, qbv, yv, np.sin(aq + 0.01), np.cos(aq), np.sin(ab), np.cos(ab)))
    assert abs(bad - want) > 1e-4
    assert float(gl(qbv, np.sin(ab), np.cos(ab))) == pytest.approx(float(g(qbv)), rel=1e-14)


def test_every_loop_is_bounded_by_a_generation_time_constant(gen2):
    """No data-dependent unbounded loop: each for-loop's bound is FJR_NJ, FJR_NA, FJR_NEWTON_CAP
    or a literal (a run-time limit may only shorten it), and there is no while/goto."""
    code = re.sub(r"/\*.*?\*/", "", gen2.files["fjr_controller.c"], flags=re.S)
    loops = re.findall(r"for \((\w+) = 0; ([^;]*); \+\+\1\)", code)
    assert len(loops) == code.count("for (") and loops
    for var, cond in loops:
        first = cond.split("&&")[0].strip()
        assert re.fullmatch(rf"{var} < (FJR_NJ|FJR_NA|FJR_NEWTON_CAP|\d+)", first), cond
    assert not re.search(r"\b(while|goto)\b", code)
    assert not re.fullmatch(r"j < (FJR_NJ|FJR_NA|FJR_NEWTON_CAP|\d+)", "j < max_iter")  # the check can fail


def test_joint_count_limits():
    CodegenOptions().check_joints(12)  # the same C API for any n up to the robot file's limit (issue 12)
    with pytest.raises(FJRInputError, match="1 to 12 joints"):
        CodegenOptions().check_joints(13)
    with pytest.raises(FJRInputError, match="1 to 12 joints"):
        CodegenOptions().check_joints(0)
