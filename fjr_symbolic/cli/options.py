"""The options shared by the subcommands, each defined once: spelling, metavar, help, default, check.

A subcommand adds an option by calling its function here (``options.robot(p)``,
``options.budget(p)``, ...), never with its own ``add_argument``: ``--robot`` reads the same in
``fjr model --help`` and ``fjr tune --help`` (``tests/cli/test_options.py`` compares every
subcommand's parser).  Where an option means a different thing per command -- what ``--out``
writes, what ``--seed`` seeds, which laws ``--law`` offers -- the function takes that part as an
argument and the rest stays common.

An option with a check (``--budget`` >= 1, ``--timeout`` > 0, an output path whose directory
exists, ...) is checked while the command line is parsed, before any work: a bad value raises
:class:`~fjr_symbolic.errors.FJRInputError` naming the option, which ``fjr`` prints as one line
with exit status 2.

This module imports nothing heavier than argparse and the ground floor, so that ``fjr model``
does not pay for the options of ``fjr tune``.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from fjr_symbolic.defaults import CONTROL_PERIOD, SCHEDULER_TIMEOUT
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.gains import LawName
from fjr_symbolic.laws import ProxyScheme

CLI = "<command line>"
"""The source named by a command-line error."""

Parser = argparse._ActionsContainer
"""A parser or an argument group of one: where an option is added."""

STUDY_DEFAULT = "the study's"
"""How a help text names a default taken from the study file."""

Check = Callable[[Any], str | None]
"""An option's check: the parsed value -> ``None`` if acceptable, else the reason it is refused."""


class Checked(argparse.Action):
    """``store`` that refuses a bad value while parsing (an :class:`FJRInputError` naming the option)."""

    def __init__(self, option_strings: Sequence[str], dest: str, check: Check, **kwargs: Any) -> None:
        super().__init__(option_strings, dest, **kwargs)
        self.check = check

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: Any,
                 option_string: str | None = None) -> None:
        reason = self.check(values)
        if reason is not None:
            raise FJRInputError(CLI, option_string or self.dest, reason)
        setattr(namespace, self.dest, values)


def at_least(low: int) -> Check:
    """Check: an integer >= ``low``."""
    return lambda v: None if v >= low else f"must be >= {low}, got {v}"


def positive_finite(unit: str) -> Check:
    """Check: a finite number > 0 (in ``unit``)."""
    return lambda v: None if math.isfinite(v) and v > 0 else f"must be a finite number > 0{unit}, got {v!r}"


def writable_file(allow_stdout: bool = False) -> Check:
    """Check: a file path whose directory exists and that is not a directory (``-``: stdout)."""
    def check(path: str) -> str | None:
        if allow_stdout and path == "-":
            return None
        target = Path(path)
        if target.is_dir():
            return f"{path!r} is a directory, not a file"
        if not target.resolve().parent.is_dir():
            return f"directory of {path!r} does not exist"
        return None
    return check


def plot_format(path: str) -> str | None:
    """Check: a writable file in a format matplotlib writes (by its suffix)."""
    reason = writable_file()(path)
    if reason is not None:
        return reason
    from matplotlib.figure import Figure  # matplotlib only when a plot is asked for

    formats = Figure().canvas.get_supported_filetypes()
    suffix = Path(path).suffix.lstrip(".").lower()
    return None if suffix in formats else (f"unsupported plot format {Path(path).suffix!r} "
                                           f"(use one of: {', '.join(sorted(formats))})")


def not_a_file(path: str) -> str | None:
    """Check: a directory path (it may not exist yet) that is not an existing file."""
    return f"{path!r} exists and is not a directory" if Path(path).exists() and not Path(path).is_dir() else None


# ---- inputs ---------------------------------------------------------------------------------------

ROBOT_HELP = "robot description (TOML); default: built-in nankai-2dof"
PRIOR_HELP = "prior robot file (TOML): what is known of the arm before identification"


def robot(p: Parser, prior: bool = False) -> None:
    """``--robot FILE`` (default: the built-in paper platform) or, with ``prior``, the required
    ``--robot PRIOR`` of identification."""
    if prior:
        p.add_argument("--robot", metavar="PRIOR", required=True, help=PRIOR_HELP)
    else:
        p.add_argument("--robot", metavar="FILE", help=ROBOT_HELP)


def against(p: Parser) -> None:
    """``--against B``: a second robot file to compare the robot with (``fjr model``)."""
    p.add_argument("--against", metavar="B",
                   help="compare the robot with robot file B (the reference): max relative error of M(q) and "
                        "g(q) over --samples configurations (seeded by --seed), and K, J, each friction, the "
                        "torque limit and the gear ratio per joint")


