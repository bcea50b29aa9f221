"""The table of ``fjr`` subcommands: name, one-line help, the module that defines it.

``fjr --help`` is printed from this table alone, and ``fjr CMD ...`` imports the module of
``CMD`` only: a subcommand's dependencies (cvxpy, scipy.optimize, matplotlib, Dask, the
target tools) are paid by the command that uses them, not by every command the user types.
The module's ``register(subparsers)`` adds the full parser with the help from here
(:func:`help_of`), so the one-line help is written once.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Command:
    """One subcommand of ``fjr``."""

    name: str
    """What the user types, e.g. ``"model"``."""
    help: str
    """The line of ``fjr --help`` (argparse help: ``%`` doubled)."""
    module: str
    """The module whose ``register(subparsers)`` adds the subcommand's parser."""

    def __post_init__(self) -> None:
        if not self.name.isidentifier() or not self.help or not self.module.startswith("fjr_symbolic.cli."):
            raise ValueError(f"bad subcommand entry {self!r}")


COMMANDS: tuple[Command, ...] = (
    Command("model", "print the robot summary: M(q), g(q), the A1 margin, theta_d", "fjr_symbolic.cli.model_cmd"),
    Command("verify", "check every proof obligation of the PBC-LSE stability argument (section 5), or another law's",
            "fjr_symbolic.cli.verify_cmd"),
    Command("simulate", "simulate one law at the firmware rate and print the paper's indexes",
            "fjr_symbolic.cli.simulate_cmd"),
    Command("compare", "run the four laws (or --laws all) and print the paper's Tables 1-3 beside the simulation",
            "fjr_symbolic.cli.compare_cmd"),
    Command("study", "tuning studies: 'fjr study init' writes a study for a robot", "fjr_symbolic.cli.study_cmd"),
    Command("tune", "tune the gains of a law against the simulated indexes (study file)", "fjr_symbolic.cli.tune_cmd"),
    Command("robustness", "Monte-Carlo of gains over many perturbed robots x the study's scenarios",
            "fjr_symbolic.cli.robustness_cmd"),
    Command("codegen", "generate the C controller for firmware (any law: the paper's, practitioners', your own) "
                       "from verified gains",
            "fjr_symbolic.cli.codegen_cmd"),
    Command("excitation", "design an excitation trajectory for identification", "fjr_symbolic.cli.excitation_cmd"),
    Command("identify", "identify the arm's parameters from logged experiments", "fjr_symbolic.cli.identify_cmd"),
    Command("report", "run the whole workflow and write an HTML + Markdown report", "fjr_symbolic.cli.report_cmd"),
)
"""Every subcommand, in ``fjr --help`` order."""


def command(name: str) -> Command:
    """The table entry of subcommand ``name`` (``KeyError`` for an unknown name)."""
    for c in COMMANDS:
        if c.name == name:
            return c
    raise KeyError(name)


def help_of(name: str) -> str:
    """The one-line help of subcommand ``name``."""
    return command(name).help
