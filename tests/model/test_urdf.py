"""URDF-backed robot files (issue 12): planar equivalence, Pinocchio check, A1 bounds, bad input."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from urdf_helpers import (
    PANDA_URDF,
    package_urdf,
    planar_urdf,
    write_panda_robot,
    write_planar_urdf_robot,
    write_so100_robot,
)

from fjr_symbolic.cli import main
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import LawName, paper_gains
from fjr_symbolic.laws import build_law_function
from fjr_symbolic.model import build_model, trig_bound
from fjr_symbolic.robot import UrdfRobotDescription, builtin_robot_path, load_robot
from fjr_symbolic.sim import Scenario, Simulator

PLANAR = {2: "nankai_2dof", 3: "planar_3dof"}


@pytest.fixture(scope="module", params=[2, 3])
def planar_pair(request, tmp_path_factory):
    """(planar TOML robot, equivalent URDF-backed robot) for 2 and 3 joints."""
    planar = load_robot(builtin_robot_path(PLANAR[request.param]))
    urdf = load_robot(write_planar_urdf_robot(planar, tmp_path_factory.mktemp(f"planar{request.param}")))
    assert isinstance(urdf, UrdfRobotDescription)
    return planar, urdf


def _fn(model, *exprs):
    return ca.Function("f", [model.q, model.dq], list(exprs))


def test_planar_urdf_same_M_g(planar_pair):
    planar, urdf = planar_pair
    a, b = build_model(planar), build_model(urdf)
    fa, fb = _fn(a, a.M, a.g, a.U_g, ca.mtimes(a.C, a.dq)), _fn(b, b.M, b.g, b.U_g, ca.mtimes(b.C, b.dq))
    rng = np.random.default_rng(1)
    for _ in range(100):
        q, dq = rng.uniform(-np.pi, np.pi, planar.n), rng.uniform(-3, 3, planar.n)
        for x, y in zip(fa(q, dq), fb(q, dq)):
            np.testing.assert_allclose(np.array(y), np.array(x), rtol=0, atol=1e-12)


def test_planar_urdf_a1_bound_equals_vertex_certificate(planar_pair):
    """The trigonometric bound is above the exact vertex value (a true upper bound) and tight here."""
    planar, urdf = planar_pair
    m = build_model(urdf)
    exact = planar.gravity_hessian_bound()
    assert m.jg_bound_method == "trig"
    assert exact <= m.jg_bound <= exact * (1 + 1e-9)
    assert m.jg_sampled <= exact


def test_trig_bound_refuses_a_non_trigonometric_potential():
    q = ca.SX.sym("q", 2)
    ok = ca.Function("u", [q], [ca.cos(q[0]) * ca.sin(q[1])])
    assert trig_bound(ok, 2, "<t>") == pytest.approx(np.linalg.eigvalsh(np.array([[0.25, 0.25], [0.25, 0.25]]) * 4)[-1],
                                                     rel=1e-9)
    for bad in (ca.cos(2 * q[0]), q[0] ** 2):
        with pytest.raises(FJRInputError, match="not a trigonometric polynomial"):
            trig_bound(ca.Function("u", [q], [bad]), 2, "<t>")


def test_planar_urdf_same_law(planar_pair):
    planar, urdf = planar_pair
    n = planar.n
    gains = paper_gains(n).pbc_lse
    fa = build_law_function(build_model(planar), LawName.PBC_LSE)
    fb = build_law_function(build_model(urdf), LawName.PBC_LSE)
    rng = np.random.default_rng(2)
    for _ in range(50):
        q = rng.uniform(-1, 1, n)
        args = {"q": q, "theta": q + rng.uniform(-0.05, 0.05, n), "dq": rng.uniform(-1, 1, n),
                "dtheta": rng.uniform(-1, 1, n), "z": rng.uniform(-0.1, 0.1, n), "qbar0": q, "qd": rng.uniform(-1, 1, n),
                "dt": 1e-3, **{k: np.asarray(v, dtype=float) for k, v in gains.arrays().items()},
                "KH": gains.KH, "newton_tol": gains.newton_tol, "newton_max_iter": gains.newton_max_iter}
        args = {k: v for k, v in args.items() if k in fa.name_in()}
        ra, rb = fa.call(args), fb.call(args)
        for key in ("tau", "qbar", "z_dot"):
            x, y = np.array(ra[key]).ravel(), np.array(rb[key]).ravel()
            np.testing.assert_allclose(y, x, rtol=1e-12, atol=1e-12 * (1 + np.abs(x).max()))


def test_planar_urdf_same_simulation(planar_pair):
    planar, urdf = planar_pair
    n = planar.n
    sc = Scenario(qd=(0.6, 0.5, 0.3)[:n], duration=0.5)
    a = Simulator(planar, LawName.PBC_LSE, sc, backend="interpreted").run(paper_gains(n))
    b = Simulator(urdf, LawName.PBC_LSE, sc, backend="interpreted").run(paper_gains(n))
    assert np.abs(a.q - a.q[:, :1]).max() > 0.1  # the arm moved
    for x, y in ((a.q, b.q), (a.theta, b.theta), (a.tau, b.tau)):
        np.testing.assert_allclose(y, x, rtol=0, atol=1e-12 * (1 + np.abs(x).max()))


def test_urdf_plant_parameters_are_used(planar_pair):
    """The simulator's plant vector of a URDF robot (gravity + drives) changes the run (negative test)."""
    _, urdf = planar_pair
    sim = Simulator(urdf, LawName.PBC_LSE, Scenario(qd=(0.6, 0.5, 0.3)[:urdf.n], duration=0.2), backend="interpreted")
    stiffer = dataclasses.replace(urdf, joints=tuple(dataclasses.replace(j, drive=dataclasses.replace(
        j.drive, stiffness=2 * j.drive.stiffness)) for j in urdf.joints))
    a, b = sim.run(paper_gains(urdf.n)), sim.run(paper_gains(urdf.n), stiffer)
    assert np.abs(a.q - b.q).max() > 1e-4


