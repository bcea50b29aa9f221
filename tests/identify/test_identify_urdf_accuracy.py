"""Accuracy of ``identify`` on two spatial arms it was never developed on (tests/data/identify_urdf/, see
make_arms.py): ``heldout_vertical`` (a vertical first axis) and ``heldout_offdiag`` (off-diagonal link
inertias, a tool flange fixed to the last link).

Both were generated, with the development arm, before the URDF identification was written, and never
adjusted; the identification was developed and its settings chosen on ``dev_yse`` and the SO-100 only.
Each experiment is the issue's: an excitation designed on the *prior* (rough inertials, true geometry),
rehearsed on the true arm by the motor-side PD, 30 s at 1 kHz, encoders of 65,536 counts/rev on the links
and 1.6e6 per link-side revolution on the motors, 0.5 % torque noise, no velocity columns; a second,
differently seeded excitation is the validation log.  M(q) and g(q) are compared with Pinocchio on the
written URDF against the true URDF.  Tolerances are the issue's: M 2 %, g 1 % (relative, worst over
300 random q), K 1 %, J 4 %, torque NRMSE on the validation log below 5 %.
"""

from __future__ import annotations

import numpy as np
import pytest
from identify_helpers import DATA_URDF, excitation_log, pinocchio_model_errors

from fjr_symbolic.identify import build_regressor, identify, lumped_parameters, validate
from fjr_symbolic.identify.robot_file import identified_files
from fjr_symbolic.robot import load_robot

HELD_OUT = ("heldout_vertical", "heldout_offdiag")


@pytest.fixture(scope="module", params=HELD_OUT)
def case(request, tmp_path_factory):
    name = request.param
    true = load_robot(DATA_URDF / f"{name}.toml")
    prior = load_robot(DATA_URDF / f"{name}_prior.toml")
    reg = build_regressor(prior)
    tmp = tmp_path_factory.mktemp(name)
    fit = excitation_log(prior, true, tmp / "fit.csv", seed=0, regressor=reg)
    check = excitation_log(prior, true, tmp / "validate.csv", seed=1, regressor=reg)
    result = identify(prior, [fit], regressor=reg)
    validation = validate(result, [check], regressor=reg)
    for path, text in identified_files(result, tmp / "arm.toml", validation):
        path.write_text(text)
    return name, true, result, validation, load_robot(tmp / "arm.toml")


def _relative(result, written, true, kind):
    pt, pw, n = lumped_parameters(true), lumped_parameters(written), true.n
    idx = [result.base.names.index(f"{kind}_{i + 1}") for i in range(n)]
    return np.abs(pw[idx] - pt[idx]) / pt[idx]


@pytest.mark.slow
def test_inertia_and_gravity(case):
    name, true, _, _, written = case
    err_m, err_g = pinocchio_model_errors(written, true)
    print(f"{name}: M {100 * err_m:.3f} %, g {100 * err_g:.3f} %")
    assert err_m < 0.02
    assert err_g < 0.01


@pytest.mark.slow
@pytest.mark.parametrize(("kind", "tol"), [("stiffness", 0.01), ("motor_inertia", 0.04)])
def test_drive_parameters(case, kind, tol):
    name, true, result, _, written = case
    err = _relative(result, written, true, kind)
    others = {k: f"{100 * _relative(result, written, true, k).max():.2f} %" for k in
              ("motor_viscous", "motor_coulomb", "link_viscous", "link_coulomb")}
    print(f"{name}: {kind} worst {100 * err.max():.3f} % (frictions, not asserted: {others})")
    assert np.all(err < tol), f"{kind}: {np.round(100 * err, 3)} %"


@pytest.mark.slow
def test_validation_torque_fit(case):
    name, _, result, validation, _ = case
    worst = max(float(tr.nrmse.max()) for tr in validation)
    link = max(float(tr.link_nrmse.max()) for tr in validation)
    print(f"{name}: validation NRMSE worst {100 * worst:.3f} % (link side {100 * link:.3f} %), "
          f"fit {100 * max(v.max() for v in result.fit_nrmse.values()):.3f} %, {result.base.r} base parameters, "
          f"condition number {result.condition:.3g}")
    assert worst < 0.05
