"""Negative tests of fjr verify: a deliberately broken law, model or library function makes exactly
the intended obligations fail (the broken step, plus the conclusions whose premise it is).

Every break acts end to end: a law variant is the law verified, a model variant is applied to
the symbolic and the numeric model (the plant, the law's model and every check see it), and a
broken library function (Newton (11), J_qbar (14), sat (17), theta_d (51)) replaces the
package's function everywhere the package holds it -- in the laws (the controller) as well as in
the checks (:func:`library_function_replaced`), not only inside one check.  The one exception
is ``sgn_doubled``: the set-valued sgn of the proof is not a library function (the checks use
``casadi.sign``), so it is passed to the checks only."""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass, fields, replace

import casadi as ca
import pytest

from fjr_symbolic import energy
from fjr_symbolic.laws import common
from fjr_symbolic.laws.common import LawOutput
from fjr_symbolic.laws.pbc_lse import pbc_lse
from fjr_symbolic.model import FJRModel
from fjr_symbolic.robot import load_robot
from fjr_symbolic.verify import verify

SAMPLES = 2000
_ORIGINAL_J_QBAR = energy.J_qbar


@contextlib.contextmanager
def library_function_replaced(original: Callable, broken: Callable) -> Iterator[list[str]]:
    """Replace ``original`` by ``broken`` in every loaded ``fjr_symbolic`` module that holds it
    (the laws, the energy module, the checks); yields the ``module.name`` places patched."""
    patched = []
    for mod in list(sys.modules.values()):
        if getattr(mod, "__name__", "").startswith("fjr_symbolic"):
            for name, value in list(vars(mod).items()):
                if value is original:
                    setattr(mod, name, broken)
                    patched.append((mod, name))
    try:
        yield [f"{m.__name__}.{n}" for m, n in patched]
    finally:
        for mod, name in patched:
            setattr(mod, name, original)


# ---- broken laws (same signature as the law expression builders) -----------------------------
def flipped_u(model, s, scheme):
    """u of (32) with the wrong sign: theta'^T u >= 0."""
    out = pbc_lse(model, s, scheme)
    u = out.terms["u"]
    return LawOutput(out.tau - 2 * u, out.z_dot, {**out.terms, "u": -u})


def dropped_kh_g(model, s, scheme):
    """(29) without its K_H H g(q_bar) term."""
    out = pbc_lse(model, s, scheme)
    return LawOutput(out.tau - s.gains["KH"] * out.terms["H"] * model.at(model.g, q=s.qbar), out.z_dot, out.terms)


def no_transpose(model, s, scheme):
    """The proxy torque with J_qbar instead of J_qbar^T."""
    out = pbc_lse(model, s, scheme)
    wrong = ca.mtimes(energy.J_qbar(model, s.qbar), s.gains["Gamma"] * out.terms["sat"])
    return LawOutput(out.tau - out.terms["proxy_torque"] + wrong, out.z_dot, out.terms)


def slow_proxy(model, s, scheme):
    """e_p' of (25) halved: no longer solves (24)."""
    out = pbc_lse(model, s, scheme)
    return LawOutput(out.tau, 0.5 * out.z_dot, out.terms)


# ---- broken models (applied to the symbolic and the numeric model) ----------------------------
def coriolis_doubled(m):
    return replace(m, C=2 * m.C)


def coriolis_not_skew(m):
    """C + D with D q' = 0 but D not skew: the plant is unchanged, only P2 breaks."""
    D = ca.SX.zeros(m.n, m.n)
    D[0, 0] = m.dq[1]
    D[0, 1] = -m.dq[0]
    return replace(m, C=m.C + D)


def gravity_offset(m):
    return replace(m, g=m.g + 0.3)


