"""fjr codegen, compiled: strict warnings (gcc, clang), symbols, equality with the CasADi law
on 10^4 seeded states, the closed loop with the C controller in it, sanitizers on 10^6 calls,
the Cortex-M4F cross-compile, the example firmware loop; 1 to 4 joints; pbc; single precision.

Tolerances of fjr_law vs the CasADi Function: double ``rtol = 1e-12`` (with ``atol = 1e-12``
times the sample's torque scale ``1 + max|tau|`` for entries that cancel to ~0; measured worst
case 0.05 of that); single (float controller vs the double CasADi reference at the same
float-rounded inputs) ``rtol = 5e-5`` with ``atol = 5e-5`` times the torque scale (measured
worst case 0.55 of that), on the >99 % of states where float and double Newton stop alike.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest
from repo_paths import DATA, REPO

from fjr_symbolic.codegen import CodegenOptions, generate, write_files
from fjr_symbolic.conditions import guaranteed_speed, planar_newton_constants
from fjr_symbolic.defaults import DTHETA_MAX, NEWTON_CAP
from fjr_symbolic.energy import energy_functions
from fjr_symbolic.gains import paper_gains
from fjr_symbolic.laws import build_law_function
from fjr_symbolic.model import build_model
from fjr_symbolic.robot import builtin_robot_path, load_robot
from fjr_symbolic.target.host import (
    M4_FLAGS,
    ControllerLib,
    compile_object,
    compile_shared,
    data_symbols,
    find_tool,
    rk4_plant_step,
    run,
    undefined_symbols,
)

ROOT = REPO
DATA = DATA / "codegen"
GCC, CLANG = find_tool("gcc"), find_tool("clang")
ARM_GCC, ARM_NM = find_tool("arm-none-eabi-gcc"), find_tool("arm-none-eabi-nm")
ROBOTS = {1: DATA / "one_joint.toml", 2: None, 3: builtin_robot_path("planar_3dof"), 4: DATA / "four_joint.toml"}

needs_arm = pytest.mark.needs_arm      # skipped without the cross tools (tests/conftest.py)

pytestmark = pytest.mark.needs_cc

FORBIDDEN = {"malloc", "calloc", "realloc", "free", "printf", "fprintf", "sprintf", "snprintf", "puts", "putchar",
             "fputs", "fwrite", "fopen", "abort", "exit", "__assert_fail", "memalign", "posix_memalign"}
LIBM_DOUBLE = {"sin", "cos", "sincos", "sqrt", "fmin", "fmax", "tanh", "fabs", "exp", "log"}
LIBM_FLOAT = {"sinf", "cosf", "sincosf", "sqrtf", "fminf", "fmaxf", "tanhf", "fabsf", "expf", "logf"}


@dataclasses.dataclass
class Built:
    """A generated, compiled controller and what it was made from."""

    dir: Path
    lib: ControllerLib
    robot: object
    model: object
    options: CodegenOptions


@pytest.fixture(scope="session")
def build(tmp_path_factory):
    """Generate and compile a controller (cached per robot/law/precision)."""
    cache: dict = {}

    def make(n: int = 2, law: str = "pbc_lse", precision: str = "double", model=None, cap: int = NEWTON_CAP) -> Built:
        key = (n, law, precision, id(model), cap)
        if key not in cache:
            robot = load_robot(ROBOTS[n])
            qd = tuple(round(0.6 - 0.1 * i, 10) for i in range(n))
            options = CodegenOptions(precision=precision, law=law, qd=qd, newton_cap=cap)
            out = tmp_path_factory.mktemp(f"cg{n}{law}{precision}")
            write_files(generate(robot, paper_gains(n), options, model=model), out)
            so = compile_shared(out, out / "libfjr.so")
            cache[key] = Built(out, ControllerLib(so, n, law, precision == "single"), robot,
                               model if model is not None else build_model(robot), options)
        return cache[key]

    return make


# ---- compilers and symbols ------------------------------------------------------------------

@pytest.mark.parametrize("cc", ["gcc", pytest.param("clang", marks=pytest.mark.needs_clang)])
@pytest.mark.parametrize("n", [1, 2, 3, 4])
@pytest.mark.parametrize("precision", ["double", "single"])
@pytest.mark.parametrize("law", ["pbc_lse", "pbc"])
def test_strict_compile_and_symbols(build, tmp_path, n, precision, law, cc):
    b = build(n, law, precision)
    extra = ("-Wdouble-promotion", "-Wfloat-conversion") if precision == "single" else ()
    cc = GCC if cc == "gcc" else CLANG
    for opt in ("-O0", "-O2"):
        obj = compile_object(b.dir, tmp_path / f"c{opt}.o", cc, (opt, *extra))
        undefined = set(undefined_symbols(obj))
        assert not undefined & FORBIDDEN, undefined
        assert undefined <= (LIBM_FLOAT if precision == "single" else LIBM_DOUBLE), undefined
        assert data_symbols(obj) == [], "static mutable state"


def test_symbol_checks_can_fail(tmp_path):
    src = tmp_path / "bad.c"
    src.write_text("#include <stdio.h>\n#include <stdlib.h>\nstatic int counter;\n"
                   "int f(void) { void *p = malloc(4); printf(\"%p\", p); free(p); return ++counter; }\n")
    obj = compile_object(tmp_path, tmp_path / "bad.o", GCC, ("-O0",), source="bad.c")
    assert {"malloc", "printf", "free"} <= set(undefined_symbols(obj)) & FORBIDDEN
    assert data_symbols(obj) == ["counter"]


def test_casadi_text_unprocessed_fails_strict_flags(tmp_path):
    """CasADi's own output (unused iw/w/mem) does not pass -Wextra -Werror: the post-processing matters."""
    import casadi as ca
    x = ca.SX.sym("x")
    cg = ca.CodeGenerator("raw.c", {"with_header": False})
    cg.add(ca.Function("raw", [x], [ca.sin(x)], ["x"], ["y"]))
    cg.generate(str(tmp_path) + "/")
    with pytest.raises(RuntimeError, match="unused parameter"):
        compile_object(tmp_path, tmp_path / "raw.o", GCC, ("-O2",), source="raw.c")


