"""Base (identifiable) parameters of the regressor by QR with column pivoting (Gautier).

Some columns of the regressor Y (:mod:`fjr_symbolic.identify.parameters`) are zero or linear
combinations of others *for every motion*: for a planar chain the mass of link 1 never
enters (1), and the mass of an outer link enters only through ``l_k`` times it, lumped with the
first moments and inertias of the inner links; for a spatial chain also e.g. every parameter
of a link about a vertical first axis but its inertia about that axis.  These structural
dependencies are found once from Y at 200 seeded random states (not from the data):

* each column is scaled by its parameter's typical size (the regressor's ``scale``, from
  the prior), so that it is the torque that parameter contributes [Nm];
* a column whose norm is below ``rank_tol`` (1e-5) times the largest is *unidentifiable*;
* the rest are factorised by QR with column pivoting, ``S P = Q R`` (LAPACK's ``geqp3``,
  ``scipy.linalg.qr(pivoting=True)``), in two priority classes, so that the dependent columns
  are the link masses where there is a choice and the base parameters the textbook ones
  (``h_k + l_k sum_{j>k} m_j``, ...): first every non-mass column, then the masses (outermost
  first) projected on the orthogonal complement of the columns already chosen.  A pivot
  whose ``|R_ii|`` is below ``rank_tol`` times the largest column norm is dependent: it changes
  the torques by less than 1e-5 of the largest parameter's contribution (exact dependencies
  give 1e-16; a URDF that writes pi/2 as 1.57079 leaves the SO-100's shoulder offsets at
  1e-7, the smallest real contribution there is 5e-3);
* the dependent columns satisfy ``Y_d = Y_b K_d`` (least squares; exact for structural
  dependencies), and a coefficient through which a dependent parameter at its typical size
  moves the torques by less than the same threshold is set to 0.

The base parameters are ``beta = pi_b + K_d pi_d = E pi`` and ``Y pi = Y_b beta`` for every
pi (to ``neglected``, the largest contribution dropped): only beta can be estimated from data;
each dependent pi_d is lumped into the independent parameters it has a nonzero coefficient for.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from fjr_symbolic.identify.parameters import AnyRegressor
from fjr_symbolic.identify.regressor import random_states

RANK_TOL = 1e-5
"""Contributions (relative to the largest column of the scaled regressor) treated as zero [-]."""


@dataclass(frozen=True, eq=False)
class BaseParameters:
    """The structural base parameters ``beta = E pi`` of a regressor."""

    names: tuple[str, ...]
    """Names of the p lumped parameters pi."""
    independent: tuple[int, ...]
    """Indices into pi of the r columns kept (each base parameter is named after one)."""
    dependent: tuple[int, ...]
    """Indices of the columns that are combinations of the independent ones."""
    zero: tuple[int, ...]
    """Indices of the columns that are structurally zero (never identifiable)."""
    E: np.ndarray
    """(r, p) map from pi to beta (columns of ``zero`` are 0)."""
    neglected: float = 0.0
    """Largest torque contribution the reduction drops, relative to the largest column [-]."""

    @property
    def r(self) -> int:
        """Number of base parameters."""
        return len(self.independent)

    def beta(self, pi: np.ndarray) -> np.ndarray:
        """Base parameters of a lumped vector [units of the independent parameter]."""
        return self.E @ np.asarray(pi, dtype=float)

    def descriptions(self) -> tuple[str, ...]:
        """Each base parameter written as its combination of lumped parameters, e.g. ``a + 0.3 b``."""
        out = []
        for row in self.E:
            terms = []
            for j in np.flatnonzero(row):
                c = row[j]
                terms.append(self.names[j] if abs(c - 1) < 1e-12 else f"{c:.6g} {self.names[j]}")
            out.append(" + ".join(terms).replace("+ -", "- "))
        return tuple(out)

    def not_separately_identifiable(self) -> tuple[str, ...]:
        """Lumped parameters that cannot be estimated on their own (zero or lumped with others)."""
        lumped = {j for row in self.E if np.count_nonzero(row) > 1 for j in np.flatnonzero(row)}
        return tuple(self.names[j] for j in sorted(lumped | set(self.zero)))

    def null_space(self) -> np.ndarray:
        """(p, p - r) orthonormal basis of the directions of pi that leave beta unchanged."""
        return scipy.linalg.null_space(self.E)


def _pivoted(S: np.ndarray, threshold: float) -> list[int]:
    """Columns of ``S`` chosen by QR with column pivoting while ``|R_ii| > threshold`` (in pivot order)."""
    if S.shape[1] == 0:
        return []
    _, R, P = scipy.linalg.qr(S, mode="economic", pivoting=True)
    diag = np.abs(np.diag(R))
    rank = int(np.count_nonzero(diag > threshold))
    return [int(j) for j in P[:rank]]


def base_parameters(reg: AnyRegressor, samples: int = 200, seed: int = 0, rank_tol: float = RANK_TOL
                    ) -> BaseParameters:
    """The structural base parameters of ``reg`` (module docstring).

    Parameters
    ----------
    reg : Regressor or UrdfRegressor
    samples, seed : int
        Seeded random states at which Y is evaluated (generic motion).
    rank_tol : float
        Relative threshold of the zero columns and of the pivots' ``|R_ii|`` (module docstring).
    """
    Y = reg.evaluate(*random_states(reg.n, samples, np.random.default_rng(seed))).reshape(-1, reg.p)
    S = Y * reg.scale
    norms = np.linalg.norm(S, axis=0)
    threshold = rank_tol * float(norms.max())
    zero = np.flatnonzero(norms <= threshold)
    live = np.flatnonzero(norms > threshold)
    masses = sorted((j for j in live if reg.names[j].startswith("link_mass_")), reverse=True)
    primary = [int(j) for j in live if j not in masses]
    chosen = [primary[j] for j in _pivoted(S[:, primary], threshold)]
    Q = scipy.linalg.orth(S[:, chosen]) if chosen else np.zeros((S.shape[0], 0))
    rest = S[:, masses] - Q @ (Q.T @ S[:, masses])
    chosen += [int(masses[j]) for j in _pivoted(rest, threshold)]
    ind = np.array(sorted(chosen), dtype=int)
    dep = np.array(sorted(set(live.tolist()) - set(chosen)), dtype=int)
    Kd, *_ = np.linalg.lstsq(Y[:, ind], Y[:, dep], rcond=None)
    # a coefficient through which the dependent parameter, at its typical size, moves the torques
    # (through that base parameter's column) by less than the threshold is rounding, or the
    # least-squares noise of a near-dependency: zero
    through = np.abs(Kd) * reg.scale[dep][None, :] / reg.scale[ind][:, None] * norms[ind][:, None]
    Kd[through <= threshold] = 0.0
    dropped = np.linalg.norm(S[:, dep] - (Y[:, ind] @ Kd) * reg.scale[dep], axis=0) if dep.size else np.zeros(0)
    neglected = float(max(np.max(norms[zero], initial=0.0), np.max(dropped, initial=0.0)) / norms.max())
    r = ind.size
    E = np.zeros((r, reg.p))
    E[np.arange(r), ind] = 1.0
    E[:, dep] = Kd
    return BaseParameters(names=reg.names, independent=tuple(int(i) for i in ind),
                          dependent=tuple(int(i) for i in dep), zero=tuple(int(i) for i in zero), E=E,
                          neglected=neglected)
