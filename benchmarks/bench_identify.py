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

Then the accuracy on the three held-out robots of ``tests/data/identify/`` (the experiment of
``tests/identify/test_identify_accuracy.py``: a fitting and a separate validation log each), beside
the issue's tolerances.  The logs come from the workbench's own plant model (the same model class as
the identification: tanh Coulomb friction of the same width, rigid links, linear springs), so these
figures bound nothing for a real arm whose friction, links or springs differ.

    .venv/bin/python benchmarks/bench_identify.py [--repeat N] [--case planar|URDF|all] [--no-held-out]

The numbers go to ``benchmarks/results/identify.json``, ``identify.md`` and ``identify_accuracy.md`` (:mod:`record`).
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
from record import record, table

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from identify_helpers import DATA, DATA_URDF, excitation_log, model_errors  # noqa: E402 (tests/ on the path above)

from fjr_symbolic.identify import (  # noqa: E402
    base_parameters,
    build_regressor,
    identify,
    lumped_parameters,
    read_log,
    validate,
)
from fjr_symbolic.robot import load_robot  # noqa: E402

CASES = (("planar", DATA / "heldout_3dof_a.toml", DATA / "heldout_3dof_a_prior.toml", 20.0),
         ("URDF", DATA_URDF / "heldout_vertical.toml", DATA_URDF / "heldout_vertical_prior.toml", 30.0))
"""(label, true robot, prior, limit [s])."""
HELD_OUT = ("heldout_2dof", "heldout_3dof_a", "heldout_3dof_b")
TOLERANCES = {"M": 0.02, "g": 0.01, "stiffness": 0.01, "motor_inertia": 0.04, "motor_viscous": 0.20,
              "link_viscous": 0.20, "validation_nrmse": 0.05}
"""The issue's tolerances, as ``tests/identify/test_identify_accuracy.py`` asserts them [-]."""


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
    return rows


def held_out_accuracy(name: str, folder: Path) -> dict[str, float]:
    """The accuracy test's experiment on one held-out robot: worst relative errors and validation NRMSE [-]."""
    true, prior = load_robot(DATA / f"{name}.toml"), load_robot(DATA / f"{name}_prior.toml")
    reg = build_regressor(prior)
    fit = excitation_log(prior, true, folder / f"{name}_fit.csv", seed=0, regressor=reg)
    check = excitation_log(prior, true, folder / f"{name}_validate.csv", seed=1, regressor=reg)
    result = identify(prior, [fit], regressor=reg)
    validation = validate(result, [check], regressor=reg)
    err_m, err_g = model_errors(result.robot, true)
    pt = lumped_parameters(true)
    out = {"M": err_m, "g": err_g}
    for kind in ("stiffness", "motor_inertia", "motor_viscous", "link_viscous"):
        idx = [result.base.names.index(f"{kind}_{i + 1}") for i in range(true.n)]
        out[kind] = float(np.max(np.abs(result.pi[idx] - pt[idx]) / pt[idx]))
    out["validation_nrmse"] = max(float(tr.nrmse.max()) for tr in validation)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=1, help="runs of each method (the best is reported)")
    parser.add_argument("--case", choices=[c[0] for c in CASES] + ["all"], default="all", help="which arm")
    parser.add_argument("--no-held-out", action="store_true", help="skip the accuracy on the three held-out robots")
    args = parser.parse_args()
    keys = ("M", "g", "stiffness", "motor_inertia", "motor_viscous", "link_viscous")
    timing, md_rows = [], []
    for label, true_path, prior_path, limit in CASES:
        if args.case in ("all", label):
            for method, wall, e in run_case(label, true_path, prior_path, limit, args.repeat):
                timing.append({"case": label, "robot": Path(true_path).stem, "method": method, "wall_s": wall,
                               "limit_s": limit, **dict(zip(keys, e))})
                md_rows.append([f"{label} ({Path(true_path).stem})", method, f"{wall:.2f}", f"{limit:.0f}",
                                *(f"{100 * x:.3g}" for x in e)])
    out: dict[str, object] = {"repeat": args.repeat, "timing": timing}
    md = table(["arm (30 s, 3-joint, 1 kHz log)", "method", "wall [s]", "limit [s]", "M [%]", "g [%]", "K [%]",
                "J [%]", "motor viscous [%]", "link viscous [%]"], md_rows)
    md += "\n\nErrors: worst relative, M and g over 300 random q; wall time best of the runs."
    parts = {"": md}
    if not args.no_held_out:
        with tempfile.TemporaryDirectory() as tmp:
            acc = {name: held_out_accuracy(name, Path(tmp)) for name in HELD_OUT}
        for name, e in acc.items():
            print(f"{name:16s} " + ", ".join(f"{k} {100 * v:.3g} %" for k, v in e.items()))
        out["held_out"] = acc
        cols = ("M", "g", "stiffness", "motor_inertia", "motor_viscous", "link_viscous", "validation_nrmse")
        heads = ("M(q)", "g(q)", "K", "J", "motor viscous", "link viscous", "torque NRMSE, validation log")
        rows_md = [[name, *(f"{100 * e[k]:.3g}" for k in cols)] for name, e in acc.items()]
        rows_md.append(["tolerance (the test's)", *(f"{100 * TOLERANCES[k]:.3g}" for k in cols)])
        parts["accuracy"] = (table(["held-out robot (worst relative error [%])", *heads], rows_md) +
                             "\n\nEach: an excitation designed on the robot's rough prior, rehearsed on the true "
                             "robot by the motor-side PD, 30 s at 1 kHz, 65,536 link / 1.6e6 motor counts per "
                             "revolution, 0.5 % torque noise, no velocity columns; validation on a second log. "
                             "The logs come from the workbench's own plant model, the model class the "
                             "identification assumes (tanh Coulomb friction of the same width, rigid links, linear "
                             "springs).")
    print(f"results written to {record('identify', out, parts)}")


if __name__ == "__main__":
    main()
