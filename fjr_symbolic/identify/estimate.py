"""Identification: logs -> base parameters (weighted LS) -> physically consistent robot description.

::

    logs --read_log--> ExperimentLog --estimate_derivatives--> Derivatives (zero-phase filter)
                                                               |
    prior --build_regressor--> Regressor (planar: CasADi, model (1);   |
              |                URDF: Pinocchio + the model's drives)  |
              |                                                v
              +--base_parameters--> BaseParameters ----> stacked Y_b beta = (0 | tau)
                                                               |
                     checks (samples, excitation) <------------+
                     OLS -> per-equation noise -> weighted LS (beta_hat, standard errors)
                     constrained weighted LS (cvxpy, consistency.py) -> pi -> Robot (planar or URDF)

Weights.  The 2 n equations have different noise (the link rows carry the errors of the
estimated accelerations, the motor rows the torque noise): an ordinary LS fit gives each
equation's residual RMS sigma_e, and every row of equation e is divided by sigma_e.

Standard errors.  ``cov(beta_hat) = s^2 (A^T A)^{-1}`` of the weighted problem ``A beta = c``,
inflated by ``fs_kept / (2 f_c)``: the residuals are band-limited to the filter's cut-off
f_c, so of the kept samples (``fs_kept`` per second) only ``2 f_c`` per second are independent.
They are the errors of the unconstrained estimate; where no consistency constraint is
active the constrained estimate equals it.

Torque fit.  ``NRMSE_i = rms(tau_i - tau_hat_i) / rms(tau_i)`` with tau the logged torque
through the same zero-phase filter as the positions and tau_hat the identified model's
motor equation on the filtered motion.  The motor equation does not see the links, so each log
also gets a link-side NRMSE, ``rms(e_link,i) / rms(K_i (theta_i - q_i))``: how much of the spring
torque the identified M, C, g and link friction leave unexplained.

Logs that contradict the prior.  If the weighted LS fit (the best of the prior's model class)
leaves more than ``max_link_nrmse`` (20 %) of a joint's link-side torque unexplained on a fitting
log, the prior's geometry is wrong for these logs (a URDF axis or origin, a planar link length,
a sign convention): refused before the constrained fit, naming the joints, their axes and the
parameters those axes keep out of (1) (:func:`check_link_fit`).

Excitation check.  The columns of the stacked base regressor are normalised to unit norm; its
condition number must stay below ``max_condition`` (default 50).  Otherwise the right singular
vectors of the small singular values name the base parameters the logs do not excite.  Measured
on the shipped 2- and 3-joint robots: designed excitations give 3-9 (and errors well below 1 %);
with one motor held still by its PD the condition number is 120 and that joint's motor friction
comes out 70 times too large, so the limit sits between.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.identify.base import BaseParameters, base_parameters
from fjr_symbolic.identify.consistency import Bound, bound_error, constrained_fit, nearest_in_null_space
from fjr_symbolic.identify.log import Derivatives, ExperimentLog, estimate_derivatives
from fjr_symbolic.identify.parameters import AnyRegressor, build_regressor, lumped_parameters, robot_from_lumped
from fjr_symbolic.identify.urdf_regressor import joint_axes
from fjr_symbolic.model import build_model
from fjr_symbolic.progress import say
from fjr_symbolic.robot import Robot, UrdfRobotDescription


@dataclass(frozen=True)
class IdentifyOptions:
    """Settings of :func:`identify`."""

    cutoff: float | None = None
    """Low-pass cut-off of the derivative filter [Hz]; ``None`` chooses it from each log."""
    snr_db: float = 60.0
    """Margin over the noise floor that defines the chosen cut-off [dB]."""
    max_condition: float = 50.0
    """Largest condition number of the column-normalised base regressor accepted [-]."""
    bounds: tuple[Bound, ...] = ()
    """Extra bounds on lumped parameters."""
    name: str | None = None
    """Name of the identified robot (default: the prior's name + ``-identified``)."""
    max_link_nrmse: float = 0.2
    """Largest fraction of a joint's link-side torque the weighted LS fit may leave unexplained on a
    fitting log (:meth:`TorqueTrace.link_nrmse`; good fits leave below 1 %) [-]."""

    def __post_init__(self) -> None:
        if self.cutoff is not None and not (math.isfinite(self.cutoff) and self.cutoff > 0):
            raise FJRInputError("<api>", "cutoff", f"must be a finite number > 0 Hz, got {self.cutoff!r}")
        if not (math.isfinite(self.snr_db) and self.snr_db > 0):
            raise FJRInputError("<api>", "snr_db", f"must be > 0 dB, got {self.snr_db!r}")
        if not (math.isfinite(self.max_condition) and self.max_condition > 1):
            raise FJRInputError("<api>", "max_condition", f"must be > 1, got {self.max_condition!r}")
        if not (math.isfinite(self.max_link_nrmse) and self.max_link_nrmse > 0):
            raise FJRInputError("<api>", "max_link_nrmse", f"must be a finite number > 0, got {self.max_link_nrmse!r}")


@dataclass(frozen=True, eq=False)
class Stacked:
    """The stacked regression of several logs: ``Y pi = b`` row by row."""

    Y: np.ndarray
    """(N, 2 n, p) regressor."""
    b: np.ndarray
    """(N, 2 n) right-hand sides (0 for link rows, the filtered tau for motor rows) [Nm]."""
    tau_measured: np.ndarray
    """(N, n) the logged motor torques at the same samples [Nm]."""
    spans: tuple[tuple[str, int, int], ...]
    """(source, first row, end row) of each log."""
    bandwidth_ratio: float
    """Kept samples per second over ``2 f_c`` (the standard-error inflation) [-]."""


def condition_number(Y: np.ndarray) -> float:
    """Condition number of ``Y`` (rows x columns) with its columns scaled to unit norm (inf if a column is 0).

    Computed as ``sqrt(lambda_max / lambda_min)`` of the Gram matrix ``Yn^T Yn`` formed by ``einsum``
    (no multithreaded BLAS: on a loaded 2-core machine OpenBLAS's threads made the SVD of a
    1200 x 33 block 50 times slower, 0.1 s, and the excitation design makes hundreds of them);
    accurate while the condition number is far below 1e8.
    """
    Y = np.asarray(Y, dtype=float).reshape(-1, np.asarray(Y).shape[-1])
    norms = np.sqrt(np.einsum("ki,ki->i", Y, Y))
    if np.any(norms <= 1e-12 * max(norms.max(), 1e-300)):
        return math.inf
    Yn = Y / norms
    ev = np.linalg.eigvalsh(np.einsum("ki,kj->ij", Yn, Yn))
    return float(math.sqrt(ev[-1] / ev[0])) if ev[0] > 1e-16 * ev[-1] else math.inf


def filtered_regressor(reg: AnyRegressor, d: Derivatives) -> np.ndarray:
    """Y on a log's motion at its kept samples, (N, 2 n, p): computed from the wide-band signals and
    filtered like the torque (parallel filtering, :mod:`fjr_symbolic.identify.log`)."""
    Y = reg.evaluate(*d.wide)
    N, rows, p = Y.shape
    out = np.zeros((len(range(N)[d.keep]), rows, p))
    live = np.flatnonzero(np.any(Y != 0, axis=(0, 1)))  # structurally zero columns stay zero
    for block in np.array_split(live, max(1, live.size // 8)):  # a few columns at a time: bounded memory
        out[:, :, block] = np.moveaxis(d.lowpass(np.moveaxis(Y[:, :, block], 0, -1)), -1, 0)[d.keep]
    return out


def stack(reg: AnyRegressor, derivatives: Sequence[Derivatives]) -> Stacked:
    """Evaluate the regressor on each log's filtered signals and stack them."""
    Ys, bs, taus, spans = [], [], [], []
    row, ratios = 0, []
    for d in derivatives:
        Y = filtered_regressor(reg, d)
        tau = d.tau[:, d.keep]
        b = np.concatenate([np.zeros_like(tau), tau]).T
        Ys.append(Y)
        bs.append(b)
        taus.append(d.tau_measured[:, d.keep].T)
        spans.append((d.source, row, row + Y.shape[0]))
        row += Y.shape[0]
        ratios.append(d.fs_kept / (2 * d.cutoff))
    return Stacked(Y=np.concatenate(Ys), b=np.concatenate(bs), tau_measured=np.concatenate(taus), spans=tuple(spans),
                   bandwidth_ratio=float(max(1.0, max(ratios))))


def check_excitation(Yb: np.ndarray, base: BaseParameters, max_condition: float, source: str,
                     motion: np.ndarray | None = None) -> float:
    """The condition number of the column-normalised base regressor, or an error naming what is not excited.

    The weakly excited base parameters are those with a share above 0.2 in a right singular vector of
    a singular value below ``s_max / max_condition`` (from the eigenvectors of the normalised Gram
    matrix); ``motion``, each joint's RMS link velocity in the logs, adds which of those parameters'
    joints moved least (below 25 % of the fastest joint).

    Raises
    ------
    FJRInputError
        If the condition number exceeds ``max_condition`` (or a column is zero).
    """
    names = [base.names[j] for j in base.independent]
    norms = np.sqrt(np.einsum("ki,ki->i", Yb, Yb))
    zero = [names[j] for j in np.flatnonzero(norms <= 1e-9 * norms.max())]
    if zero:
        raise FJRInputError(source, ", ".join(zero), "cannot be identified: the logs do not excite them "
                            "(their regressor columns are zero)")
    Yn = Yb / norms
    ev, V = np.linalg.eigh(np.einsum("ki,kj->ij", Yn, Yn))   # ascending: s^2 and the right singular vectors
    s = np.sqrt(np.maximum(ev, 0.0))
    cond = float(s[-1] / s[0]) if s[0] > 0 else math.inf
    if cond > max_condition:
        weak = set()
        for k in np.flatnonzero(s < s[-1] / max_condition):
            weak |= {names[j] for j in np.flatnonzero(np.abs(V[:, k]) > 0.2)}
        listed = ", ".join(n for n in names if n in weak)
        still = ""
        if motion is not None:
            involved = {int(n.rsplit("_", 1)[1]) - 1 for n in weak}
            slow = [i for i in sorted(involved) if motion[i] < 0.25 * motion.max()]
            if slow:
                still = (f"; of their joints, {', '.join(str(i + 1) for i in slow)} moved least (RMS velocity "
                         f"{', '.join(f'{motion[i]:.2g}' for i in slow)} rad/s, the fastest joint "
                         f"{motion.max():.2g})")
        raise FJRInputError(source, listed, f"cannot be identified: the regressor is badly conditioned "
                            f"(condition number {cond:.3g} > {max_condition:g}){still}; excite these parameters "
                            "more (larger or faster motion of their joints)")
    return cond


@dataclass(frozen=True, eq=False)
class TorqueTrace:
    """Measured and predicted motor torques of one log at the kept samples."""

    source: str
    """The log file."""
    t: np.ndarray
    """Times (N,) [s]."""
    measured: np.ndarray
    """Logged motor torque through the log's derivative filter (n, N) [Nm]: the band the model
    describes (a position loop's chatter on quantised encoders lies above it)."""
    predicted: np.ndarray
    """Torque the identified model predicts on the log's filtered motion (n, N) [Nm]."""
    sha256: str = ""
    """SHA-256 of the log file's bytes (:attr:`~fjr_symbolic.identify.log.ExperimentLog.sha256`)."""
    cutoff: float = math.nan
    """Cut-off of the log's derivative filter [Hz]."""
    spring: np.ndarray | None = None
    """The spring torque ``K (theta - q)`` of the identified K on the log's motion (n, N) [Nm]: what the
    link side of (1) must balance."""
    link_residual: np.ndarray | None = None
    """The identified model's link equations ``M q'' + C q' + g + tau_fl - K (theta - q)`` on the log's
    motion (n, N) [Nm] (0 for a perfect model)."""

    @property
    def nrmse(self) -> np.ndarray:
        """Per-joint ``rms(measured - predicted) / rms(measured)`` [-]."""
        return nrmse(self.measured, self.predicted)

    @property
    def link_nrmse(self) -> np.ndarray:
        """Per-joint ``rms(link residual) / rms(spring torque)`` [-]: how much of the torque the links
        receive the identified M, C, g and link friction leave unexplained (the motor torque's NRMSE
        does not see the link side)."""
        if self.spring is None or self.link_residual is None:
            return np.full(self.measured.shape[0], math.nan)
        return nrmse(self.spring, self.spring - self.link_residual)


def torque_trace(reg: AnyRegressor, pi: np.ndarray, log: ExperimentLog, d: Derivatives, Y: np.ndarray
                 ) -> TorqueTrace:
    """The measured and predicted torques of one log from its filtered regressor ``Y`` (N, 2 n, p)."""
    n = reg.n
    cols = [reg.names.index(f"stiffness_{i + 1}") for i in range(n)]
    spring = np.stack([-Y[:, i, cols[i]] * pi[cols[i]] for i in range(n)])   # the link rows carry -(theta - q)
    return TorqueTrace(log.source, d.t[d.keep], d.tau[:, d.keep], (Y[:, n:] @ pi).T, log.sha256, d.cutoff,
                       spring=spring, link_residual=(Y[:, :n] @ pi).T)


@dataclass(frozen=True, eq=False)
class Identification:
    """The result of :func:`identify`."""

    prior: Robot
    """The prior (measured fields)."""
    robot: Robot
    """The identified, validated robot description (a URDF robot holds its identified URDF in
    ``urdf_text`` until :mod:`fjr_symbolic.identify.robot_file` writes it)."""
    base: BaseParameters
    """The structural base parameters."""
    pi: np.ndarray
    """Lumped parameters of ``robot`` (order ``base.names``)."""
    beta: np.ndarray
    """Identified base parameters (constrained fit) = ``base.beta(pi)``."""
    beta_wls: np.ndarray
    """Unconstrained weighted least-squares estimate of beta."""
    beta_se: np.ndarray
    """Standard errors of ``beta_wls`` (module docstring)."""
    condition: float
    """Condition number of the column-normalised base regressor of the fitting logs [-]."""
    sigma: np.ndarray
    """Residual RMS of each of the 2 n equations of the ordinary fit (weights 1/sigma) [Nm]."""
    cutoffs: tuple[tuple[str, float, bool], ...]
    """(log, cut-off [Hz], chosen from the log) per fitting log."""
    samples: int
    """Rows per equation used in the fit."""
    fit_traces: tuple[TorqueTrace, ...] = ()
    """Measured and predicted torques of each fitting log."""
    solver_status: tuple[str, ...] = ()
    """cvxpy's status of the constrained fit and of the choice in the null space (``optimal``, or
    ``optimal_inaccurate``: met the solver's reduced tolerances)."""

    @property
    def fit_nrmse(self) -> dict[str, np.ndarray]:
        """Per fitting log: per-joint torque NRMSE ``rms(tau - tau_hat) / rms(tau)`` [-]."""
        return {tr.source: tr.nrmse for tr in self.fit_traces}

    def separately_identified(self) -> dict[str, tuple[float, float]]:
        """Lumped parameters that are base parameters on their own: name -> (value, standard error)."""
        out = {}
        for k, row in enumerate(self.base.E):
            nz = np.flatnonzero(row)
            if nz.size == 1:
                out[self.base.names[nz[0]]] = (float(self.pi[nz[0]]), float(self.beta_se[k]))
        return out


def nrmse(measured: np.ndarray, predicted: np.ndarray) -> np.ndarray:
    """Per-joint ``rms(measured - predicted) / rms(measured)`` over samples (rows (n, N))."""
    return np.sqrt(np.mean((measured - predicted) ** 2, axis=1) / np.mean(measured ** 2, axis=1))


def identify(prior: Robot, logs: Sequence[ExperimentLog], options: IdentifyOptions = IdentifyOptions(),
             regressor: AnyRegressor | None = None) -> Identification:
    """Identify the robot of ``prior`` from logged experiments (module docstring).

    Raises
    ------
    FJRInputError
        A log whose joint count disagrees, fewer samples than parameters, too little
        excitation (naming the parameters), an infeasible bound (naming it), an identified
        URDF arm that fails A1 (more than :data:`~fjr_symbolic.identify.consistency.A1_FIT_MAX_JOINTS`
        joints, where A1 is not a constraint of the fit).
    """
    if not logs:
        raise FJRInputError("<api>", "logs", "at least one log is needed")
    sources = ", ".join(log.source for log in logs)
    for log in logs:
        if log.n != prior.n:
            raise FJRInputError(log.source, f"q_{log.n}", f"the log has {log.n} joints, the prior robot {prior.n}")
    reg = regressor or build_regressor(prior)
    base = base_parameters(reg)
    for bnd in options.bounds:
        reason = bound_error(bnd, reg)
        if reason is not None:
            raise FJRInputError("<api>", "bounds", reason)
    for log in logs:
        if len(log) < base.r:
            raise FJRInputError(log.source, "t",
                                f"{len(log)} samples are fewer than the {base.r} parameters to identify")
    say(f"identify: filtering {len(logs)} log(s) and evaluating the regressor")
    derivs = [estimate_derivatives(log, options.cutoff, options.snr_db) for log in logs]
    data = stack(reg, derivs)
    N, rows, _ = data.Y.shape
    if N < base.r:
        raise FJRInputError(sources, "t", f"{N} usable samples are fewer than the {base.r} parameters")
    ind = list(base.independent)
    Yb = data.Y[:, :, ind]
    motion = np.sqrt(np.mean(np.concatenate([d.dq[:, d.keep] for d in derivs], axis=1) ** 2, axis=1))
    cond = check_excitation(Yb.reshape(-1, base.r), base, options.max_condition, sources, motion)
    # ordinary LS -> per-equation noise -> weighted LS
    say(f"identify: weighted least squares, {base.r} base parameters from {N} samples per equation")
    A0, b0 = Yb.reshape(-1, base.r), data.b.reshape(-1)
    beta0, *_ = np.linalg.lstsq(A0, b0, rcond=None)
    resid = (A0 @ beta0 - b0).reshape(N, rows)
    sigma = np.sqrt(np.mean(resid ** 2, axis=0))
    sigma = np.where(sigma > 0, sigma, max(float(sigma.max()), 1e-12))
    A = (Yb / sigma[None, :, None]).reshape(-1, base.r)
    c = (data.b / sigma[None, :]).reshape(-1)
    Q, R = np.linalg.qr(A)
    qc = Q.T @ c
    beta_wls = np.linalg.solve(R, qc)
    dof = max(A.shape[0] - base.r, 1)
    s2 = float(np.sum((A @ beta_wls - c) ** 2)) / dof
    Rinv = np.linalg.inv(R)
    beta_se = np.sqrt(s2 * data.bandwidth_ratio * np.sum(Rinv ** 2, axis=1))
    # the logs must agree with the prior's chain: the best fit of its model class explains the link side
    for src, a, b in data.spans:
        check_link_fit(wls_trace(data.Y[a:b], base, beta_wls, prior.n, src), prior, base, options.max_link_nrmse)
    # constrained fit over the lumped parameters, then the unidentifiable directions nearest the prior
    pi_prior = lumped_parameters(prior)
    R_se = R / math.sqrt(s2) if s2 > 0 else R  # cost in units of the standard errors
    statuses: list[str] = []
    say("identify: fit with physical consistency as constraints (cvxpy)")
    pi_fit = constrained_fit(R_se, beta_wls, base.E, prior, reg, options.bounds, sources, statuses)
    pi = nearest_in_null_space(pi_fit, base.null_space(), pi_prior, prior, reg, options.bounds, statuses)
    robot = robot_from_lumped(prior, pi, options.name or f"{prior.name}-identified", source="<identified>")
    if isinstance(robot, UrdfRobotDescription):
        build_model(robot)  # M(q) positive definite, A1 against the trigonometric bound of the identified chain
    pi_written = lumped_parameters(robot)
    traces = tuple(torque_trace(reg, pi_written, log, d, data.Y[a:b])
                   for log, d, (_, a, b) in zip(logs, derivs, data.spans))
    return Identification(prior=prior, robot=robot, base=base, pi=pi_written, beta=base.beta(pi_written),
                          beta_wls=beta_wls, beta_se=beta_se, condition=cond, sigma=sigma,
                          cutoffs=tuple((d.source, d.cutoff, d.chosen_from_log) for d in derivs),
                          samples=N, fit_traces=traces, solver_status=tuple(statuses))


def validate(result: Identification, logs: Sequence[ExperimentLog], options: IdentifyOptions = IdentifyOptions(),
             regressor: AnyRegressor | None = None) -> tuple[TorqueTrace, ...]:
    """Measured and predicted torques of the identified robot on other logs (``.nrmse`` per joint)."""
    reg = regressor or build_regressor(result.prior)
    out = []
    for log in logs:
        if log.n != result.prior.n:
            raise FJRInputError(log.source, f"q_{log.n}",
                                f"the log has {log.n} joints, the prior robot {result.prior.n}")
        d = estimate_derivatives(log, options.cutoff, options.snr_db)
        out.append(torque_trace(reg, result.pi, log, d, filtered_regressor(reg, d)))
    return tuple(out)


def wls_trace(Y: np.ndarray, base: BaseParameters, beta: np.ndarray, n: int, source: str) -> TorqueTrace:
    """The link side of the unconstrained fit ``beta`` on one log's regressor ``Y`` (N, 2 n, p) (the best
    the prior's model class does: no constraint can make it explain more)."""
    Yb = Y[:, :, list(base.independent)]
    cols = [base.independent.index(base.names.index(f"stiffness_{i + 1}")) for i in range(n)]
    spring = np.stack([-Yb[:, i, cols[i]] * beta[cols[i]] for i in range(n)])
    motor = (Yb[:, n:] @ beta).T
    return TorqueTrace(source, np.zeros(Y.shape[0]), motor, motor, spring=spring, link_residual=(Yb[:, :n] @ beta).T)


def check_link_fit(trace: TorqueTrace, prior: Robot, base: BaseParameters, limit: float) -> None:
    """Refuse a fit that leaves more than ``limit`` of a joint's link-side torque unexplained.

    The logs then contradict the prior's geometry (a URDF joint's axis or origin, a planar link
    length, a sign convention of the log).  For a URDF prior the message gives the axes of the
    joints that misfit and names the parameters of their bodies that those axes keep out of (1)
    (e.g. every gravity parameter, for an axis parallel to gravity): a torque the logs show and
    the prior's chain cannot produce is often theirs.

    Raises
    ------
    FJRInputError
        Naming the prior file and the joints.
    """
    values = trace.link_nrmse
    bad = [i for i in range(values.size) if values[i] > limit]
    if not bad:
        return
    joints = ", ".join(str(i + 1) for i in bad)
    field = ", ".join(f"joint[{i + 1}]" for i in bad)
    what = (f"the identified model leaves {', '.join(f'{100 * values[i]:.0f} %' for i in bad)} of the link-side "
            f"torque of joint(s) {joints} in {trace.source} unexplained (limit {100 * limit:.0f} %): the logs "
            "contradict the prior")
    if not isinstance(prior, UrdfRobotDescription):
        raise FJRInputError(prior.source, field, f"{what}; check its link lengths and the log's sign conventions")
    axes = joint_axes(prior)
    axis_text = ", ".join("(" + ", ".join(f"{x:.3g}" for x in axes[i]) + ")" for i in bad)
    never = [base.names[j] for j in base.zero if base.names[j].startswith("link_")
             and int(base.names[j].rsplit("_", 1)[1]) - 1 in bad]
    down = np.asarray(prior.gravity_vector) / max(prior.gravity, 1e-300)
    vertical = [str(i + 1) for i in bad if abs(abs(float(axes[i] @ down)) - 1) < 1e-6]
    keeps = f"; with the axes {axis_text} (base frame, q = 0" + (f"; joint(s) {', '.join(vertical)} turning about "
                                                                 "the vertical" if vertical else "") + ")"
    keeps += f" the prior keeps {', '.join(never)} out of (1)" if never else ""
    raise FJRInputError(prior.source, field, f"{what}{keeps}: check the joints' axes and origins in the URDF "
                        "(and the log's sign conventions)")