def phantom_potential(m):
    """A potential that is not the chain's: U_g - 0.5 cos(q_n), with g and J_g its AD (self-consistent,
    so the AD identities hold); the plant, the law and every check see it.  Only the hand-derived g,
    J_g of the planar kinematics (verify/planar_reference.py) can catch it."""
    U = m.U_g - 0.5 * ca.cos(m.q[m.n - 1])
    g = ca.gradient(U, m.q)
    return replace(m, U_g=U, g=g, J_g=ca.jacobian(g, m.q))


def hessian_scaled(m):
    return replace(m, J_g=1.2 * m.J_g)


def inertia_negative(m):
    return replace(m, M=-m.M, C=-m.C)


def inertia_asymmetric(m):
    E = ca.SX.zeros(m.n, m.n)
    E[0, 1] = 0.01
    return replace(m, M=m.M + E)


def soft_springs(m):
    return replace(m, K=0.25 * m.K)


def friction_active(m):
    return replace(m, tau_fl=-m.tau_fl)


@dataclass(frozen=True, eq=False)
class CubicSpringModel(FJRModel):
    """tau_c no longer the gradient of U_c = 1/2 phi^T K phi."""

    def tau_c(self, phi):
        return self.K * phi + 0.5 * phi ** 3


def cubic_spring(m):
    return CubicSpringModel(**{f.name: getattr(m, f.name) for f in fields(FJRModel)})


# ---- broken foundation functions ---------------------------------------------------------------
def newton_wrong_sign(model, theta, qbar0, tol, max_iter, cap=8):
    """Newton (11) stepping uphill."""
    qbar, done, iters = qbar0, ca.SX(0), ca.SX(0)
    for j in range(1, cap + 1):
        step = ca.solve(model.J_t(qbar), energy.static_residual(model, qbar, theta))
        active = ca.logic_and(j <= max_iter, ca.logic_not(done))
        qbar = qbar + ca.if_else(active, step, ca.SX.zeros(model.n))
        iters = iters + active
        done = ca.logic_or(done, ca.logic_and(active, ca.norm_2(step) < tol))
    return qbar, done, iters


def j_qbar_transposed(model, qbar):
    return _ORIGINAL_J_QBAR(model, qbar).T


def sat_wide(z):
    return ca.fmin(2, ca.fmax(-2, z))


def sgn_doubled(x):
    return 2 * ca.sign(x)


def theta_d_rigid(model, qd):
    return qd


LASALLE = {"bounded_signals", "invariant_set_rest", "lasalle_equilibrium"}
"""(43), (45), (50)-(51): they stand on (42) through their premises, so every break of (42) fails them."""
REST = {"rest_balance", "sat_zero", "proxy_rest"}
"""(46)-(50): they stand on P4, (10) and the law at rest; a break of those (or of the law's proxy torque) fails
them, and LaSalle with them."""

