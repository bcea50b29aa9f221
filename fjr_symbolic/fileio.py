"""Writing output files atomically: a temporary file beside the target, renamed over it.

An interrupted or failed write never leaves a half-written file over a previous good one,
and never leaves the temporary file behind.
"""

from __future__ import annotations

import os
from pathlib import Path

from fjr_symbolic.errors import FJRInputError


def atomic_write(path: str | Path, data: str | bytes, field: str = "<file>") -> Path:
    """Write ``data`` (text as UTF-8 with ``\\n`` line ends, or bytes) to ``path`` atomically.

    Raises
    ------
    FJRInputError
        Naming ``path`` and ``field`` (e.g. the CLI option) if it cannot be written.
    """
    target = Path(path)
    if target.is_dir():
        raise FJRInputError(str(target), field, "is a directory, not a file")
    tmp = target.with_name(target.name + ".tmp")
    payload = data.encode("utf-8") if isinstance(data, str) else data
    try:
        with open(tmp, "wb") as fh:
            fh.write(payload)
        os.replace(tmp, target)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise FJRInputError(str(target), field, f"cannot be written: {exc.strerror}") from None
    return target


def cache_dir() -> Path:
    """The workbench's disk cache: ``$FJR_CACHE_DIR`` or ``~/.cache/fjr-workbench`` (created by its users)."""
    env = os.environ.get("FJR_CACHE_DIR")
    return Path(env) if env else Path.home() / ".cache" / "fjr-workbench"
