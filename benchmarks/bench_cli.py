"""Start-up of the ``fjr`` command beside importing casadi and numpy, in one run.

Each command runs as a fresh subprocess of this interpreter, round-robin (one of each per
round, so a change of the machine's load hits all three alike), after one warm-up round:

* baseline: ``python -c "import casadi, numpy"`` -- what every command needs anyway;
* ``python -m fjr_symbolic.cli --help`` -- the subcommand list, no subcommand module imported;
* ``python -m fjr_symbolic.cli model`` -- the built-in robot's summary (its model built).

Prints the median, minimum and maximum wall time of each, the ratios of the medians (and of
the minima, the least noisy estimate, beside them) and fails (exit status 1) unless
``fjr --help`` is within 4x and ``fjr model`` within 8x of the baseline (ratios of the
medians).  The numbers go to ``benchmarks/results/cli.json`` (:mod:`record`).

Usage: ``python benchmarks/bench_cli.py [--reps 7]``.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

from record import record, table

LIMITS = {"fjr --help": 4.0, "fjr model": 8.0}
"""Largest accepted ratio of each command's median start-up to the baseline's [-]."""

COMMANDS = {
    "import casadi, numpy": [sys.executable, "-c", "import casadi, numpy"],
    "fjr --help": [sys.executable, "-m", "fjr_symbolic.cli", "--help"],
    "fjr model": [sys.executable, "-m", "fjr_symbolic.cli", "model"],
}
"""What is timed: the baseline first."""


def wall(argv: list[str]) -> float:
    """Wall time of one run of ``argv`` to its exit [s]; a non-zero exit status is an error."""
    t0 = time.perf_counter()
    done = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    elapsed = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} exited {done.returncode}: {done.stderr.strip()[-500:]}")
    return elapsed


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reps", type=int, default=7, help="runs of each command (>= 5, default 7)")
    args = parser.parse_args()
    if args.reps < 5:
        parser.error("--reps must be >= 5")
    for argv in COMMANDS.values():   # warm-up: file caches, __pycache__
        wall(argv)
    times: dict[str, list[float]] = {name: [] for name in COMMANDS}
    for _ in range(args.reps):
        for name, argv in COMMANDS.items():
            times[name].append(wall(argv))
    base_name = next(iter(COMMANDS))
    base_med, base_min = statistics.median(times[base_name]), min(times[base_name])
    print(f"start-up, {args.reps} runs each, round-robin ({sys.executable})")
    print(f"{'command':<24} {'median [s]':>10} {'min [s]':>8} {'max [s]':>8} {'ratio':>6} {'(of minima)':>11} "
          f"{'limit':>6}")
    results: dict[str, object] = {"reps": args.reps, "python": sys.executable, "commands": {}}
    failed = []
    for name, ts in times.items():
        med = statistics.median(ts)
        ratio, ratio_min = med / base_med, min(ts) / base_min
        limit = LIMITS.get(name)
        ok = limit is None or ratio <= limit
        if not ok:
            failed.append(name)
        print(f"{name:<24} {med:10.3f} {min(ts):8.3f} {max(ts):8.3f} {ratio:6.2f} {ratio_min:11.2f} "
              f"{'' if limit is None else f'{limit:.0f}x':>6}{'' if ok else '  FAIL'}")
        results["commands"][name] = {  # type: ignore[index]
            "argv": COMMANDS[name][1:], "times_s": [round(t, 4) for t in ts], "median_s": round(med, 4),
            "min_s": round(min(ts), 4), "max_s": round(max(ts), 4), "ratio_of_medians": round(ratio, 3),
            "ratio_of_minima": round(ratio_min, 3), "limit": limit, "passed": ok}
    results["passed"] = not failed
    md = table(["command", "median [s]", "min [s]", "max [s]", "ratio of medians", "ratio of minima", "limit"],
               [[f"`{name}`", f"{c['median_s']:.3f}", f"{c['min_s']:.3f}", f"{c['max_s']:.3f}",
                 f"{c['ratio_of_medians']:.2f}", f"{c['ratio_of_minima']:.2f}",
                 "baseline" if c["limit"] is None else f"{c['limit']:.0f}x ({'met' if c['passed'] else 'NOT met'})"]
                for name, c in results["commands"].items()])  # type: ignore[attr-defined]
    md = f"Start-up, {args.reps} runs of each command, round-robin, fresh interpreters:\n\n{md}"
    print(f"results written to {record('cli', results, md)}")
    if failed:
        print(f"FAIL: {', '.join(failed)} above the limit", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