def samples(p: Parser, what: str, default: int) -> None:
    """``--samples N`` >= 1: how many ``what`` are sampled."""
    p.add_argument("--samples", type=int, default=default, metavar="N", action=Checked, check=at_least(1),
                   help=f"number of {what} (default {default})")


def gains(p: Parser) -> None:
    """``--gains FILE`` (default: the paper's gains)."""
    p.add_argument("--gains", metavar="FILE", help="gains file (TOML); default: the paper's gains")


def study(p: Parser) -> None:
    """``--study FILE`` (default: the shipped study)."""
    p.add_argument("--study", metavar="FILE",
                   help="study file (TOML): law, gain bounds, scenarios, uncertainty, held-out robots and limits; "
                        "default: the shipped study (tuning/paper_2dof.toml)")


LAW_NAMES = ", ".join(law.value for law in LawName)
"""The built-in laws, for the help texts."""


def law(p: Parser, default: LawName | None = LawName.PBC_LSE, what: str = "control law") -> None:
    """``--law NAME``: a built-in law or a ``--law-file``'s law; ``default`` ``None`` means the study's law
    (or, with exactly one ``--law-file``, that file's law)."""
    told = "the study's" if default is None else default.value
    p.add_argument("--law", metavar="NAME", default=None,
                   help=f"{what}: a built-in law ({LAW_NAMES}) or the name (file stem) of a --law-file "
                        f"(default: {told}; with one --law-file and no --law, that file's law)")
    p.set_defaults(law_default=None if default is None else default.value)


def law_file(p: Parser) -> None:
    """``--law-file FILE.py`` (repeatable): a law of the user's own (:mod:`fjr_symbolic.laws.user`)."""
    p.add_argument("--law-file", metavar="FILE.py", action="append", default=[],
                   help="a control law of your own: a Python file defining GAINS and law(model, s) (the "
                        "contract: docs/guide/law-file.md); its gains are the gains file's table named after "
                        "the file's stem (repeatable)")


def laws(p: Parser, what: str) -> None:
    """``--laws L1,L2,...|all|paper``: several laws (the built-in ones and the ``--law-file`` ones)."""
    p.add_argument("--laws", metavar="L1,L2,...", default=None,
                   help=f"{what}: comma-separated law names, 'all' (every built-in law and every --law-file) or "
                        "'paper' (the paper's four: egc, pid, pbc, pbc_lse; the default)")


def qd(p: Parser) -> None:
    """``--qd Q1,Q2,...``: the set point; its default depends on the number of joints (and, where the
    command runs a generated study, on the torque limits)."""
    p.add_argument("--qd", metavar="Q1,Q2,...",
                   help="set point q_d [rad], one value per joint; default: the paper's (0.6, 0.5) rad for 2 joints, "
                        "continued by -0.1 rad per joint (0.6, 0.5, 0.4 for 3 joints, ...); fjr report: the study's "
                        "(a generated study shrinks that pattern until the torque limits hold it against gravity)")


def dt(p: Parser, what: str = "control period") -> None:
    """``--dt DT`` [s] (default :data:`~fjr_symbolic.defaults.CONTROL_PERIOD`)."""
    p.add_argument("--dt", type=float, default=CONTROL_PERIOD, metavar="DT", action=Checked,
                   check=positive_finite(" s"), help=f"{what} [s] (default {CONTROL_PERIOD:g})")


def scheme(p: Parser) -> None:
    """``--scheme``: the proxy discretisation."""
    p.add_argument("--scheme", choices=[s.value for s in ProxyScheme], default=ProxyScheme.EXPLICIT.value,
                   help="proxy discretisation (PBC, PBC-LSE) the firmware runs: explicit (25), the default, or "
                        "implicit backward Euler")


def ideal(p: Parser) -> None:
    """``--ideal``: exact state measurement."""
    p.add_argument("--ideal", action="store_true", help="exact state measurement (no encoder model)")


def precision(p: Parser) -> None:
    """``--precision double|single``: the floating-point type of the controller build."""
    p.add_argument("--precision", choices=("double", "single"), default="double",
                   help="floating-point type of the controller build (fjr_real): double (default) or single (float "
                        "math only, e.g. Cortex-M4F); a single build must meet the precision criterion "
                        "(fjr verify's single_precision)")


def clamp_tolerance(p: Parser) -> None:
    """``--clamp-tolerance``: raise an unreachable newton_tol instead of refusing it."""
    p.add_argument("--clamp-tolerance", action="store_true",
                   help="raise a newton_tol below what the precision can reach to the reachable value (with a "
                        "warning) instead of refusing it")


