"""The workbench's version: one place, read by ``pyproject.toml``, ``fjr --version`` and every generated file."""

__version__ = "0.1.0"
