"""Render the package-data templates in ``fjr_symbolic/codegen/c_templates/``.

Every generated file (C, header, Makefile, README, the benchmark driver) is a template file
there; Python only computes the values.  A template is plain text with ``@NAME@``
placeholders (``NAME`` in ``[A-Z][A-Z0-9_]*``); :func:`render` replaces each with its value,
verbatim, in one pass (a value is never itself searched for placeholders).  There are no
loops or conditions in a template: repeated or optional text (the ``fjr_params`` fields, the
checks) is rendered from :class:`fjr_symbolic.codegen.layout.ParamLayout` and passed as one
value.

A placeholder without a value is an error, so a typo (in the template or in the caller's
key) cannot produce a silently wrong file; values a template does not use are ignored, so
callers can pass one shared dict (e.g. :func:`fjr_symbolic.codegen.templates.banner_values`).
(Text that must keep an ``@NAME@`` literally, e.g. a CMake ``configure_file`` input, passes
``NAME="@NAME@"``.)

Adding a file is one template in ``c_templates/`` (named ``<output>.in`` or
``<stem>.in.<ext>``, listed by ``pyproject.toml``'s package-data patterns) plus one
``render("<template>", values)`` call.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from importlib import resources

TEMPLATE_PACKAGE = "fjr_symbolic.codegen"
TEMPLATE_DIR = "c_templates"
"""The templates live in ``fjr_symbolic/codegen/c_templates/`` (package data)."""

PLACEHOLDER = re.compile(r"@([A-Z][A-Z0-9_]*)@")
"""``@NAME@``."""

TEMPLATE_NAME = re.compile(r"[^/]+\.in(\.[A-Za-z0-9]+)?")
"""A template file name: ``<output>.in`` or ``<stem>.in.<ext>`` (the package-data patterns)."""


def template_names(package: str = TEMPLATE_PACKAGE) -> list[str]:
    """The template files shipped in ``<package>/c_templates/``, sorted."""
    root = resources.files(package) / TEMPLATE_DIR
    return sorted(p.name for p in root.iterdir() if p.is_file() and TEMPLATE_NAME.fullmatch(p.name))


def template_text(name: str, package: str = TEMPLATE_PACKAGE) -> str:
    """The text of the template ``name``: a file in ``<package>/c_templates/``, or ``<group>/<file>`` in
    one of its subdirectories (``cmake/`` here; ``pil/`` of :mod:`fjr_symbolic.target`)."""
    path = resources.files(package).joinpath(TEMPLATE_DIR, *name.split("/"))
    if not path.is_file():
        raise FileNotFoundError(f"no template {name!r} in {package}/{TEMPLATE_DIR} "
                                f"(have: {', '.join(template_names(package))})")
    return path.read_text(encoding="utf-8")


def placeholders(text: str) -> set[str]:
    """The placeholder names in a template text."""
    return set(PLACEHOLDER.findall(text))


def fill(text: str, values: Mapping[str, str], name: str = "<text>") -> str:
    """``text`` with every ``@NAME@`` replaced by ``values[NAME]`` (one pass).

    Raises
    ------
    RuntimeError
        If a placeholder has no value or a used value is not a string (a programming error,
        never the user's input).
    """
    wanted = placeholders(text)
    missing = wanted - set(values)
    if missing:
        raise RuntimeError(f"template {name}: placeholders without a value {sorted(missing)}")
    bad = [k for k in wanted if not isinstance(values[k], str)]
    if bad:
        raise RuntimeError(f"template {name}: values must be text, not {sorted(bad)}")
    return PLACEHOLDER.sub(lambda m: values[m.group(1)], text)


def render(name: str, values: Mapping[str, str]) -> str:
    """The template ``name`` from ``c_templates/`` filled with ``values`` (see :func:`fill`)."""
    return fill(template_text(name), values, name)