def test_committed_code_builds_with_its_makefile(tmp_path):
    if find_tool("make") is None:
        pytest.skip("make is not installed")
    for d in ("nankai_2dof", "nankai_2dof_single"):
        work = tmp_path / d
        work.mkdir()
        for f in (ROOT / "codegen" / d).iterdir():
            (work / f.name).write_bytes(f.read_bytes())
        run(["make", "-C", str(work)])
        assert (work / "libfjr_controller.a").exists()


def test_example_firmware_loop(tmp_path):
    example = ROOT / "codegen" / "examples" / "firmware_loop.c"
    exe = tmp_path / "loop"
    ctl = ROOT / "codegen" / "nankai_2dof"
    run([GCC, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-I", str(ctl), str(example),
         str(ctl / "fjr_controller.c"), "-o", str(exe), "-lm"])
    out = run([str(exe)]).stdout
    m = re.search(r"final q = (\S+) (\S+) \(qd = (\S+) (\S+)\), ticks with a non-zero code: (\d+)", out)
    assert m, out
    q, qd = np.array([float(m.group(1)), float(m.group(2))]), np.array([float(m.group(3)), float(m.group(4))])
    assert np.max(np.abs(q - qd)) < 0.05 and int(m.group(5)) == 0


# ---- fjr_law equals the CasADi law ------------------------------------------------------------

def _samples(model, gains, cap, count, rng, law):
    """Random states and parameters; warm and cold Newton starts; per-sample gains."""
    n = model.n
    q = rng.uniform(-np.pi, np.pi, (count, n))
    theta = q + rng.uniform(-0.3, 0.3, (count, n))
    qbar_fn = energy_functions(model, cap)["qbar"]
    qstar = np.array(qbar_fn(theta=theta.T, qbar0=theta.T, newton_tol=1e-14, newton_max_iter=cap)["qbar"]).T
    warm = rng.random(count) < 0.6
    qbar0 = np.where(warm[:, None], qstar + rng.normal(0, 2e-3, (count, n)), theta)
    s = {"q": q, "theta": theta, "dq": rng.uniform(-3, 3, (count, n)), "dtheta": rng.uniform(-3, 3, (count, n)),
         "z": rng.uniform(-0.2, 0.2, (count, n)), "qbar0": qbar0, "qd": rng.uniform(-1, 1, (count, n)),
         "dt": np.full((count, 1), 1e-3)}
    base = gains.for_law(law, n).arrays()
    for k, v in base.items():
        if k == "newton_tol":
            s[k] = 10.0 ** rng.uniform(-8, -2, (count, 1))
        else:
            s[k] = v[None, :] * np.exp(rng.uniform(-0.5, 0.5, (count, v.size)))
    s["newton_max_iter"] = rng.integers(1, cap + 1, (count, 1)).astype(float)
    return s


