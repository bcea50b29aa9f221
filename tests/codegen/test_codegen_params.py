"""The generated C checks the cheap discrete conditions of its run-time gains itself (issue 25).

Through the C API (``fjr_reset`` / ``fjr_step``, ctypes): gains whose Kd_i/Kp_i or S_i is below dt/2 are
refused with ``FJR_E_PARAM``, the verified defaults are accepted, and the Newton certificate's premise
agrees with :func:`fjr_symbolic.conditions.guaranteed_speed` over a grid of run-time settings.  The
header lists what the C checks itself and what only ``fjr verify`` covers."""

from __future__ import annotations

import itertools
import re

import numpy as np
import pytest

from fjr_symbolic.codegen import CodegenOptions, generate, write_files
from fjr_symbolic.conditions import guaranteed_speed, planar_newton_constants
from fjr_symbolic.defaults import DTHETA_MAX
from fjr_symbolic.gains import paper_gains
from fjr_symbolic.robot import load_robot
from fjr_symbolic.target import ControllerLib, compile_shared

pytestmark = pytest.mark.needs_cc

FJR_OK, FJR_E_PARAM = 0, 1


@pytest.fixture(scope="module", params=["double", "single"])
def lib(request, tmp_path_factory) -> ControllerLib:
    out = tmp_path_factory.mktemp(f"params_{request.param}")
    write_files(generate(load_robot(None), paper_gains(2), CodegenOptions(precision=request.param,
                                                                         qd=(0.6, 0.5))), out)
    return ControllerLib(compile_shared(out, out / "libfjr.so"), 2, "pbc_lse", request.param == "single")


def _codes(lib: ControllerLib, values: dict) -> tuple[int, int, np.ndarray]:
    p = lib.default_params()
    lib.set_params(p, values)
    s = lib.State()
    z = np.zeros(2)
    rc_reset = lib.reset(s, p, z, z)
    good = lib.default_params()
    s2 = lib.State()
    assert lib.reset(s2, good, z, z) == FJR_OK
    rc_step, tau = lib.step(s2, p, z, np.array([0.01, 0.0]), z, z)
    return rc_reset, rc_step, tau


def test_the_verified_defaults_are_accepted(lib) -> None:
    rc_reset, rc_step, _ = _codes(lib, {})
    assert rc_reset == FJR_OK and rc_step == FJR_OK


@pytest.mark.parametrize("joint", [0, 1])
def test_kd_over_kp_below_half_dt_is_refused(lib, joint: int) -> None:
    kp = np.array([55.0, 16.0])
    kd = np.array([4.3, 0.5])
    for ratio, accepted in ((0.49e-3, False), (0.51e-3, True)):     # dt/2 = 0.5 ms
        k = kd.copy()
        k[joint] = ratio * kp[joint]
        rc_reset, rc_step, tau = _codes(lib, {"Kd": k})
        assert (rc_reset, rc_step) == ((FJR_OK, FJR_OK) if accepted else (FJR_E_PARAM, FJR_E_PARAM)), ratio
        if not accepted:
            assert np.all(tau == 0)


def test_s_below_half_dt_and_dt_above_the_bound_are_refused(lib) -> None:
    assert _codes(lib, {"S": [0.31, 0.49e-3]})[:2] == (FJR_E_PARAM, FJR_E_PARAM)
    assert _codes(lib, {"S": [0.31, 0.51e-3]})[:2] == (FJR_OK, FJR_OK)
    # the same gains at a longer period: 2 Kd_2 / Kp_2 = 2 * 0.5 / 16 = 62.5 ms
    assert _codes(lib, {"dt": 0.064})[1] == FJR_E_PARAM
    assert _codes(lib, {"dt": 0.005})[1] == FJR_OK


def test_the_newton_premise_agrees_with_the_certificate(lib) -> None:
    """The C's check against guaranteed_speed(...) >= 10 rad/s on a grid (away from the boundary by 1 %)."""
    robot = load_robot(None)
    k = planar_newton_constants(robot.gravity_coefficients(), robot.vector("stiffness"), robot.gravity_hessian_bound())
    seen = set()
    for tol, cap, dt in itertools.product((1e-9, 1e-6, 1e-4, 1e-3, 1e-2), (1, 2, 3, 5, 8), (1e-4, 1e-3, 4e-3)):
        v = guaranteed_speed(k, tol, cap, dt, 2)
        if abs(v - DTHETA_MAX) < 0.01 * DTHETA_MAX:
            continue
        rc = _codes(lib, {"newton_tol": tol, "newton_max_iter": cap, "dt": dt})[1]
        # accepted settings may still end in FJR_E_NEWTON here (the reset's q_bar met only the default 1e-3)
        assert (rc == FJR_E_PARAM) is (v < DTHETA_MAX), (tol, cap, dt, v, rc)
        seen.add(rc == FJR_E_PARAM)
    assert seen == {True, False}     # the grid has both sides


def test_the_header_lists_what_the_c_checks() -> None:
    h = generate(load_robot(None), paper_gains(2), CodegenOptions()).files["fjr_controller.h"]
    assert "What fjr_check_params refuses with FJR_E_PARAM" in h
    assert "dt < 2 min(S_i, Kd_i/Kp_i)" in h and "|theta'| <= 10 rad/s" in h
    only = re.sub(r"\s*\n \*\s*", " ", h[h.index("Only `fjr verify` covers"):])
    assert "sampled-data stability" in only and "precision criterion" in only and "actuator bound" in only