def allow_unverified(p: Parser) -> None:
    """``--allow-unverified``: write even when ``fjr verify``'s verdict fails (marked UNVERIFIED)."""
    p.add_argument("--allow-unverified", action="store_true",
                   help="write even when fjr verify rejects the gains for this robot, dt, precision and sensors: "
                        "the failed obligations go into an UNVERIFIED banner at the top of fjr_controller.h and of "
                        "the generated README (default: refuse with exit status 2, nothing written)")


def logs(p: Parser, required: bool = False) -> None:
    """``--log FILE`` (repeatable) and ``--validate FILE`` (repeatable): identification's logs."""
    p.add_argument("--log", metavar="FILE", action="append", required=required, default=None if required else [],
                   help="experiment log (t, q_i, theta_i, [dq_i, dtheta_i,] tau_i) to identify the robot from "
                        "(repeatable); --robot is the prior")
    p.add_argument("--validate", metavar="FILE", action="append", default=[],
                   help="a validation log (repeatable): torque NRMSE of the identified robot on it")


# ---- the search and where it runs -----------------------------------------------------------------

def budget(p: Parser) -> None:
    """``--budget N`` >= 1: the tuning budget (overrides the study's)."""
    p.add_argument("--budget", type=int, metavar="N", action=Checked, check=at_least(1),
                   help="candidates the global search may evaluate (overrides the study's budget; a quick "
                        "look: --budget 30)")


def seed(p: Parser, of: str, default: int | None = 0) -> None:
    """``--seed S`` >= 0 of ``of``; ``default`` ``None`` means the study's seed."""
    p.add_argument("--seed", type=int, default=default, metavar="S", action=Checked, check=at_least(0),
                   help=f"seed of {of} (default{': ' + STUDY_DEFAULT if default is None else f' {default}'})")


def resume(p: Parser) -> None:
    """``--resume``: continue from the checkpoint."""
    p.add_argument("--resume", action="store_true", help="continue the run from its checkpoint")


def workers(p: Parser) -> None:
    """``--workers K`` >= 1 (default 2)."""
    p.add_argument("--workers", type=int, default=2, metavar="K", action=Checked, check=at_least(1),
                   help="K > 1: a local process pool of K workers (default 2); 1: evaluate in this process on "
                        "2 simulator threads")


def cluster(p: Parser) -> None:
    """``--scheduler ADDR`` (Dask) and ``--timeout SECONDS`` to reach it."""
    p.add_argument("--scheduler", metavar="ADDR",
                   help="evaluate on Dask: tcp://HOST:PORT of a running scheduler, or local:N for a LocalCluster "
                        "of N worker processes on 127.0.0.1 for this run (needs the 'cluster' extra); overrides "
                        "--workers")
    p.add_argument("--timeout", type=float, default=SCHEDULER_TIMEOUT, metavar="SECONDS", action=Checked,
                   check=positive_finite(" s"),
                   help=f"seconds to wait for the --scheduler and its first worker before giving up with exit "
                        f"status 2 (default {SCHEDULER_TIMEOUT:g})")


# ---- outputs --------------------------------------------------------------------------------------

def out_file(p: Parser, what: str, default: str | None = None) -> None:
    """``--out FILE``: the file the command writes, ``what`` (required without ``default``)."""
    p.add_argument("--out", metavar="FILE", default=default, required=default is None, action=Checked,
                   check=writable_file(), help=what + (f" (default {default})" if default is not None else ""))


def out_dir(p: Parser, what: str, default: str | None, default_text: str | None = None) -> None:
    """``--out DIR``: the directory the command writes ``what`` into (created if missing)."""
    p.add_argument("--out", metavar="DIR", default=default, action=Checked, check=not_a_file,
                   help=f"directory to write {what} into, created if missing (default {default_text or default})")


def json_file(p: Parser, what: str, stdout: bool = False) -> None:
    """``--json FILE``: ``what`` as JSON (``-``: stdout, if ``stdout``)."""
    p.add_argument("--json", metavar="FILE", action=Checked, check=writable_file(allow_stdout=stdout),
                   help=f"write {what} as JSON to FILE" + (" ('-' for stdout)" if stdout else ""))


def csv_file(p: Parser, what: str) -> None:
    """``--csv FILE``: ``what`` as CSV."""
    p.add_argument("--csv", metavar="FILE", action=Checked, check=writable_file(),
                   help=f"write {what} as CSV to FILE")


def plot_file(p: Parser, what: str) -> None:
    """``--plot FILE``: a figure of ``what``; the suffix chooses the format."""
    p.add_argument("--plot", metavar="FILE", action=Checked, check=plot_format,
                   help=f"write a plot of {what} to FILE (PNG, PDF or SVG, by its suffix)")
