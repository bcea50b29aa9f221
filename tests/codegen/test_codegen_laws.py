"""C for every law (issue 24): the paper's EGC and PID, the five practitioners' laws and a user's law file.

For each: the generated C (double) equals the CasADi law Function on 10^4 seeded states and
parameter sets (rtol 1e-12, atol 1e-12 times the sample's torque scale ``1 + max|tau|``); it
compiles with the strict flags for the host (gcc, clang) and, in single and double precision,
for the Cortex-M4F; it has no heap, no I/O, no static mutable data; ``fjr_params`` checks what
its header says it checks.  The compiled controllers are shared per law (session fixture).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from repo_paths import REPO

from fjr_symbolic.codegen import CodegenOptions, generate, write_files
from fjr_symbolic.codegen.generator import parameter_values
from fjr_symbolic.gains import default_gains, load_gains
from fjr_symbolic.laws import LawSpec, build_law_function, law_registry, param_sizes
from fjr_symbolic.model import build_model
from fjr_symbolic.robot import load_robot
from fjr_symbolic.target.host import (
    M4_FLAGS,
    ControllerLib,
    compile_object,
    compile_shared,
    data_symbols,
    find_tool,
    undefined_symbols,
)

pytestmark = pytest.mark.needs_cc

EXAMPLE = REPO / "docs" / "examples" / "my_tomei.py"
LAWS = ("egc", "pid", "pd_cgc", "pd_ogc", "pd_qbar", "torque_fb", "lqr", "my_tomei")
"""Every law whose C is new in issue 24 (PBC-LSE and PBC: tests/codegen/test_codegen_c.py)."""
QD = (0.6, 0.5)
SAMPLES = 10_000
FORBIDDEN = {"malloc", "calloc", "realloc", "free", "printf", "fprintf", "puts", "fopen", "abort", "exit"}


@dataclasses.dataclass
class Built:
    """A generated, compiled controller."""

    dir: Path
    lib: ControllerLib
    spec: LawSpec
    options: CodegenOptions


@pytest.fixture(scope="session")
def setup():
    robot = load_robot(None)
    registry = law_registry([EXAMPLE], build_model(robot))
    gains = load_gains(REPO / "docs" / "examples" / "my_tomei_gains.toml", user=registry.gain_classes())
    gains = default_gains(2).with_gains(*gains.user)
    return robot, registry, gains


@pytest.fixture(scope="session")
def built(setup, tmp_path_factory):
    robot, registry, gains = setup
    cache: dict = {}

    def make(law: str, precision: str = "double") -> Built:
        if (law, precision) not in cache:
            spec = registry.get(law)
            options = CodegenOptions(law=spec, qd=QD, precision=precision)
            out = tmp_path_factory.mktemp(f"law_{law}_{precision}")
            write_files(generate(robot, gains, options), out)
            so = compile_shared(out, out / "libfjr.so")
            cache[law, precision] = Built(out, ControllerLib(so, 2, spec, precision == "single"), spec, options)
        return cache[law, precision]

    return make


def _samples(setup, b: Built, rng):
    """10^4 states and parameter sets (each parameter scaled by exp(U(-0.5, 0.5)) around its default)."""
    robot, _, gains = setup
    n, count = 2, SAMPLES
    q = rng.uniform(-np.pi, np.pi, (count, n))
    s = {"q": q, "theta": q + rng.uniform(-0.3, 0.3, (count, n)), "dq": rng.uniform(-3, 3, (count, n)),
         "dtheta": rng.uniform(-3, 3, (count, n)), "z": rng.uniform(-0.2, 0.2, (count, n)),
         "qd": rng.uniform(-1, 1, (count, n)), "dt": np.full((count, 1), 1e-3)}
    s["qbar0"] = s["theta"]
    params = parameter_values(b.spec, robot, gains.for_law(b.spec.name, n), b.options)
    for k in param_sizes(b.spec, n):
        v = np.atleast_1d(np.asarray(params[k], dtype=float))
        if k == "newton_max_iter":
            s[k] = rng.integers(1, 6, (count, 1)).astype(float)
        elif k == "newton_tol":
            s[k] = 10.0 ** rng.uniform(-8, -2, (count, 1))
        else:
            s[k] = v[None, :] * np.exp(rng.uniform(-0.5, 0.5, (count, v.size)))
    return s


def _reference(b: Built, model, s):
    f = build_law_function(model, b.spec)
    count = s["q"].shape[0]
    args = {}
    for k in f.name_in():
        if k not in s:
            continue
        rows, cols = f.size_in(k)
        v = np.asarray(s[k], dtype=float)
        args[k] = v.T if cols == 1 else np.concatenate([r.reshape(rows, cols, order="F") for r in v], axis=1)
    out = f.map(count)(**args)
    return np.array(out["tau"]).T, np.array(out["z_dot"]).T


def _c(b: Built, s):
    lib, p = b.lib, b.lib.default_params()
    count = s["q"].shape[0]
    tau, zd, rcs = np.zeros((count, 2)), np.zeros((count, 2)), np.zeros(count, int)
    names = [f for f, _ in lib.Params._fields_]
    for i in range(count):
        lib.set_params(p, {k: s[k][i] for k in names if k in s})
        rcs[i], _, tau[i], zd[i] = lib.law_call(p, s["q"][i], s["theta"][i], s["dq"][i], s["dtheta"][i], s["z"][i],
                                                s["qbar0"][i])
    return rcs, tau, zd


@pytest.mark.parametrize("law", LAWS)
def test_the_c_law_equals_casadi_on_ten_thousand_inputs(setup, built, model2, law):
    b = built(law)
    s = _samples(setup, b, np.random.default_rng(2024))
    tau_ref, zd_ref = _reference(b, model2, s)
    rcs, tau, zd = _c(b, s)
    assert np.isin(rcs, (0, 4)).all()                      # FJR_OK (or FJR_E_NEWTON: Newton not converged)
    scale = 1.0 + np.max(np.abs(tau_ref), axis=1, keepdims=True)
    err = max(np.max(np.abs(tau - tau_ref) / (1e-12 * (np.abs(tau_ref) + scale))),
              np.max(np.abs(zd - zd_ref) / (1e-12 * (np.abs(zd_ref) + scale))))
    assert err <= 1.0, f"{law}: worst error {err:.3g} of the tolerance"
    assert np.max(np.abs(tau_ref)) > 1.0                   # the samples exercise the law


@pytest.mark.parametrize("cc", ["gcc", pytest.param("clang", marks=pytest.mark.needs_clang)])
@pytest.mark.parametrize("precision", ["double", "single"])
@pytest.mark.parametrize("law", LAWS)
def test_strict_host_compile_no_heap_no_static_data(built, tmp_path, law, precision, cc):
    b = built(law, precision)
    extra = ("-Wdouble-promotion", "-Wfloat-conversion") if precision == "single" else ()
    obj = compile_object(b.dir, tmp_path / "c.o", find_tool(cc), ("-O2", *extra))
    assert not set(undefined_symbols(obj)) & FORBIDDEN
    assert data_symbols(obj) == []
    if precision == "single":   # float math only: no double libm call
        assert not {"sin", "cos", "sqrt", "tanh"} & set(undefined_symbols(obj))


@pytest.mark.needs_arm
@pytest.mark.parametrize("precision", ["single", "double"])
@pytest.mark.parametrize("law", LAWS)
def test_cortex_m4f_compile_with_werror(built, tmp_path, law, precision):
    b = built(law, precision)
    obj = compile_object(b.dir, tmp_path / "m4.o", find_tool("arm-none-eabi-gcc"), ("-O2", *M4_FLAGS))
    undefined = set(undefined_symbols(obj, find_tool("arm-none-eabi-nm")))
    assert not undefined & FORBIDDEN
    if precision == "single":
        assert not {"__aeabi_f2d", "__aeabi_d2f", "sin", "cos"} & undefined, undefined


def test_headers_say_what_the_law_is(built):
    for law in LAWS:
        b = built(law)
        header = (b.dir / "fjr_controller.h").read_text()
        assert f"#define FJR_HAS_NEWTON {int(b.spec.uses_qbar)}" in header
        assert f"#define FJR_LAW_{b.spec.name.upper()} 1" in header
        assert ("fjr_real ep[FJR_NJ];" in header) is b.spec.uses_qbar
    lqr = (built("lqr").dir / "fjr_controller.h").read_text()
    assert "L[4 * FJR_NJ * FJR_NJ]" in lqr and "designed from the gains file's Q, R at q_d = [0.6, 0.5] rad" in lqr


PARAM_CASES = {"torque_fb": ("D", -0.1), "lqr": ("L", float("nan")), "my_tomei": ("Kp", float("inf")),
               "pd_cgc": ("Kd", 0.0), "pid": ("qd", float("nan"))}


@pytest.mark.parametrize("law", sorted(PARAM_CASES))
def test_fjr_params_refuses_what_the_header_refuses(built, law):
    b = built(law)
    lib = b.lib
    name, value = PARAM_CASES[law]
    p = lib.default_params()
    s = lib.State()
    zero = np.zeros(2)
    assert lib.reset(s, p, zero, zero) == 0
    good = lib.step(s, p, zero, zero, zero, zero)
    assert good[0] == 0
    field = getattr(p, name)
    field[0] = value
    rc, tau = lib.step(s, p, zero, zero, zero, zero)
    assert rc == 1 and np.all(tau == 0)                    # FJR_E_PARAM, tau = 0


def test_a_non_finite_law_state_is_reset(built):
    lib = built("pid").lib
    p, s = lib.default_params(), lib.State()
    zero = np.zeros(2)
    lib.reset(s, p, zero, zero)
    s.z[1] = float("nan")
    rc, tau = lib.step(s, p, zero, zero, zero, zero)
    assert rc == 3 and np.all(tau == 0) and list(s.z) == [0.0, 0.0]   # FJR_E_STATE: z re-initialised