@pytest.mark.needs_cc
def test_planar_urdf_same_generated_c(planar_pair, tmp_path):
    from fjr_symbolic.codegen import CodegenOptions, generate, write_files
    from fjr_symbolic.target.host import ControllerLib, compile_shared

    planar, urdf = planar_pair
    n = planar.n
    libs = []
    for label, robot in (("planar", planar), ("urdf", urdf)):
        out = tmp_path / label
        write_files(generate(robot, paper_gains(n), CodegenOptions()), out)
        libs.append(ControllerLib(compile_shared(out, out / "libfjr.so"), n, "pbc_lse"))
    pa, pb = libs[0].default_params(), libs[1].default_params()
    rng = np.random.default_rng(3)
    for _ in range(200):
        q = rng.uniform(-1, 1, n)
        args = (q, q + rng.uniform(-0.05, 0.05, n), rng.uniform(-1, 1, n), rng.uniform(-1, 1, n),
                rng.uniform(-0.1, 0.1, n), q)
        ra, rb = libs[0].law_call(pa, *args), libs[1].law_call(pb, *args)
        assert ra[0] == rb[0]
        for x, y in zip(ra[1:], rb[1:]):
            np.testing.assert_allclose(y, x, rtol=1e-12, atol=1e-12 * (1 + np.abs(x).max()))


# ---------------------------------------------------------------- a real arm against Pinocchio
def _pinocchio_model(robot: UrdfRobotDescription, urdf: Path | None):
    """Pinocchio's model of the original URDF with the locked joints locked at 0 (``urdf`` given), or
    of the chain URDF that fjr hands to adam (SO-100: a link and a joint named "gripper" stop
    Pinocchio's buildReducedModel)."""
    pin = pytest.importorskip("pinocchio")
    if urdf is None:
        model = pin.buildModelFromXML(robot.chain_urdf)
    else:
        full = pin.buildModelFromUrdf(str(urdf))
        model = pin.buildReducedModel(full, [list(full.names).index(j) for j in robot.locked_joints],
                                      pin.neutral(full))
    model.gravity.linear = np.array(robot.gravity_vector)
    return pin, model


