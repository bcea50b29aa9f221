"""Gains of the control laws: frozen, validated dataclasses and the TOML file.

A gains file has one table per law: the paper's four ``[pbc_lse]``, ``[pbc]``, ``[egc]``,
``[pid]``, the practitioners' five ``[pd_cgc]``, ``[pd_ogc]``, ``[pd_qbar]``, ``[torque_fb]``,
``[lqr]``, and one per user law file (named after the file's stem, declared by the law
registry of :mod:`fjr_symbolic.laws`; a gains file is read with the classes of those tables,
:func:`load_gains` ``user=``).  A table may be left out, and then that law cannot be run
from the file.  Per-joint gains are lists with one entry per joint, per-state gains (LQR's
``Q``) lists of 4 n (q, theta, dq, dtheta); all gains must be finite and positive, except
those a class lists as non-negative (``D`` of ``torque_fb``) or signed (a user law's).  The
paper's gains (the paper's section 7) are the built-in default, :func:`paper_gains`;
:func:`default_gains` adds untuned starting gains of the practitioners' laws.
"""

from fjr_symbolic.gains.base import PAPER_LAWS, LawName, Size
from fjr_symbolic.gains.classes import (
    BUILTIN_GAIN_CLASSES,
    GAIN_CLASSES,
    EGCGains,
    LawGains,
    LQRGains,
    PBCGains,
    PBCLSEGains,
    PDCGCGains,
    PDOGCGains,
    PDQbarGains,
    PIDGains,
    TorqueFBGains,
    law_gain_names,
    user_gains_class,
)
from fjr_symbolic.gains.files import GainSet, default_gains, load_gains, paper_gains, parse_gains, save_gains

__all__ = ["BUILTIN_GAIN_CLASSES", "GAIN_CLASSES", "PAPER_LAWS", "EGCGains", "GainSet", "LQRGains", "LawGains",
           "LawName", "PBCGains", "PBCLSEGains", "PDCGCGains", "PDOGCGains", "PDQbarGains", "PIDGains", "Size",
           "TorqueFBGains", "default_gains", "law_gain_names", "load_gains", "paper_gains", "parse_gains",
           "save_gains", "user_gains_class"]
