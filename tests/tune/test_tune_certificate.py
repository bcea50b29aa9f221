"""Linear analysis and the common-Lyapunov LMI, on matrices whose answer is known."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.sim.modes import modes, spectral_decay_rate
from fjr_symbolic.tune.certificate import certify

DT = 1e-3


def _rotation(rate: float, freq_hz: float) -> np.ndarray:
    w = 2 * math.pi * freq_hz * DT
    return math.exp(-rate * DT) * np.array([[math.cos(w), -math.sin(w)], [math.sin(w), math.cos(w)]])


def _second_order(wn: float, zeta: float) -> np.ndarray:
    Ac = np.array([[0.0, 1.0], [-wn * wn, -2 * zeta * wn]])
    return scipy.linalg.expm(Ac * DT)


def test_diagonal_system_certifies_its_slowest_rate() -> None:
    A = np.diag(np.exp(-np.array([2.0, 5.0, 50.0]) * DT))
    c = certify([A], DT, tol=1e-4)
    assert c.certified
    assert c.decay_rate == pytest.approx(2.0, rel=2e-3)
    assert c.decay_rate <= 2.0 * (1 + 1e-9)  # never above the truth
    assert c.spectral_decay_rate == pytest.approx(2.0, rel=1e-9)
    # the returned P really is a Lyapunov matrix with the certified r
    assert np.linalg.eigvalsh(A.T @ c.P @ A - c.r ** 2 * c.P)[-1] <= 1e-12 * np.abs(c.P).max()


def test_rotation_scaled_system() -> None:
    c = certify([_rotation(3.0, 5.0)], DT, tol=1e-4)
    assert c.certified and c.decay_rate == pytest.approx(3.0, rel=2e-3)


def test_common_function_takes_the_worst_of_several_systems() -> None:
    c = certify([_rotation(3.0, 5.0), _rotation(1.5, 2.0)], DT, tol=1e-4)
    assert c.certified and c.decay_rate == pytest.approx(1.5, rel=2e-3)


def test_non_normal_system_is_certified_below_its_spectral_rate() -> None:
    A = _second_order(wn=20.0, zeta=0.05)  # rate 1 1/s, strongly non-normal in these coordinates
    c = certify([A], DT, tol=1e-3)
    assert c.certified
    assert 0 < c.decay_rate <= c.spectral_decay_rate * (1 + 1e-9)
    assert c.spectral_decay_rate == pytest.approx(1.0, rel=1e-6)


@pytest.mark.parametrize("A", [np.diag([1.0001, 0.5]), np.diag([1.0, 0.5]), _rotation(-0.5, 3.0)],
                         ids=["unstable-real", "marginal", "unstable-oscillatory"])
def test_unstable_system_is_not_certified(A: np.ndarray) -> None:
    c = certify([np.eye(2) * 0.99, A], DT)
    assert not c.certified and c.decay_rate == 0.0 and c.P is None
    assert c.spectral_decay_rate <= 0


def test_pair_without_a_common_quadratic_lyapunov_function() -> None:
    # Each is stable (eigenvalues -0.1 +- i sqrt 2), but switching between them diverges
    # (Liberzon, Switching in Systems and Control, sec. 2.1): no common quadratic V exists.
    A1 = scipy.linalg.expm(np.array([[-0.1, -1.0], [2.0, -0.1]]) * DT)
    A2 = scipy.linalg.expm(np.array([[-0.1, -2.0], [1.0, -0.1]]) * DT)
    assert certify([A1], DT).certified and certify([A2], DT).certified
    assert not certify([A1, A2], DT).certified


def test_modes_of_a_known_second_order_system() -> None:
    wn, zeta = 30.0, 0.2
    (m,) = modes(_second_order(wn, zeta), DT)
    assert m.frequency == pytest.approx(wn * math.sqrt(1 - zeta ** 2) / (2 * math.pi), rel=1e-9)
    assert m.damping == pytest.approx(zeta, rel=1e-9)
    assert m.decay_rate == pytest.approx(zeta * wn, rel=1e-9)


def test_modes_say_which_states_they_live_in() -> None:
    fast = _second_order(40.0, 0.5)
    slow = _second_order(5.0, 0.1)
    A = scipy.linalg.block_diag(slow, fast)
    ms = modes(A, DT, {"link": [0, 1], "motor": [2, 3]})
    assert len(ms) == 2
    assert ms[0].dominant == "link" and dict(ms[0].participation)["link"] == pytest.approx(1.0, abs=1e-12)
    assert ms[1].dominant == "motor"
    assert ms[0].decay_rate < ms[1].decay_rate  # slowest first
    for m in ms:
        assert sum(v for _, v in m.participation) == pytest.approx(1.0, abs=1e-12)
    # a coupled system shares its modes between the groups
    C = A.copy()
    C[0:2, 2:4] += 0.5 * DT
    C[2:4, 0:2] += 0.5 * DT
    share = dict(modes(C, DT, {"link": [0, 1], "motor": [2, 3]})[0].participation)
    assert 0 < share["motor"] < 0.5


def test_real_modes_and_unstable_modes() -> None:
    A = np.diag([math.exp(-4 * DT), math.exp(0.5 * DT)])
    ms = modes(A, DT)
    assert [round(m.decay_rate, 9) for m in ms] == [-0.5, 4.0]
    assert all(m.frequency == 0 and m.damping == pytest.approx(-1.0 if m.decay_rate < 0 else 1.0) for m in ms)
    assert spectral_decay_rate(A, DT) == pytest.approx(-0.5)


@pytest.mark.parametrize(("A", "dt", "field"), [
    ([], DT, "A"),
    ([np.eye(2), np.eye(3)], DT, "A[1]"),
    ([np.ones((2, 3))], DT, "A[0]"),
    ([np.array([[np.nan, 0], [0, 0.5]])], DT, "A[0]"),
    ([np.eye(2) * 0.5], 0.0, "dt"),
])
def test_bad_input(A: list, dt: float, field: str) -> None:
    with pytest.raises(FJRInputError) as info:
        certify(A, dt)
    assert info.value.field == field


def test_modes_groups_must_partition() -> None:
    with pytest.raises(FJRInputError, match="groups"):
        modes(np.eye(3) * 0.5, DT, {"a": [0, 1]})