@pytest.mark.parametrize("which", ["panda", "so100"])
def test_spatial_arm_M_g_match_pinocchio(which, tmp_path):
    if which == "panda":
        robot = load_robot(write_panda_robot(tmp_path))
        path: Path | None = package_urdf(PANDA_URDF)
    else:
        robot = load_robot(write_so100_robot(tmp_path))
        path = None
    assert isinstance(robot, UrdfRobotDescription)
    pin, pmodel = _pinocchio_model(robot, path)
    assert [pmodel.names[i] for i in range(1, pmodel.njoints)] == list(robot.joint_names)
    data = pmodel.createData()
    m = build_model(robot)
    f = ca.Function("f", [m.q], [m.M, m.g])
    rng = np.random.default_rng(4)
    for _ in range(100):
        q = rng.uniform(-np.pi, np.pi, robot.n)
        M_pin = pin.crba(pmodel, data, q)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        g_pin = pin.computeGeneralizedGravity(pmodel, data, q)
        M, g = (np.array(v) for v in f(q))
        np.testing.assert_allclose(M, M_pin, rtol=0, atol=1e-10)
        np.testing.assert_allclose(g.ravel(), g_pin, rtol=0, atol=1e-10)
    assert m.jg_sampled <= m.jg_bound


def test_a1_refused_below_the_bound(tmp_path):
    """Stiffness below the trigonometric bound: A1 fails with one message naming the softest joint."""
    robot = load_robot(write_panda_robot(tmp_path, stiffness=(3000.0,) * 6 + (100.0,)))
    with pytest.raises(FJRInputError, match=r"joint\[7\].stiffness.*A1"):
        build_model(robot)


# ---------------------------------------------------------------- bad input: one line, exit 2
def _planar_files(tmp_path: Path) -> tuple[Path, str, str]:
    planar = load_robot(builtin_robot_path("nankai_2dof"))
    toml = write_planar_urdf_robot(planar, tmp_path)
    return toml, toml.read_text(), (tmp_path / "planar.urdf").read_text()


BAD_TOML = [
    ('urdf = "planar.urdf"', 'urdf = "missing.urdf"', "urdf: URDF file .*missing.urdf does not exist"),
    ('base_link = "base"', 'base_link = "nope"', "base_link: 'nope' is not a link"),
    ('tip_link = "tip"', 'tip_link = "ghost"', "tip_link: 'ghost' is not a link"),
    ('name = "j2"', 'name = "j9"', r"joint\[2\].name: 'j9' is not a joint"),
    ('name = "j2"', 'name = "tip_joint"', r"joint\[2\].name: 'tip_joint' is not a movable joint"),
    ('name = "j2"', 'name = "j1"', "joint: the .* must name the chain's movable joints"),
    ('name = "j2"', 'name = "j2"\nlink_mass = 1.0', r"joint\[2\].link_mass: unknown field"),
    ('gravity = [0.0, 0.0, -9.81]', 'gravity = [0.0, -9.81]', "gravity: must be a vector of 3 numbers"),
]
BAD_URDF = [
    ('<joint name="j2" type="revolute">', '<joint name="j2" type="prismatic">',
     "urdf: joint 'j2' of the chain base .. tip is 'prismatic'"),
    ('<mass value="0.36"/>', '<mass value="-0.36"/>', "link 'link2' inertial: mass must be >= 0"),
    ('izz="0.00135"', 'izz="0.01"', "link 'link2' inertial: is not physically valid"),
    ('<robot name="planar">', '<robot name="planar"><oops>', "urdf: .* is not valid XML"),
]


def _run(capsys, path: Path) -> tuple[int, str]:
    code = main(["model", "--robot", str(path)])
    return code, capsys.readouterr().err