def _premise(b: Built, s) -> np.ndarray:
    """Which samples meet the Newton certificate's premise that fjr_check_params refuses (issue 25):
    fjr_symbolic.conditions.guaranteed_speed(newton_tol, newton_max_iter, dt) >= |theta'|_max."""
    r = b.robot
    k = planar_newton_constants(r.gravity_coefficients(), r.vector("stiffness"), r.gravity_hessian_bound())
    return np.array([guaranteed_speed(k, float(t), int(m), float(d), r.n) >= DTHETA_MAX
                     for t, m, d in zip(s["newton_tol"].ravel(), s["newton_max_iter"].ravel(), s["dt"].ravel())])


def _expected_rc(b: Built, ref, s) -> np.ndarray:
    """FJR_E_PARAM (1) where the premise fails, else FJR_OK (0) or FJR_E_NEWTON (4) as the CasADi Newton says."""
    return np.where(_premise(b, s), np.where(ref["converged"].ravel() == 1, 0, 4), 1)


def _reference(model, law, cap, s):
    f = build_law_function(model, law, newton_cap=cap)
    count = s["q"].shape[0]
    out = f.map(count)(**{k: np.asarray(v, dtype=float).T for k, v in s.items() if k in f.name_in()})
    return {k: np.array(v).T for k, v in out.items()}


def _c_outputs(b: Built, s):
    lib, p = b.lib, b.lib.default_params()
    count = s["q"].shape[0]
    res = {"rc": np.zeros(count, int), "qbar": np.zeros((count, b.model.n)), "tau": np.zeros((count, b.model.n)),
           "z_dot": np.zeros((count, b.model.n))}
    names = [k for k, _ in __import__("fjr_symbolic.target.host", fromlist=["param_fields"]).param_fields(
        b.options.law, b.model.n)]
    for i in range(count):
        lib.set_params(p, {k: s[k][i] for k in names if k in s})
        rc, qb, tau, epd = lib.law_call(p, s["q"][i], s["theta"][i], s["dq"][i], s["dtheta"][i], s["z"][i],
                                        s["qbar0"][i])
        res["rc"][i], res["qbar"][i], res["tau"][i], res["z_dot"][i] = rc, qb, tau, epd
    return res


def _compare(ref, c, rtol, atol_scale):
    """Max normalised error of each output; <= 1 passes."""
    scale = 1.0 + np.max(np.abs(ref["tau"]), axis=1, keepdims=True)
    err = {}
    for k in ("qbar", "tau", "z_dot"):
        tol = rtol * np.abs(ref[k]) + atol_scale * (scale if k != "qbar" else 1.0)
        err[k] = float(np.max(np.abs(c[k] - ref[k]) / tol))
    return err


@pytest.mark.parametrize("n, law, count", [(2, "pbc_lse", 10_000), (2, "pbc", 10_000), (1, "pbc_lse", 10_000),
                                           (3, "pbc_lse", 10_000), (4, "pbc_lse", 10_000), (4, "pbc", 3_000)])
def test_fjr_law_equals_casadi_double(build, rng, n, law, count):
    b = build(n, law)
    s = _samples(b.model, paper_gains(n), 8, count, rng, law)
    ref, c = _reference(b.model, law, 8, s), _c_outputs(b, s)
    conv = ref["converged"].ravel() == 1
    assert 0.2 < conv.mean() < 0.99  # both outcomes are exercised
    rc = _expected_rc(b, ref, s)
    assert 0.01 < np.mean(rc == 1) < 0.5  # the C refuses the settings outside the Newton certificate (issue 25)
    np.testing.assert_array_equal(c["rc"], rc)
    ok = rc != 1
    assert np.all(c["tau"][~ok] == 0)
    err = _compare({k: v[ok] for k, v in ref.items()}, {k: v[ok] for k, v in c.items()}, 1e-12, 1e-12)
    assert max(err.values()) <= 1.0, err


