"""Output paths and unreadable inputs are refused up front with one line and exit status 2."""

from __future__ import annotations

import pytest

from fjr_symbolic.cli import main


@pytest.mark.parametrize("args, expected", [
    (["verify", "--json", "{tmp}"], "--json"),
    (["simulate", "--duration", "0.1", "--csv", "{tmp}"], "is a directory"),
    (["simulate", "--duration", "0.1", "--plot", "{tmp}/run.xyz"], "unsupported plot format"),
    (["simulate", "--duration", "0.1", "--json", "{tmp}/no/such/dir/x.json"], "does not exist"),
    (["simulate", "--gains", "{tmp}/latin1.toml"], "is not UTF-8 text"),
])
def test_refused_before_any_work(tmp_path, capsys, args, expected):
    (tmp_path / "latin1.toml").write_bytes(b"[pid]\nKp = [1.0] # \xe9\n")
    argv = [a.replace("{tmp}", str(tmp_path)) for a in args]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert expected in err and "Traceback" not in err
    assert not list(tmp_path.glob("*.tmp"))


def test_verify_json_to_stdout_is_json_alone(capsys):
    import json
    assert main(["verify", "--samples", "200", "--json", "-"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["passed"] is True
    assert "obligation" in captured.err