@pytest.mark.parametrize("old, new, message", BAD_TOML)
def test_bad_robot_file(tmp_path, capsys, old, new, message):
    toml, text, _ = _planar_files(tmp_path)
    assert old in text
    toml.write_text(text.replace(old, new, 1))
    code, err = _run(capsys, toml)
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert pytest.importorskip("re").search(message, err), err


@pytest.mark.parametrize("old, new, message", BAD_URDF)
def test_bad_urdf(tmp_path, capsys, old, new, message):
    toml, _, urdf_text = _planar_files(tmp_path)
    assert old in urdf_text, urdf_text
    (tmp_path / "planar.urdf").write_text(urdf_text.replace(old, new, 1))
    code, err = _run(capsys, toml)
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert pytest.importorskip("re").search(message, err), err


def test_planar_urdf_text_is_independent_of_the_model():
    """The helper writes the URDF from the planar schema alone (no fjr_symbolic.model import)."""
    text = planar_urdf(load_robot(builtin_robot_path("nankai_2dof")))
    assert text.count('type="revolute"') == 2 and 'axis xyz="0 1 0"' in text


def test_planar_comparison_detects_a_wrong_urdf(tmp_path):
    """Negative test of the equivalence: 1 % more mass on link 2 of the URDF shows in M and g."""
    planar = load_robot(builtin_robot_path("nankai_2dof"))
    toml = write_planar_urdf_robot(planar, tmp_path)
    urdf = tmp_path / "planar.urdf"
    urdf.write_text(urdf.read_text().replace('<mass value="0.36"/>', '<mass value="0.3636"/>'))
    a, b = build_model(planar), build_model(load_robot(toml))
    q = np.array([0.4, -0.7])
    fa, fb = ca.Function("a", [a.q], [a.M, a.g]), ca.Function("b", [b.q], [b.M, b.g])
    for x, y in zip(fa(q), fb(q)):
        assert np.abs(np.array(x) - np.array(y)).max() > 1e-4


def test_perturbed_urdf_robot_changes_drives_only(planar_pair):
    from fjr_symbolic.model import parameter_vector as param_vector
    from fjr_symbolic.tune.perturb import perturb_robot
    from fjr_symbolic.tune.study import Uncertainty

    _, urdf = planar_pair
    rng = np.random.default_rng(6)
    with pytest.raises(FJRInputError, match="uncertainty.link_mass: must be 0 for a URDF-backed robot"):
        perturb_robot(urdf, Uncertainty(link_mass=0.1), rng)
    other = perturb_robot(urdf, Uncertainty(stiffness=0.05, motor_inertia=0.1, friction=0.3), rng)
    assert isinstance(other, UrdfRobotDescription) and other.digest == urdf.digest
    assert param_vector(other).shape == param_vector(urdf).shape == (1 + 6 * urdf.n,)
    assert np.all(other.vector("stiffness") != urdf.vector("stiffness"))
    zeta = build_model(urdf).jg_bound
    soft = dataclasses.replace(urdf, joints=tuple(dataclasses.replace(j, drive=dataclasses.replace(
        j.drive, stiffness=0.995 * zeta)) for j in urdf.joints))
    with pytest.raises(FJRInputError, match="passed A1"):  # every draw is below the chain's bound
        perturb_robot(soft, Uncertainty(stiffness=0.001), rng, max_draws=5, jg_bound=zeta)


@pytest.mark.parametrize("which", ["panda", "so100"])
def test_simulation_plant_bias_force_equals_christoffel(which, tmp_path):
    """The simulator's O(n) Coriolis vector (adam's RNEA) gives the same right-hand side as C dq."""
    from fjr_symbolic.sim.plant import plant_identity_residual, simulation_plant

    robot = load_robot(write_panda_robot(tmp_path) if which == "panda" else write_so100_robot(tmp_path))
    ref, fast = build_model(robot, symbolic=True), simulation_plant(robot)
    assert plant_identity_residual(ref, fast, samples=20) < 1e-11
    wrong = dataclasses.replace(fast, coriolis=1.01 * fast.coriolis)  # a wrong plant is detected
    assert plant_identity_residual(ref, wrong, samples=20) > 1e-4
