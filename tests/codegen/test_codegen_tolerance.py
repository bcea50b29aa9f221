"""A single-precision build refuses a Newton tolerance float arithmetic cannot reach (issue 14, item 4)."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest
from repo_paths import DATA

from fjr_symbolic.cli import main
from fjr_symbolic.codegen import CodegenOptions, generate, write_files
from fjr_symbolic.codegen.tolerance import check_newton_tol, reachable_newton_tol
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import paper_gains, save_gains
from fjr_symbolic.robot import load_robot
from fjr_symbolic.target.host import ControllerLib, compile_shared


def _gains_with_tol(n: int, tol: float):
    g = paper_gains(n)
    return dataclasses.replace(g, pbc_lse=dataclasses.replace(g.pbc_lse, newton_tol=tol))


@pytest.fixture
def tight_gains_file(tmp_path):
    path = tmp_path / "tight.toml"
    save_gains(_gains_with_tol(2, 1e-12), path)
    return path


def test_fjr_codegen_refuses_an_unreachable_tolerance_in_single(tmp_path, tight_gains_file, robot2, capsys):
    status = main(["codegen", "--precision", "single", "--gains", str(tight_gains_file), "--out", str(tmp_path / "c")])
    err = capsys.readouterr().err
    assert status == 2
    floor = reachable_newton_tol(robot2, "single")
    assert "newton_tol" in err and "1e-12" in err and f"{floor:.2g}" in err
    assert len(err.strip().splitlines()) == 1  # one line, no traceback
    assert not (tmp_path / "c").exists()


def test_clamp_tolerance_uses_the_reachable_value_with_a_warning(tmp_path, tight_gains_file, robot2, capsys):
    out = tmp_path / "c"
    status = main(["codegen", "--precision", "single", "--gains", str(tight_gains_file), "--out", str(out),
                   "--clamp-tolerance"])
    err = capsys.readouterr().err
    assert status == 0 and "warning" in err
    default = re.search(r"p->newton_tol = ([0-9.e+-]+)f;", (out / "fjr_controller.c").read_text()).group(1)
    assert float(default) == pytest.approx(reachable_newton_tol(robot2, "single"), rel=1e-6)


def test_double_precision_reaches_1e_12(robot2):
    assert check_newton_tol(robot2, 1e-12, "double") == 1e-12
    generate(robot2, _gains_with_tol(2, 1e-12), CodegenOptions(precision="double"))


def test_the_api_refuses_too(robot2):
    with pytest.raises(FJRInputError, match="newton_tol"):
        generate(robot2, _gains_with_tol(2, 1e-12), CodegenOptions(precision="single"))


def test_fjr_simulate_pil_refuses_it_before_needing_the_emulator(tight_gains_file, capsys):
    assert main(["simulate", "--pil", "cortex-m4", "--gains", str(tight_gains_file), "--duration", "0.1"]) == 2
    assert "newton_tol" in capsys.readouterr().err


@pytest.mark.needs_cc
@pytest.mark.needs_cc
@pytest.mark.parametrize("robot_name", ["robot2", "robot3"])
def test_the_floor_is_reachable_and_1e_12_is_not(request, tmp_path, rng, robot_name):
    """Measured on the float build: at the floor Newton converges at random states of the angle
    range; at 1e-12 it (almost) never does, the case the refusal is for."""
    robot = request.getfixturevalue(robot_name)
    n = robot.n
    write_files(generate(robot, paper_gains(n), CodegenOptions(precision="single")), tmp_path)
    lib = ControllerLib(compile_shared(tmp_path, tmp_path / "lib.so"), n, "pbc_lse", single=True)
    rates = {}
    for tol in (reachable_newton_tol(robot, "single"), 1e-12):
        p = lib.default_params()
        lib.set_params(p, {"newton_tol": tol})
        codes = []
        for _ in range(300):
            q = rng.uniform(-np.pi, np.pi, n)
            codes.append(lib.reset(lib.State(), p, q, q + rng.uniform(-0.3, 0.3, n)))
        rates[tol] = np.mean(np.array(codes) == 0)
    floor_rate, tight_rate = rates.values()
    assert floor_rate == 1.0
    assert tight_rate < 0.05


@pytest.mark.parametrize(("name", "precision", "floor"), [
    ("robot2", "single", 4.3e-6),    # 4 * 2^-23 * 2 pi * sqrt(2) = 4.237e-6, up to two digits
    ("robot3", "single", 7.8e-6),    # 4 * 2^-23 * 3 pi * sqrt(3) = 7.784e-6
    ("robot4", "single", 1.2e-5),    # 4 * 2^-23 * 4 pi * 2 = 1.198e-5
    ("robot2", "double", 7.9e-15),   # 4 * 2^-52 * 2 pi * sqrt(2) = 7.892e-15
])
def test_the_floor_is_four_ulps_of_n_pi_times_sqrt_n(request, name, precision, floor):
    """Hand values of ``4 eps n pi sqrt(n)`` rounded up to two significant digits (module docstring):
    a floor ten times too lax or too strict, or one that lost its sqrt(n), differs."""
    robot = load_robot(DATA / "planar_4dof.toml") if name == "robot4" else request.getfixturevalue(name)
    assert reachable_newton_tol(robot, precision) == pytest.approx(floor, rel=1e-12, abs=0)


def test_the_floor_itself_is_accepted_and_just_below_is_refused(robot2):
    floor = 4.3e-6                    # hand value above
    assert check_newton_tol(robot2, floor, "single") == floor
    with pytest.raises(FJRInputError) as info:
        check_newton_tol(robot2, 4.2e-6, "single")
    assert (info.value.source, info.value.field) == ("<api>", "newton_tol")
    assert "4.3e-06" in info.value.reason and "single" in info.value.reason


def test_clamp_warns_and_returns_the_floor(robot2):
    with pytest.warns(UserWarning, match=r"newton_tol 1e-12 rad is below .* using 4.3e-06 rad"):
        assert check_newton_tol(robot2, 1e-12, "single", policy="clamp") == pytest.approx(4.3e-6, rel=1e-12)


def test_a_float_build_that_cannot_resolve_one_link_count_is_refused(robot2):
    """On 2^24 link counts per revolution one count is 2 pi / 2^24 = 3.75e-7 rad, below the float floor
    4.3e-6 rad (11.5 counts): refused whatever the tolerance, naming the precision; double passes."""
    fine = dataclasses.replace(robot2, sensors=dataclasses.replace(robot2.sensors, link_counts_per_rev=(2 ** 24,) * 2))
    with pytest.raises(FJRInputError) as info:
        check_newton_tol(fine, 1e-3, "single", policy="clamp")
    assert (info.value.source, info.value.field) == ("<api>", "precision")
    assert "11.5 link counts" in info.value.reason and "--precision double" in info.value.reason
    assert check_newton_tol(fine, 1e-12, "double") == 1e-12
    assert check_newton_tol(robot2, 1e-3, "single") == 1e-3   # 65536 counts: the floor is 0.045 count
