"""A user's law file (the contract of fjr_symbolic.laws.user), the law registry and their gains tables."""

from __future__ import annotations

import pickle

import casadi as ca
import numpy as np
import pytest
from repo_paths import REPO

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import PAPER_LAWS, load_gains, save_gains
from fjr_symbolic.laws import LAWS, LawSignals, law_registry, load_law_file
from fjr_symbolic.sim import Scenario, Simulator

EXAMPLE = REPO / "docs" / "examples" / "my_tomei.py"
EXAMPLE_GAINS = REPO / "docs" / "examples" / "my_tomei_gains.toml"


@pytest.fixture(scope="module")
def registry(model2):
    return law_registry([EXAMPLE], model2)


def test_the_example_loads_as_a_law(registry):
    spec = registry.get("my_tomei")
    assert spec.file == str(EXAMPLE.resolve()) and len(spec.digest) == 64
    assert not spec.uses_qbar and not spec.has_state and spec.gains_class.VECTOR == ("Kp", "Kd")
    assert registry.names[:len(LAWS)] == tuple(LAWS) and registry.user == (spec,)
    # pickled by file and digest (worker processes re-import it)
    again = pickle.loads(pickle.dumps(spec))
    assert again.name == spec.name and again.digest == spec.digest


@pytest.mark.parametrize("ideal", [True, False])
def test_a_users_tomei_gives_the_builtin_trajectory(robot2, registry, ideal):
    """Done when of issue 24: the law file gives the same trajectory as the built-in pd_cgc, to 1e-12 rad."""
    gains = load_gains(EXAMPLE_GAINS, user=registry.gain_classes())
    sc = Scenario(qd=(0.6, 0.5), duration=3.0, ideal_sensors=ideal)
    mine = Simulator(robot2, registry.get("my_tomei"), sc).run(gains)
    builtin = Simulator(robot2, "pd_cgc", sc).run(gains)
    assert np.max(np.abs(builtin.q - builtin.q[:, :1])) > 0.3            # it moved
    np.testing.assert_allclose(mine.q, builtin.q, rtol=0, atol=1e-12)


def test_registry_select_and_names(registry):
    assert [s.name for s in registry.select(None)] == [x.value for x in PAPER_LAWS]
    assert [s.name for s in registry.select("all")] == [*LAWS, "my_tomei"]
    assert [s.name for s in registry.select("lqr,my_tomei")] == ["lqr", "my_tomei"]
    for text, reason in (("lqr,lqr", "twice"), ("nope", "unknown law 'nope'"), ("pid,", "comma-separated")):
        with pytest.raises(FJRInputError, match=reason):
            registry.select(text)


def test_user_table_round_trips_and_needs_its_law_file(tmp_path, registry):
    gains = load_gains(EXAMPLE_GAINS, user=registry.gain_classes())
    path = tmp_path / "g.toml"
    save_gains(gains, path)
    assert load_gains(path, user=registry.gain_classes()) == gains
    with pytest.raises(FJRInputError, match=r"my_tomei: unknown table .*--law-file"):
        load_gains(path)


GOOD = 'GAINS = ("Kp",)\n\ndef law(model, s):\n    return s.gains["Kp"] * (s.qd - s.theta)\n'
BAD = {
    "syntax": ("GAINS = (\n", "<file>", "cannot be imported: SyntaxError"),
    "no gains": ("def law(model, s):\n    return s.q\n", "GAINS", "non-empty tuple"),
    "bad gain name": ('GAINS = ("source",)\ndef law(model, s):\n    return s.q\n', "GAINS", "not a usable gain name"),
    "no law": ('GAINS = ("Kp",)\n', "law", "must define law(model, s)"),
    "law not callable": ('GAINS = ("Kp",)\nlaw = 3\n', "law", "must be a function"),
    "one argument": ('GAINS = ("Kp",)\ndef law(s):\n    return s.q\n', "law", "two arguments"),
    "raises": ('GAINS = ("Kp",)\ndef law(model, s):\n    return s.gains["Ki"]\n', "law", "raised KeyError"),
    "shape": ('GAINS = ("Kp",)\nimport casadi as ca\ndef law(model, s):\n    return ca.vertcat(s.q, s.q)\n', "law",
              "n x 1 vector"),
    "model symbols": ('GAINS = ("Kp",)\ndef law(model, s):\n    return model.g\n', "law",
                      "neither signals nor gains"),
    "state without rate": ('GAINS = ("Kp",)\ndef law(model, s):\n    return s.z\n', "law", "neither signals"),
    "substeps": (GOOD + "SUBSTEPS = 0\n", "SUBSTEPS", "integer in [1, 64]"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_a_broken_law_file_is_one_line_naming_file_and_name(tmp_path, model2, case):
    text, field, reason = BAD[case]
    path = tmp_path / "my_law.py"
    path.write_text(text)
    with pytest.raises(FJRInputError) as info:
        load_law_file(path, model2)
    msg = str(info.value)
    assert msg.startswith(str(path)) and f": {field}: " in msg and reason in msg and "\n" not in msg


def test_file_names_that_cannot_name_a_law(tmp_path, model2):
    for name, reason in (("pd_cgc.py", "is a built-in law"), ("my-law.py", "identifier"), ("law.txt", "Python file")):
        path = tmp_path / name
        path.write_text(GOOD)
        with pytest.raises(FJRInputError, match=reason):
            load_law_file(path, model2)


def test_a_state_and_q_bar_are_read_from_the_law(tmp_path, model2):
    path = tmp_path / "pi_law.py"
    path.write_text('GAINS = ("Kp", "Ki")\n'
                    'def law(model, s):\n    return s.gains["Kp"] * (s.qd - s.qbar) + s.gains["Ki"] * s.z\n'
                    'def state_rate(model, s):\n    return s.qd - s.q\n')
    spec = load_law_file(path, model2)
    assert spec.uses_qbar and spec.has_state
    assert spec.gains_class.SCALAR == ("newton_tol",) and "newton_max_iter" in spec.gains_class.__dataclass_fields__
    out = spec.expr(model2, _signals(model2), None)
    assert out.z_dot.shape == (2, 1)


def _signals(model):
    n = model.n
    return LawSignals(q=ca.SX.sym("q", n), theta=ca.SX.sym("theta", n), dq=ca.SX.sym("dq", n),
                      dtheta=ca.SX.sym("dtheta", n), z=ca.SX.sym("z", n), qbar=ca.SX.sym("qbar", n),
                      qd=ca.SX.sym("qd", n), dt=ca.SX.sym("dt"), gains={k: ca.SX.sym(k, n) for k in ("Kp", "Ki")})

