"""Benchmark of ``fjr identify`` (issues 17 and 22): a 30 s, 3-joint log, wall time vs the limit, and accuracy.

Makes the issue's experiment on the held-out planar robot ``tests/data/identify/heldout_3dof_a.toml``
(limit 20 s) and on the held-out spatial arm ``tests/data/identify_urdf/heldout_vertical.toml`` (a
URDF chain with a vertical first axis; limit 30 s): excitation designed on its prior, motor-side PD,
encoders 65,536 / 1.6e6 counts, 0.5 % torque noise, no velocity columns, 30 s at 1 kHz; then times,
each from reading the CSV to the result:

* ``fjr identify`` in a fresh interpreter (imports, regressor build, filter, WLS, cvxpy, the file(s):
  for the URDF arm also the identified URDF, reloaded and checked);
* the library call ``read_log`` + ``identify`` in-process;
* the baseline a competent engineer would write first: the same CasADi regressor, derivatives by
  a Savitzky-Golay filter (window 61, order 4, FINDINGS.md), plain least squares on the base
  columns, no weights, no constraints, no file.

and prints the wall times and the accuracy (M, g relative, worst over 300 random q, evaluated
through the regressor so that the baseline's estimate, which need not be a valid robot, is
measured the same way; K, J, viscous friction relative, worst joint) side by side.

    .venv/bin/python benchmarks/bench_identify.py [--repeat N]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy.signal

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from identify_helpers import DATA, DATA_URDF, excitation_log  # noqa: E402 (tests/ on the path above)

from fjr_symbolic.identify import (  # noqa: E402
    base_parameters,
    build_regressor,
    identify,
    lumped_parameters,
    read_log,
)
from fjr_symbolic.robot import load_robot  # noqa: E402

CASES = (("planar", DATA / "heldout_3dof_a.toml", DATA / "heldout_3dof_a_prior.toml", 20.0),
         ("URDF", DATA_URDF / "heldout_vertical.toml", DATA_URDF / "heldout_vertical_prior.toml", 30.0))
"""(label, true robot, prior, limit [s])."""


def baseline(prior, path):
    """Plain LS with Savitzky-Golay derivatives on the base columns; returns the lumped vector."""
    log = read_log(path, prior.n)
    reg = build_regressor(prior)
    base = base_parameters(reg)
    h = log.dt

    def sg(x, d):
        return scipy.signal.savgol_filter(x, 61, 4, deriv=d, delta=h, axis=1)

    Y = reg.evaluate(sg(log.q, 0), sg(log.q, 1), sg(log.q, 2), sg(log.theta, 0), sg(log.theta, 1), sg(log.theta, 2))
    keep = slice(100, len(log) - 100)
    A = Y[keep][:, :, list(base.independent)].reshape(-1, base.r)
    b = np.concatenate([np.zeros_like(log.tau), log.tau]).T[keep].reshape(-1)
    beta, *_ = np.linalg.lstsq(A, b, rcond=None)
    # the lumped vector with these base parameters nearest the prior (least-norm correction, no constraints)
    pi0 = lumped_parameters(prior)
    return pi0 + np.linalg.pinv(base.E) @ (beta - base.E @ pi0)


def lumped_model_errors(reg, pi, pt, samples=300, seed=0):
    """Worst relative M and g errors over random q, from the regressor (so that an inconsistent
    estimate, which has no robot file, is measured too): with dq = 0 and theta = q the link rows
    are ``M(q) ddq + g(q)`` (for a URDF arm through Pinocchio's regressor, the same M and g as
    Pinocchio's crba and gravity on the written URDF)."""
    n = reg.n
    worst_m = worst_g = 0.0
    zero = np.zeros((n, 1))
    for q in np.random.default_rng(seed).uniform(-np.pi, np.pi, (samples, n)):
        qc = q[:, None]
        cols = [np.eye(n)[:, [k]] for k in range(n)]
        Yg = reg.evaluate(qc, zero, zero, qc, zero, zero)[0, :n]
        g_e, g_t = Yg @ pi, Yg @ pt
        M_e = np.column_stack([reg.evaluate(qc, zero, c, qc, zero, zero)[0, :n] @ pi - g_e for c in cols])
        M_t = np.column_stack([reg.evaluate(qc, zero, c, qc, zero, zero)[0, :n] @ pt - g_t for c in cols])
        worst_m = max(worst_m, np.linalg.norm(M_e - M_t, 2) / np.linalg.norm(M_t, 2))
        worst_g = max(worst_g, np.linalg.norm(g_e - g_t) / np.linalg.norm(g_t))
    return float(worst_m), float(worst_g)


def errors(pi, true, prior):
    pt = lumped_parameters(true)
    n = true.n
    names = build_regressor(prior).names

    def rel(kind):
        idx = [names.index(f"{kind}_{i + 1}") for i in range(n)]
        return float(np.max(np.abs(pi[idx] - pt[idx]) / pt[idx]))

    em, eg = lumped_model_errors(build_regressor(prior), pi, pt)
    return em, eg, rel("stiffness"), rel("motor_inertia"), rel("motor_viscous"), rel("link_viscous")


def run_case(label, true_path, prior_path, limit, repeat):
    true = load_robot(true_path)
    prior = load_robot(prior_path)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "log.csv"
        excitation_log(prior, true, path, seed=0)
        # fjr identify, fresh interpreter
        best = np.inf
        for _ in range(repeat):
            cmd = [sys.executable, "-m", "fjr_symbolic.cli", "identify", "--robot", str(prior_path), "--log", str(path),
                   "--out", str(Path(tmp) / "arm.toml")]
            t0 = time.perf_counter()
            proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, check=False)
            best = min(best, time.perf_counter() - t0)
            if proc.returncode != 0:
                raise SystemExit(proc.stderr)
        arm = load_robot(Path(tmp) / "arm.toml")
        rows.append(("fjr identify (fresh process)", best, errors(lumped_parameters(arm), true, prior)))
        # library call
        best, res = np.inf, None
        for _ in range(repeat):
            t0 = time.perf_counter()
            res = identify(prior, [read_log(path, prior.n)])
            best = min(best, time.perf_counter() - t0)
        rows.append(("read_log + identify (in-process)", best, errors(res.pi, true, prior)))
        best, pi = np.inf, None
        for _ in range(repeat):
            t0 = time.perf_counter()
            pi = baseline(prior, path)
            best = min(best, time.perf_counter() - t0)
        rows.append(("baseline: SG(61, 4) + plain LS", best, errors(pi, true, prior)))
    print(f"{label}: identification of a 30 s, 3-joint, 1 kHz log (held-out {Path(true_path).stem}), best of "
          f"{repeat}; limit {limit:.0f} s")
    print(f"{'method':34s} {'wall [s]':>9s} {'/limit':>7s} {'M [%]':>8s} {'g [%]':>8s} {'K [%]':>8s} {'J [%]':>8s} "
          f"{'b_m [%]':>8s} {'b_l [%]':>8s}")
    for name, wall, e in rows:
        print(f"{name:34s} {wall:9.2f} {wall / limit:7.3f} " + " ".join(f"{100 * x:8.3f}" for x in e))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=1, help="runs of each method (the best is reported)")
    parser.add_argument("--case", choices=[c[0] for c in CASES] + ["all"], default="all", help="which arm")
    args = parser.parse_args()
    for label, true_path, prior_path, limit in CASES:
        if args.case in ("all", label):
            run_case(label, true_path, prior_path, limit, args.repeat)


if __name__ == "__main__":
    main()
