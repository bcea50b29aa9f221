"""Errors the workbench raises for bad input.

Every error a user can cause (a wrong robot file, a non-positive gain, a stiffness that
breaks assumption A1, a NaN) is an :class:`FJRInputError`.  Its message names the source
(file or API argument), the field and the reason, so the CLI prints it as it is and exits
non-zero instead of showing a traceback.
"""

from __future__ import annotations


class FJRInputError(ValueError):
    """Bad input: the message names the source, the field and the reason.

    Parameters
    ----------
    source : str
        Where the input came from: a file path, or ``"<api>"`` for Python arguments.
    field : str
        The offending field, e.g. ``"joint[2].link_mass"`` (joints count from 1).
    reason : str
        Why it is refused, phrased for the user.
    """

    def __init__(self, source: str, field: str, reason: str) -> None:
        self.source = source
        self.field = field
        self.reason = reason
        super().__init__(f"{source}: {field}: {reason}")
