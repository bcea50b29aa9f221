"""A refused scheduler address ends ``fjr tune`` / ``fjr robustness`` within ``--timeout``: exit 2 and one
line naming ``--scheduler``, the address and the timeout (issue 20: ``--timeout 2`` exits within 10 s,
start-up included -- 5x slack over the 2 s on a shared 2-core machine)."""

from __future__ import annotations

import socket
import subprocess
import sys
import time

import pytest
from repo_paths import TUNING

pytest.importorskip("distributed")


@pytest.fixture
def refused_address() -> str:
    """``tcp://127.0.0.1:PORT`` of a port nothing listens on (bound, then closed)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    return f"tcp://127.0.0.1:{port}"


@pytest.mark.parametrize("argv", [
    ["tune", "--study", str(TUNING / "tiny_2dof.toml"), "--quiet", "--no-plot"],
    ["robustness", "--study", str(TUNING / "tiny_2dof.toml"), "--count", "2"],
])
def test_refused_scheduler_exits_2_within_the_timeout(argv: list[str], refused_address: str, tmp_path) -> None:
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "fjr_symbolic.cli", *argv, "--scheduler", refused_address,
                           "--timeout", "2"], capture_output=True, text=True, timeout=60, cwd=tmp_path)
    elapsed = time.perf_counter() - t0
    assert done.returncode == 2, done.stderr
    assert elapsed < 10.0, f"{elapsed:.1f} s"
    errors = [line for line in done.stderr.splitlines() if "error" in line.lower()]
    assert len(errors) == 1, done.stderr
    assert errors[0].startswith(f"fjr {argv[0]}: error: {refused_address}: --scheduler: cannot start or reach ")
    assert "within 2 s (--timeout)" in errors[0]
    assert "Traceback" not in done.stderr and not list(tmp_path.iterdir())
