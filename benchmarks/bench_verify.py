"""Benchmark of ``fjr verify`` (issue 3): whole-command wall time per robot vs the issue's limits.

Runs the real command (a fresh interpreter each time, imports included) with the default
10^4 samples per numeric check, and prints the wall time, the limit, their ratio and the
slowest obligations side by side.

    .venv/bin/python benchmarks/bench_verify.py [--repeat N]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ROBOTS = (
    ("1 joint", ROOT / "tests" / "data" / "planar_1dof.toml", None),
    ("2 joints (built-in)", None, 30.0),
    ("3 joints", ROOT / "fjr_symbolic" / "data" / "robots" / "planar_3dof.toml", 120.0),
    ("4 joints", ROOT / "tests" / "data" / "planar_4dof.toml", 600.0),
)


def run_once(robot: Path | None) -> tuple[float, dict]:
    """Wall time of one ``fjr verify`` and its JSON report."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "verify.json"
        cmd = [sys.executable, "-m", "fjr_symbolic.cli", "verify", "--json", str(out)]
        if robot is not None:
            cmd += ["--robot", str(robot)]
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
        wall = time.perf_counter() - t0
        if proc.returncode != 0:
            raise SystemExit(f"fjr verify failed (exit {proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
        return wall, json.loads(out.read_text())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=1, help="runs per robot (the best is reported)")
    args = parser.parse_args()
    print(f"fjr verify, 10^4 samples per numeric check, best of {args.repeat} run(s)")
    print(f"{'robot':22s} {'wall [s]':>9s} {'limit [s]':>10s} {'wall/limit':>10s} {'in checks [s]':>13s}  "
          f"slowest obligations [s]")
    for label, path, limit in ROBOTS:
        best, doc = min((run_once(path) for _ in range(args.repeat)), key=lambda r: r[0])
        checks = sum(o["seconds"] for o in doc["obligations"])
        slow = sorted(doc["obligations"], key=lambda o: -o["seconds"])[:3]
        slow_txt = ", ".join(f"{o['name']} {o['seconds']:.2f}" for o in slow)
        lim = f"{limit:.0f}" if limit else "-"
        ratio = f"{best / limit:.3f}" if limit else "-"
        print(f"{label:22s} {best:9.2f} {lim:>10s} {ratio:>10s} {checks:13.2f}  {slow_txt}")
        assert doc["passed"], f"{label}: not all obligations passed"


if __name__ == "__main__":
    main()