def test_fjr_law_check_detects_a_wrong_model(build, rng):
    good = build(2)
    broken = dataclasses.replace(good.model, K=1.001 * good.model.K)
    b = build(2, model=broken)
    s = _samples(good.model, paper_gains(2), 8, 500, rng, "pbc_lse")
    err = _compare(_reference(good.model, "pbc_lse", 8, s), _c_outputs(b, s), 1e-12, 1e-12)
    assert max(err.values()) > 1e3


def test_fjr_law_single_precision(build, rng):
    b = build(2, "pbc_lse", "single")
    s = _samples(b.model, paper_gains(2), 8, 10_000, rng, "pbc_lse")
    s["newton_tol"][:] = 1e-4  # well above float resolution, so float and double Newton stop alike
    # inputs as the float controller sees them
    s32 = {k: v.astype(np.float32).astype(float) for k, v in s.items()}
    ref, c = _reference(b.model, "pbc_lse", 8, s32), _c_outputs(b, s32)
    same = (c["rc"] == _expected_rc(b, ref, s32)) & _premise(b, s32)
    assert same.mean() > 0.99 * _premise(b, s32).mean()  # the stop may flip where the last step is ~ newton_tol
    err = _compare({k: v[same] for k, v in ref.items()}, {k: v[same] for k, v in c.items()}, 5e-5, 5e-5)
    assert max(err.values()) <= 1.0, err


# ---- closed loop ----------------------------------------------------------------------------------

def _loop(b: Built, ticks: int, controller: str, x0, params=None):
    """Closed loop: RK4 plant (2 substeps per 1 ms tick), the C or the CasADi controller."""
    model, n, cap = b.model, b.model.n, b.options.newton_cap
    dt = b.options.dt
    plant = rk4_plant_step(model, dt, 2)
    g = paper_gains(n).for_law(b.options.law, n)
    qd = np.array(b.options.qd)
    lim = b.robot.vector("torque_limit")
    x = np.array(x0, dtype=float)
    xs = np.zeros((ticks, 4 * n))
    if controller == "c":
        lib, p, s = b.lib, b.lib.default_params(), b.lib.State()
        if params:
            lib.set_params(p, params)
        assert lib.reset(s, p, x[:n], x[n:2 * n]) == 0
    else:
        law = build_law_function(model, b.options.law, newton_cap=cap)
        gains = g.arrays()
        qbar = np.array(energy_functions(model, cap)["qbar"](theta=x[n:2 * n], qbar0=x[:n], newton_tol=g.newton_tol,
                                                              newton_max_iter=cap)["qbar"]).ravel()
        z = np.zeros(n)
    for k in range(ticks):
        q, th, dq, dth = x[:n], x[n:2 * n], x[2 * n:3 * n], x[3 * n:]
        if controller == "c":
            rc, tau = lib.step(s, p, q, th, dq, dth)
            assert rc == 0
        else:
            out = law(q=q, theta=th, dq=dq, dtheta=dth, z=z, qbar0=qbar, qd=qd, dt=dt,
                      **{k: v for k, v in gains.items() if k != "newton_max_iter"},
                      newton_max_iter=g.newton_max_iter)
            tau = np.clip(np.array(out["tau"]).ravel(), -lim, lim)
            z = z + dt * np.array(out["z_dot"]).ravel()
            qbar = np.array(out["qbar"]).ravel()
        x = np.array(plant(x, tau)).ravel()
        xs[k] = x
    return xs


def _x0(model, q0):
    n = model.n
    g = np.array(energy_functions(model)["theta_d"](qd=q0)["theta_d"]).ravel()
    return np.concatenate([q0, g, np.zeros(2 * n)])


@pytest.mark.parametrize("n", [1, 2, 4])
def test_closed_loop_c_reproduces_casadi(build, n):
    b = build(n)
    x0 = _x0(b.model, np.linspace(0.1, -0.1, n))
    ref = _loop(b, 1500, "casadi", x0)
    c = _loop(b, 1500, "c", x0)
    start = np.max(np.abs(x0[:n] - np.array(b.options.qd)))
    assert np.max(np.abs(ref[-1, :n] - np.array(b.options.qd))) < 0.7 * start  # it moves to the set point
    assert np.max(np.abs(c - ref)) < 1e-9
    if n == 2:  # negative: a 1 % gain change is seen
        other = _loop(b, 1500, "c", x0, params={"Kp": 1.01 * np.array(paper_gains(2).pbc_lse.Kp)})
        assert np.max(np.abs(other - ref)) > 1e-5


