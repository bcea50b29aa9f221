"""Accuracy of ``identify`` on robots it was never developed on (tests/data/identify/, see make_heldout.py).

The held-out robots are seeded random draws committed before the identification was written
and never adjusted; the identification was developed and its settings (filter rule, weights,
condition limit) chosen on the shipped robots only.  Each experiment is the issue's: an
excitation designed on the *prior* (not the true robot), rehearsed on the true robot by the
motor-side PD, 30 s at 1 kHz, encoders of 65,536 counts/rev on the links and 1.6e6 per
link-side revolution on the motors, 0.5 % torque noise, no velocity columns.
History, for honesty: the first run of this test (before the Coulomb columns were computed from a
wider-band velocity and filtered like the torque) failed J on heldout_2dof (4.7 % > 4 %); the
cause was then diagnosed and the fix chosen and measured on the shipped robots only
(``FRICTION_BANDWIDTH`` in fjr_symbolic/identify/log.py), and no file here was changed. Later (issue 22)
the same parallel filtering was extended to every regressor column (``REGRESSOR_BANDWIDTH``), chosen on
the spatial development arm; these files were again not changed.
Tolerances are the issue's: M 2 %, g 1 % (relative, worst over 300 random q), K 1 %, J 4 %,
viscous friction 20 %, torque NRMSE on a separate validation log below 5 %.  Each test also holds
the measured figure (``benchmarks/bench_identify.py`` records it for docs/guide/identification.md)
to about twice its value (``MEASURED``): the issue's limits alone passed a motor viscous friction
10 % off where 0.71 % is measured.
"""

from __future__ import annotations

import numpy as np
import pytest
from identify_helpers import DATA, excitation_log, model_errors

from fjr_symbolic.identify import build_regressor, identify, lumped_parameters, validate
from fjr_symbolic.robot import load_robot

HELD_OUT = ("heldout_2dof", "heldout_3dof_a", "heldout_3dof_b")
MEASURED = {"M": 4e-3, "g": 1e-3, "stiffness": 3e-4, "motor_inertia": 1e-2, "motor_viscous": 1.5e-2,
            "link_viscous": 0.15, "nrmse": 5e-3}
"""About twice the worst figure measured over the three robots (printed by ``pytest -s``): M 0.169 %,
g 0.043 %, K 0.01 %, J 0.42 %, motor viscous 0.71 %, link viscous 6.63 %, validation NRMSE 0.20 %."""


@pytest.fixture(scope="module", params=HELD_OUT)
def case(request, tmp_path_factory):
    name = request.param
    true = load_robot(DATA / f"{name}.toml")
    prior = load_robot(DATA / f"{name}_prior.toml")
    reg = build_regressor(prior)
    tmp = tmp_path_factory.mktemp(name)
    fit = excitation_log(prior, true, tmp / "fit.csv", seed=0, regressor=reg)
    check = excitation_log(prior, true, tmp / "validate.csv", seed=1, regressor=reg)
    result = identify(prior, [fit], regressor=reg)
    return name, true, result, validate(result, [check], regressor=reg)


def _relative(result, true, kind):
    pt, n = lumped_parameters(true), true.n
    idx = [result.base.names.index(f"{kind}_{i + 1}") for i in range(n)]
    return np.abs(result.pi[idx] - pt[idx]) / pt[idx]


@pytest.mark.slow
def test_inertia_and_gravity(case):
    name, true, result, _ = case
    err_m, err_g = model_errors(result.robot, true)
    print(f"{name}: M {100 * err_m:.3f} %, g {100 * err_g:.3f} %")
    assert err_m < 0.02 and err_m < MEASURED["M"]
    assert err_g < 0.01 and err_g < MEASURED["g"]


@pytest.mark.slow
@pytest.mark.parametrize(("kind", "tol"), [("stiffness", 0.01), ("motor_inertia", 0.04),
                                           ("motor_viscous", 0.20), ("link_viscous", 0.20)])
def test_drive_parameters(case, kind, tol):
    name, true, result, _ = case
    err = _relative(result, true, kind)
    print(f"{name}: {kind} worst {100 * err.max():.2f} %")
    assert np.all(err < tol), f"{kind}: {np.round(100 * err, 2)} %"
    assert np.all(err < MEASURED[kind]), f"{kind}: {np.round(100 * err, 2)} %, more than twice the docs' figure"


@pytest.mark.slow
def test_validation_torque_fit(case):
    name, _, result, validation = case
    worst = max(float(tr.nrmse.max()) for tr in validation)
    print(f"{name}: validation NRMSE worst {100 * worst:.2f} %, fit {100 * max(v.max() for v in result.fit_nrmse.values()):.2f} %")
    assert worst < 0.05 and worst < MEASURED["nrmse"]
