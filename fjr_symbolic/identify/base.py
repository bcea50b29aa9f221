"""Base (identifiable) parameters of the regressor by QR with column pivoting (Gautier).

For a planar chain some columns of the regressor Y of :mod:`fjr_symbolic.identify.regressor`
are zero or linear combinations of others *for every motion* (e.g. the mass of link 1
never enters (1); the mass of an outer link enters only through ``l_k`` times it, lumped
with the first moments and inertias of the inner links).  These structural dependencies
are found once from Y at seeded random states (not from the data):

* columns with a norm below ``zero_tol`` times the largest are *unidentifiable*;
* the others are scaled to unit norm and orthogonalised one by one (Gram-Schmidt, i.e. the
  QR factorisation ``Y P = Q R`` with the column order P fixed: every non-mass column in
  the order of pi, then the link masses from the outermost in): a column whose residual is
  below ``sqrt(rank_tol)`` is dependent, and the dependent columns satisfy exactly
  ``Y_d = Y_b K_d`` (``K_d = R_11^{-1} R_12``, computed by least squares).

The base parameters are ``beta = pi_b + K_d pi_d = E pi`` and ``Y pi = Y_b beta`` for every
pi: only beta can be estimated from data; each dependent pi_d is lumped into the
independent parameters it has a nonzero coefficient for.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from fjr_symbolic.identify.regressor import Regressor, random_states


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


def base_parameters(reg: Regressor, samples: int = 200, seed: int = 0, zero_tol: float = 1e-10,
                    rank_tol: float = 1e-8) -> BaseParameters:
    """The structural base parameters of ``reg`` (module docstring).

    Parameters
    ----------
    reg : Regressor
    samples, seed : int
        Seeded random states at which Y is evaluated (generic motion).
    zero_tol, rank_tol : float
        Relative thresholds for zero columns and for the numerical rank of the QR.
    """
    Y = reg.evaluate(*random_states(reg.n, samples, np.random.default_rng(seed))).reshape(-1, reg.p)
    norms = np.linalg.norm(Y, axis=0)
    zero = np.flatnonzero(norms <= zero_tol * norms.max())
    live = np.flatnonzero(norms > zero_tol * norms.max())
    Yn = Y / np.where(norms > 0, norms, 1.0)
    # greedy rank-revealing pass in a fixed priority order (masses last, outer links first),
    # so that the dependent columns are the link masses and the base parameters are the
    # textbook ones (h_k + l_k sum_{j>k} m_j, Izz_k + l_k^2 sum_{j>k} m_j, ...)
    masses = [j for j in live if reg.names[j].startswith("link_mass_")]
    order = [j for j in live if j not in masses] + sorted(masses, reverse=True)
    ind_list: list[int] = []
    basis = np.zeros((Yn.shape[0], 0))
    for j in order:
        col = Yn[:, j]
        resid = col - basis @ (basis.T @ col) if basis.shape[1] else col
        if np.linalg.norm(resid) > rank_tol ** 0.5:
            ind_list.append(int(j))
            basis = np.column_stack([basis, resid / np.linalg.norm(resid)])
    r = len(ind_list)
    ind = np.sort(np.array(ind_list, dtype=int))
    dep = np.array(sorted(set(live.tolist()) - set(ind_list)), dtype=int)
    Kd, *_ = np.linalg.lstsq(Y[:, ind], Y[:, dep], rcond=None)
    Kd[np.abs(Kd) < 1e-9 * max(1.0, np.abs(Kd).max())] = 0.0
    E = np.zeros((r, reg.p))
    E[np.arange(r), ind] = 1.0
    E[:, dep] = Kd
    return BaseParameters(names=reg.names, independent=tuple(int(i) for i in ind),
                          dependent=tuple(int(i) for i in dep), zero=tuple(int(i) for i in zero), E=E)