def test_closed_loop_single_precision(build):
    b, d = build(2, "pbc_lse", "single"), build(2)
    x0 = _x0(d.model, np.array([0.1, -0.1]))
    ref = _loop(d, 1500, "casadi", x0)
    c = _loop(b, 1500, "c", x0)
    assert np.max(np.abs(c[:, :4] - ref[:, :4])) < 1e-4  # positions [rad]


def test_reentrant_interleaved_states(build, rng):
    """Two controllers stepped alternately give the bits each gives alone (no hidden state)."""
    b = build(2)
    lib, p = b.lib, b.lib.default_params()
    seqs = [rng.uniform(-0.5, 0.5, (200, 8)) for _ in range(2)]

    def alone(seq):
        s = lib.State()
        lib.reset(s, p, seq[0, :2], seq[0, 2:4])
        return np.array([lib.step(s, p, x[:2], x[2:4], x[4:6], x[6:])[1] for x in seq])

    ref = [alone(seq) for seq in seqs]
    states = [lib.State(), lib.State()]
    for s, seq in zip(states, seqs):
        lib.reset(s, p, seq[0, :2], seq[0, 2:4])
    out = [[], []]
    for k in range(200):
        for i in (1, 0):
            x = seqs[i][k]
            out[i].append(lib.step(states[i], p, x[:2], x[2:4], x[4:6], x[6:])[1])
    for i in range(2):
        np.testing.assert_array_equal(np.array(out[i]), ref[i])
    assert not np.array_equal(ref[0], ref[1])


@pytest.mark.parametrize("n", [1, 4])
def test_fjr_law_single_precision_other_sizes(build, rng, n):
    b = build(n, "pbc_lse", "single")
    s = _samples(b.model, paper_gains(n), 8, 2_000, rng, "pbc_lse")
    s["newton_tol"][:] = 1e-4
    s32 = {k: v.astype(np.float32).astype(float) for k, v in s.items()}
    ref, c = _reference(b.model, "pbc_lse", 8, s32), _c_outputs(b, s32)
    same = (c["rc"] == _expected_rc(b, ref, s32)) & _premise(b, s32)
    assert same.mean() > 0.98 * _premise(b, s32).mean()
    err = _compare({k: v[same] for k, v in ref.items()}, {k: v[same] for k, v in c.items()}, 5e-5, 5e-5)
    assert max(err.values()) <= 1.0, err


# ---- return codes and robustness -------------------------------------------------------------------

def test_return_codes(build):
    b = build(2)
    lib = b.lib
    p, s = lib.default_params(), lib.State()
    z = np.zeros(2)
    assert lib.reset(s, p, z, z) == 0
    rc, tau = lib.step(s, p, np.array([np.nan, 0]), z, z, z)
    assert rc == 2 and np.all(tau == 0)
    for field, value in (("Kp", [-1.0, 1.0]), ("dt", 0.0), ("newton_max_iter", 9), ("newton_max_iter", 0),
                         ("torque_limit", [np.nan, 1.0]), ("KH", np.inf), ("qd", [np.inf, 0.0])):
        bad = lib.default_params()
        lib.set_params(bad, {field: value})
        rc, tau = lib.step(s, bad, z, z, z, z)
        assert rc == 1 and np.all(tau == 0), field
    inf_lim = lib.default_params()
    lib.set_params(inf_lim, {"torque_limit": [np.inf, np.inf]})
    assert lib.step(s, inf_lim, z, z, z, z)[0] == 0
    # one Newton step cannot reach 1e-12 even from the certificate's warm start: refused as a parameter
    strict = lib.default_params()
    lib.set_params(strict, {"newton_max_iter": 1, "newton_tol": 1e-12})
    assert lib.step(s, strict, z, z, z, z)[0] == 1
    # one step meets the premise at 1e-3, but a 1 rad jump of theta is beyond the warm start: FJR_E_NEWTON
    one = lib.default_params()
    lib.set_params(one, {"newton_max_iter": 1})
    rc, tau = lib.step(s, one, z, np.array([1.0, -1.0]), z, z)
    assert rc == 4 and np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= lib.params_dict(one)["torque_limit"])
    assert np.all(np.isfinite(list(s.qbar)))
    s.ep[0] = np.nan
    rc, tau = lib.step(s, p, z, z, z, z)
    assert rc == 3 and np.all(tau == 0) and list(s.ep) == [0, 0]
    rc, tau = lib.step(s, p, np.full(2, 1e300), np.full(2, -1e300), np.full(2, 1e300), z)
    assert rc == 5 and np.all(tau == 0) and np.all(np.isfinite(list(s.qbar)))
    assert lib.step(s, p, z, z, z, z)[0] == 0  # usable again