CASES = {
    # name: (override, failing obligations); the conclusions (35), (43)-(51) that stand on
    # the broken step, and the discrete-time obligations the break also affects (commented)
    "flipped_u": ({"law": flipped_u}, {"energy_rate_term_dissipative", "lyapunov_nonincreasing"} | LASALLE),
    "dropped_kh_g": ({"law": dropped_kh_g}, {"lyapunov_rate", "lyapunov_nonincreasing"} | LASALLE),
    # the proxy torque J_qbar Gamma y: (47) is not the law at rest
    "no_transpose": ({"law": no_transpose}, {"lyapunov_rate", "lyapunov_nonincreasing"} | LASALLE | REST),
    # e_p' halved: its rates are not those of (25), nor is it -Kd^-1 Kp e_p at sat = 0 (49)
    "slow_proxy": ({"law": slow_proxy}, {"proxy_solves_implicit", "lyapunov_rate", "lyapunov_nonincreasing",
                                         "proxy_discretisation", "proxy_rest"} | LASALLE),
    "coriolis_doubled": ({"model_variant": coriolis_doubled},
                         {"skew_symmetry", "energy_rate", "lyapunov_rate", "lyapunov_nonincreasing"} | LASALLE),
    "coriolis_not_skew": ({"model_variant": coriolis_not_skew}, {"skew_symmetry"}),
    "gravity_offset": ({"model_variant": gravity_offset},
                       {"gravity_gradient", "static_gradient", "energy_nonnegative", "energy_rate",
                        "lyapunov_rate", "lyapunov_nonincreasing", "lyapunov_positive"} | LASALLE | REST),
    "phantom_potential": ({"model_variant": phantom_potential},
                          {"gravity_gradient", "gravity_hessian", "total_hessian", "static_gradient",
                           "total_hessian_positive", "energy_nonnegative", "lyapunov_nonincreasing",
                           "lyapunov_positive"} | LASALLE | REST),
    "hessian_scaled": ({"model_variant": hessian_scaled},
                       {"gravity_hessian", "total_hessian", "total_hessian_positive", "implicit_derivative",
                        "energy_nonnegative", "lyapunov_nonincreasing", "lyapunov_positive"} | LASALLE | REST),
    # -M: also the linearised plant is unstable
    "inertia_negative": ({"model_variant": inertia_negative},
                         {"inertia_positive", "energy_nonnegative", "lyapunov_nonincreasing", "lyapunov_positive",
                          "sampled_data_stable"} | LASALLE),
    "inertia_asymmetric": ({"model_variant": inertia_asymmetric},
                           {"inertia_symmetric", "inertia_positive", "energy_nonnegative", "energy_rate",
                            "lyapunov_rate", "lyapunov_nonincreasing", "lyapunov_positive"} | LASALLE),
    # A1 fails: no Newton certificate
    "soft_springs": ({"model_variant": soft_springs},
                     {"total_hessian_positive", "newton_fixed_point", "energy_nonnegative", "equilibrium",
                      "lyapunov_nonincreasing", "lyapunov_positive", "newton_cap"}
                     | LASALLE | REST),
    # negative link friction also destabilises the linearised loop
    "friction_active": ({"model_variant": friction_active},
                        {"friction_dissipative", "lyapunov_nonincreasing", "sampled_data_stable"} | LASALLE),
    "cubic_spring": ({"model_variant": cubic_spring},
                     {"spring_gradient", "spring_hessian", "static_gradient", "implicit_derivative",
                      "energy_nonnegative", "energy_rate", "lyapunov_rate", "lyapunov_nonincreasing",
                      "equilibrium", "lyapunov_positive"} | LASALLE | REST),
    # the library's own Newton, J_qbar, sat and theta_d are swapped, so the laws (and the firmware) use them too
    "newton_wrong_sign": ({"library": (energy.newton_qbar, newton_wrong_sign)},
                          {"newton_fixed_point", "equilibrium", "lasalle_equilibrium", "newton_cap"}),
    "j_qbar_transposed": ({"library": (energy.J_qbar, j_qbar_transposed)}, {"implicit_derivative"}),
    # sat is not the clip: (48) (sat = 0 iff its argument is 0) loses its premise
    "sat_wide": ({"library": (common.sat, sat_wide)},
                 {"sat_sgn", "proxy_solves_implicit", "lyapunov_nonincreasing", "proxy_rest", "sat_zero"} | LASALLE),
    "sgn_doubled": ({"sgn": sgn_doubled}, {"sign_lemma", "lyapunov_nonincreasing"} | LASALLE),
    "theta_d_rigid": ({"library": (energy.theta_d, theta_d_rigid)}, {"equilibrium", "lasalle_equilibrium"}),
}
"""Case -> (how it is broken, the obligations that must fail).  In the J_qbar case the law and the
Lyapunov checks use the same transposed J_qbar, so only (13)-(14), which ties J_qbar to the
implicit derivative of (9), can tell."""

LIBRARY_REACH = {"newton_wrong_sign": "fjr_symbolic.laws.newton_qbar",
                 "j_qbar_transposed": "fjr_symbolic.laws.pbc_lse.J_qbar",
                 "sat_wide": "fjr_symbolic.laws.common.sat", "theta_d_rigid": "fjr_symbolic.laws.pid.theta_d"}
