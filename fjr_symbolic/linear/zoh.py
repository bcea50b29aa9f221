"""The exact zero-order hold: ``expm`` of stacks of small matrices, batched."""

from __future__ import annotations

import numpy as np


def exact_zoh(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation ``expm([[A, B], [0, 0]] dt) = [[Phi, Gamma], [0, I]]`` (batched)."""
    A, B = np.asarray(A, dtype=float), np.asarray(B, dtype=float)
    nx, nu = B.shape[-2:]
    aug = np.zeros((*A.shape[:-2], nx + nu, nx + nu))
    aug[..., :nx, :nx], aug[..., :nx, nx:] = A, B
    e = expm(aug * dt)
    return e[..., :nx, :nx], e[..., :nx, nx:]


_PADE13 = (64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0, 129060195264000.0,
           10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0, 40840800.0, 960960.0, 16380.0, 182.0, 1.0)
"""Coefficients of the degree-13 Pade approximant of exp (Higham 2005)."""


def expm(X: np.ndarray) -> np.ndarray:
    """``exp(X_i)`` of a stack of square matrices: scaling and squaring with the degree-13 Pade approximant
    (Higham 2005; ``scipy.linalg.expm``'s algorithm at its highest degree, in batched numpy, since the
    per-matrix calls dominate for the tuner's hundreds of small matrices)."""
    X = np.asarray(X, dtype=float)
    shape = X.shape
    X = X.reshape(-1, *shape[-2:])
    norm = np.max(np.sum(np.abs(X), axis=-2), axis=-1)                     # 1-norm
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(norm > 5.371920351148152, np.ceil(np.log2(norm / 5.371920351148152)), 0.0)
    s = np.where(np.isfinite(s), s, 0).astype(int)
    X = X / np.exp2(s)[:, None, None]
    b = _PADE13
    eye = np.eye(shape[-1])
    X2 = X @ X
    X4 = X2 @ X2
    X6 = X4 @ X2
    U = X @ (X6 @ (b[13] * X6 + b[11] * X4 + b[9] * X2) + b[7] * X6 + b[5] * X4 + b[3] * X2 + b[1] * eye)
    V = X6 @ (b[12] * X6 + b[10] * X4 + b[8] * X2) + b[6] * X6 + b[4] * X4 + b[2] * X2 + b[0] * eye
    R = np.linalg.solve(V - U, V + U)
    for k in range(int(s.max(initial=0))):
        more = s > k
        R[more] = R[more] @ R[more]
    return R.reshape(shape)