@pytest.mark.parametrize("n, law, precision", [(2, "pbc_lse", "double"), (2, "pbc_lse", "single"),
                                                (1, "pbc_lse", "double"), (4, "pbc_lse", "double"),
                                                (2, "pbc", "double")])
def test_sanitizers_million_calls(build, tmp_path, n, law, precision):
    b = build(n, law, precision)
    exe = tmp_path / "fuzz"
    try:
        run([GCC, "-std=c99", "-O1", "-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
             "-fno-omit-frame-pointer", "-Wall", "-Wextra", "-Werror", "-pedantic", "-I", str(b.dir),
             str(DATA / "fuzz_main.c"), str(b.dir / "fjr_controller.c"), "-o", str(exe), "-lm"])
    except RuntimeError as exc:
        if "asan" in str(exc).lower() or "libubsan" in str(exc).lower():
            pytest.skip(f"sanitizer runtime not installed: {exc}")
        raise
    proc = run([str(exe), "1000000"])
    assert "calls=1000000 nonfinite_tau=0 bad_state=0 bad_rc=0" in proc.stdout, proc.stdout
    assert "runtime error" not in proc.stderr and "AddressSanitizer" not in proc.stderr
    codes = [int(c) for c in proc.stdout.split("codes=")[1].split(",")]
    assert all(c > 0 for c in codes), codes  # every return code was exercised


# ---- Cortex-M4F --------------------------------------------------------------------------------

M4_ALLOWED = {"sinf", "cosf", "sincosf", "sqrtf", "fminf", "fmaxf"}


def _m4_undefined(tmp_path, src_dir, extra=()):
    obj = tmp_path / "m4.o"
    run([ARM_GCC, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", *M4_FLAGS, *extra, "-c",
         str(Path(src_dir) / "fjr_controller.c"), "-o", str(obj)])
    return set(undefined_symbols(obj, ARM_NM)), obj


@needs_arm
@pytest.mark.parametrize("n, law", [(1, "pbc_lse"), (2, "pbc_lse"), (4, "pbc_lse"), (2, "pbc")])
def test_cortex_m4_single_uses_float_math_only(build, tmp_path, n, law):
    b = build(n, law, "single")
    undefined, obj = _m4_undefined(tmp_path, b.dir, ("-Wdouble-promotion", "-Wfloat-conversion"))
    assert undefined <= M4_ALLOWED, undefined
    size = run([find_tool("arm-none-eabi-size") or "arm-none-eabi-size", str(obj)]).stdout.splitlines()[1].split()
    assert int(size[1]) == 0 and int(size[2]) == 0  # no data, no bss
    print(f"Cortex-M4F fjr_controller.o, {n} joints: text {size[0]} bytes")


@needs_arm
def test_cortex_m4_check_catches_double_code(build, tmp_path):
    """The double-math kernels with float data: what CasADi alone gives; the check flags it."""
    b = build(2, "pbc_lse", "double")
    work = tmp_path / "raw"
    work.mkdir()
    for name in ("fjr_controller.c", "fjr_controller.h"):
        text = (b.dir / name).read_text().replace("typedef double fjr_real;", "typedef float fjr_real;")
        (work / name).write_text(text)
    undefined, _ = _m4_undefined(tmp_path, work)
    assert not undefined <= M4_ALLOWED
    assert undefined & {"sin", "cos", "__aeabi_f2d", "__aeabi_dmul", "__aeabi_dadd", "sqrt"}