"""Where each broken library function must reach: the law's own module (so the controller uses it)."""


class BrokenRuns:
    """The report of each broken variant on the built-in robot, computed once per module, and
    where each broken library function was put."""

    def __init__(self) -> None:
        self.robot = load_robot(None)
        self.reports: dict = {}
        self.places: dict[str, list[str]] = {}

    def __call__(self, case: str):
        if case not in self.reports:
            how = dict(CASES[case][0])
            if "library" in how:
                original, broken = how.pop("library")
                with library_function_replaced(original, broken) as places:
                    self.reports[case] = verify(self.robot, samples=SAMPLES, **how)
                self.places[case] = places
            else:
                self.reports[case] = verify(self.robot, samples=SAMPLES, **how)
        return self.reports[case]


@pytest.fixture(scope="module")
def reports() -> BrokenRuns:
    """The broken variants' reports (lazily, once per module)."""
    return BrokenRuns()


@pytest.mark.parametrize("case", sorted(LIBRARY_REACH))
def test_broken_library_function_reaches_the_law(reports: BrokenRuns, case: str) -> None:
    """The replacement is end to end: the law's own module held the broken function during the run."""
    reports(case)
    assert LIBRARY_REACH[case] in reports.places[case]


@pytest.mark.parametrize("case", sorted(CASES))
def test_broken_variant_fails_exactly_the_intended_obligations(reports, case: str) -> None:
    _, expected = CASES[case]
    report = reports(case)
    failed = {o.name for o in report.failed}
    assert failed == expected, report.failure_message()
    assert not report.passed
    message = report.failure_message()
    for name in expected:
        assert name in message


def test_library_functions_are_restored(reports: BrokenRuns) -> None:
    reports("sat_wide")
    assert energy.J_qbar is _ORIGINAL_J_QBAR and common.sat(ca.DM(3.0)) == 1


def test_every_obligation_has_a_negative_test() -> None:
    """Here or in test_verify_rest_negative.py (the obligations of issue 16); A3 (44) in test_verify_rest.py."""
    from test_verify_rest_negative import CASES as REST_CASES

    from fjr_symbolic.verify import obligation_names
    covered = set().union(*(expected for _, expected in (*CASES.values(), *REST_CASES.values())))
    # the findings (A3 (44), the actuator bound) never fail a report: test_verify_rest.py, test_actuator.py
    assert covered == set(obligation_names()) - {"a3_assumption", "actuator_bound"}


@pytest.mark.parametrize("case", ["coriolis_not_skew", "dropped_kh_g", "no_transpose", "gravity_offset",
                                  "phantom_potential"])
def test_exact_check_itself_catches_the_break(reports, case: str) -> None:
    """The SymPy residual is nonzero (method exact), not only the samples."""
    report = reports(case)
    target = {"coriolis_not_skew": "skew_symmetry", "dropped_kh_g": "lyapunov_rate",
              "no_transpose": "lyapunov_rate", "gravity_offset": "gravity_gradient",
              "phantom_potential": "gravity_gradient"}[case]
    rec = report[target]
    assert not rec.passed and rec.method.value == "exact"
    assert "nonzero after simplification" in rec.detail


def test_by_construction_checks_are_shown_but_not_counted(robot2) -> None:
    """A check that cannot fail for the library's models is listed apart and left out of the count; one
    that compares against an independent form (the hand-derived planar g) is counted."""
    from fjr_symbolic.verify import verify
    report = verify(robot2, samples=300, only=("gravity_gradient", "spring_gradient", "spring_hessian"))
    by_name = {o.name: o for o in report.obligations}
    assert by_name["spring_gradient"].by_construction and by_name["spring_hessian"].by_construction
    assert not by_name["gravity_gradient"].by_construction
    assert "(1/1 obligations, 2 more hold by construction" in report.table()
