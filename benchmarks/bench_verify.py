"""Benchmark of ``fjr verify`` (issues 3 and 16): whole-command wall time per robot vs the issues' limits.

Runs the real command (a fresh interpreter each time, imports included) with the default
10^4 samples per sampled check, every obligation included (the rest of the proof, the
actuator bound and the discrete-time controller at dt = 1 ms; the float32 closed-loop run of
``single_precision`` for the ``--precision single`` rows), for PBC-LSE and for ``--law pbc``,
and prints the wall time, the limit, their ratio, the time of the discrete-time obligations,
the verdict (failed obligations and findings are listed, not hidden: the 4-joint test robot
with the paper's gains continued fails sampled_data_stable at 1 ms) and the slowest
obligations side by side; the numbers go to ``benchmarks/results/verify.json``.

    .venv/bin/python benchmarks/bench_verify.py [--repeat N]

The 5-joint SO-100 URDF arm (``tests/urdf_helpers.py``, gains ``tests/data/urdf/so100_gains.toml``)
runs beside the planar robots.  The numbers go to ``benchmarks/results/verify.json`` and
``verify.md`` (:mod:`record`): wall time, limit, how many obligations were counted, how many hold
by construction (shown, not counted) and which findings were reported.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from record import record, table

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
from urdf_helpers import write_so100_robot  # noqa: E402 (tests/ on the path above)

SO100 = "so100"
"""Placeholder path of the SO-100 robot file, written into a temporary folder when the benchmark runs."""
THREE = ROOT / "fjr_symbolic" / "data" / "robots" / "planar_3dof.toml"
ROBOTS: tuple[tuple[str, Path | str | None, float | None, str, str, list[str]], ...] = (
    ("1 joint", ROOT / "tests" / "data" / "planar_1dof.toml", None, "pbc_lse", "double", []),
    ("2 joints (built-in)", None, 30.0, "pbc_lse", "double", []),
    ("2 joints, single", None, 30.0, "pbc_lse", "single", []),
    ("2 joints, --law pbc", None, 30.0, "pbc", "double", []),
    ("3 joints", THREE, 120.0, "pbc_lse", "double", []),
    ("3 joints, single", THREE, 120.0, "pbc_lse", "single", []),
    ("3 joints, --law pbc", THREE, 120.0, "pbc", "double", []),
    ("4 joints", ROOT / "tests" / "data" / "planar_4dof.toml", 600.0, "pbc_lse", "double", []),
    ("SO-100, 5 joints (URDF)", SO100, None, "pbc_lse", "double",
     ["--gains", str(ROOT / "tests" / "data" / "urdf" / "so100_gains.toml"), "--qd", "0.3,-0.4,0.5,0.3,0.2"]),
)


def counts(doc: dict) -> tuple[int, int, int, list[str]]:
    """(obligations counted, of them passed, held by construction, findings) of a verify JSON report."""
    constr = set(doc.get("by_construction", [])) | {o["name"] for o in doc["obligations"] if o.get("by_construction")}
    findings = list(doc.get("findings", []))
    counted = [o for o in doc["obligations"] if o["name"] not in constr and o["name"] not in findings
               and o.get("method") != "n/a"]
    return len(counted), sum(1 for o in counted if o["passed"]), len(constr), findings


def run_once(robot: Path | None, law: str, precision: str, extra: list[str]) -> tuple[float, dict]:
    """Wall time of one ``fjr verify`` and its JSON report (exit 0 or 1; 2 is an error)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "verify.json"
        cmd = [sys.executable, "-m", "fjr_symbolic.cli", "verify", "--law", law, "--precision", precision,
               "--json", str(out), *extra]
        if robot is not None:
            cmd += ["--robot", str(robot)]
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, check=False, capture_output=True, text=True, cwd=ROOT)
        wall = time.perf_counter() - t0
        if proc.returncode not in (0, 1):
            raise SystemExit(f"fjr verify errored (exit {proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
        return wall, json.loads(out.read_text())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=1, help="runs per robot (the best is reported)")
    args = parser.parse_args()
    print(f"fjr verify, 10^4 samples per sampled check, best of {args.repeat} run(s)")
    print(f"{'robot':22s} {'wall [s]':>9s} {'limit [s]':>10s} {'wall/limit':>10s} {'in checks [s]':>13s} "
          f"{'discrete [s]':>12s}  verdict; slowest obligations [s]")
    over, rows = [], []
    with tempfile.TemporaryDirectory() as folder:
        for label, path, limit, law, precision, extra in ROBOTS:
            if path == SO100:
                path = write_so100_robot(Path(folder))
            best, doc = min((run_once(path, law, precision, extra) for _ in range(args.repeat)), key=lambda r: r[0])
            checks = sum(o["seconds"] for o in doc["obligations"])
            discrete = sum(o["seconds"] for o in doc["obligations"] if o["equation"] == "discrete")
            slow = sorted(doc["obligations"], key=lambda o: -o["seconds"])[:3]
            slow_txt = ", ".join(f"{o['name']} {o['seconds']:.2f}" for o in slow)
            failed = [o["name"] for o in doc["obligations"]
                      if not o["passed"] and o["name"] not in doc["findings"] and o["method"] != "n/a"]
            verdict = ("PASSED" if doc["passed"] else "FAILED " + ",".join(failed)) + (
                f" (findings: {','.join(doc['findings'])})" if doc["findings"] else "")
            lim = f"{limit:.0f}" if limit else "-"
            ratio = f"{best / limit:.3f}" if limit else "-"
            print(f"{label:22s} {best:9.2f} {lim:>10s} {ratio:>10s} {checks:13.2f} {discrete:12.2f}  {verdict}; "
                  f"{slow_txt}")
            counted, passed, constr, findings = counts(doc)
            rows.append({"robot": label, "law": law, "precision": precision, "wall_s": best, "limit_s": limit,
                         "in_checks_s": checks,
                         "discrete_s": discrete, "passed": bool(doc["passed"]), "failed": failed,
                         "counted": counted, "counted_passed": passed, "by_construction": constr,
                         "findings": findings, "slowest": [[o["name"], o["seconds"]] for o in slow]})
            if limit and best > limit:
                over.append(label)
    md = table(["robot", "law", "precision", "wall [s]", "limit [s]", "obligations passed / counted", "by construction",
                "verdict", "findings (not failures)"],
               [[r["robot"], r["law"], r["precision"], f"{r['wall_s']:.1f}",
                 f"{r['limit_s']:.0f}" if r["limit_s"] else "-",
                 f"{r['counted_passed']} / {r['counted']}", r["by_construction"],
                 "passed" if r["passed"] else "FAILED: " + ", ".join(r["failed"]), ", ".join(r["findings"]) or "-"]
                for r in rows])
    md += (f"\n\n`fjr verify` in a fresh interpreter (imports included), 10^4 samples per sampled check, the "
           f"discrete-time obligations at dt = 1 ms, best of {args.repeat}.")
    print(f"results written to {record('verify', {'repeat': args.repeat, 'robots': rows}, md)}")
    assert not over, f"over the time limit: {over}"


if __name__ == "__main__":
    main()
