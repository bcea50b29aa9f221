"""The search space of a study: its tuned scalars as a box, and the gains they stand for."""

from __future__ import annotations

from dataclasses import fields

import numpy as np

from fjr_symbolic.checks import API
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import LawGains, Size
from fjr_symbolic.tune.study import Study


def search_bounds(study: Study) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Flattened (lower, upper, log-flag) arrays of the tuned scalars, in :attr:`Study.tune` order."""
    lo = np.concatenate([np.asarray(b.lower) for b in study.tune])
    hi = np.concatenate([np.asarray(b.upper) for b in study.tune])
    log = np.concatenate([np.full(len(b.lower), b.log) for b in study.tune])
    return lo, hi, log


def set_points(study: Study) -> np.ndarray:
    """The distinct set points of the study's scenarios, in order of appearance, shape (Q, n) [rad]."""
    out: list[tuple[float, ...]] = []
    for sc in study.scenarios:
        if sc.qd not in out:
            out.append(sc.qd)
    return np.array(out, dtype=float)


def gains_from_vector(study: Study, base: LawGains, x: np.ndarray) -> LawGains:
    """The law's gains with the tuned scalars ``x`` (physical values) and the fixed gains.

    Parameters
    ----------
    study : Study
    base : LawGains
        Start gains of ``study.law`` (the paper's by default); gains neither tuned nor fixed
        keep their value from here.
    x : numpy.ndarray
        Tuned scalars in :func:`search_bounds` order (physical, not log).

    Returns
    -------
    LawGains
        Validated gains of ``study.law``.
    """
    cls = type(base)
    sizes = study.law.gain_sizes
    kw = {f.name: getattr(base, f.name) for f in fields(base) if f.name != "source"}
    kw.update(dict(study.fixed))
    x = np.asarray(x, dtype=float).ravel()
    if x.size != study.dimension:
        raise FJRInputError(API, "x", f"needs {study.dimension} tuned scalars, got {x.size}")
    i = 0
    for b in study.tune:
        k = len(b.lower)
        vals = tuple(float(v) for v in x[i:i + k])
        kw[b.name] = vals if sizes[b.name] is not Size.SCALAR else vals[0]
        i += k
    return cls(**kw)


def vector_from_gains(study: Study, gains: LawGains) -> np.ndarray:
    """The tuned scalars of ``gains`` in :func:`search_bounds` order (inverse of :func:`gains_from_vector`)."""
    return np.concatenate([np.atleast_1d(np.asarray(getattr(gains, b.name), dtype=float)) for b in study.tune])
