"""Progress lines of long steps, through the standard :mod:`logging` (silent unless a handler listens).

A step that can take seconds (compiling a simulator, an excitation design's iterations, the
identification's fit, the proof obligations, ...) says what it is doing with :func:`say`, or
wraps itself in :func:`stage` (a line when it starts and one with its wall time when it ends).
The messages go to the logger ``fjr_symbolic.progress`` at level INFO: a library user sees
nothing unless they configure logging, and the ``fjr`` command (:func:`listen`) prints them on
stderr as ``fjr CMD: ...`` lines, so that every command that runs for more than a few seconds
shows where it is.  :class:`Ticker` rate-limits the lines of a loop.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TextIO

LOGGER = "fjr_symbolic.progress"
"""Name of the logger the progress lines go to."""


def say(message: str) -> None:
    """One progress line (INFO on :data:`LOGGER`)."""
    logging.getLogger(LOGGER).info(message)


@contextmanager
def stage(what: str) -> Iterator[None]:
    """``what ...`` now and ``what: done in S s`` when the block ends (not when it raises)."""
    say(f"{what} ...")
    t0 = time.perf_counter()
    yield
    say(f"{what}: done in {time.perf_counter() - t0:.1f} s")


class Ticker:
    """Progress lines of a loop, at most one per ``interval`` seconds (the first and the last always)."""

    def __init__(self, what: str, total: int | None = None, interval: float = 2.0) -> None:
        self.what, self.total, self.interval = what, total, interval
        self.last = -float("inf")

    def __call__(self, done: int, detail: str = "", final: bool = False) -> None:
        """Report ``done`` steps (of ``total``) with an optional detail."""
        now = time.perf_counter()
        if final or done <= 1 or now - self.last >= self.interval:
            self.last = now
            of = f"/{self.total}" if self.total is not None else ""
            say(f"{self.what}: {done}{of}" + (f", {detail}" if detail else ""))


@contextmanager
def listen(stream: TextIO, prefix: str) -> Iterator[None]:
    """Print the progress lines on ``stream`` as ``prefix: message`` while the block runs."""
    log = logging.getLogger(LOGGER)
    handler = logging.StreamHandler(stream)
    handler.setFormatter(logging.Formatter(f"{prefix}: %(message)s"))
    old_level, old_propagate = log.level, log.propagate
    log.addHandler(handler)
    log.setLevel(logging.INFO)
    log.propagate = False
    try:
        yield
    finally:
        log.removeHandler(handler)
        log.setLevel(old_level)
        log.propagate = old_propagate
