"""mkdocs hook: keep ``--strict`` meaningful for the API reference.

The docstrings are rendered as Markdown, and some formulas in them read as Markdown reference
links, e.g. ``[1 + 0.5(1.2 − h_fP/m)][1 − 0.02(20° − α_Pn)]``. mkdocs-autorefs then warns that the
"reference" is unknown, and ``--strict`` fails. This hook turns exactly those warnings — an
unresolved target that is not a dotted Python name — into info messages. A genuine broken
cross-reference to a Python object (``gearjax.solve.simulate``) still fails the build.
"""

from __future__ import annotations

import logging
import re

_TARGET = re.compile(r"Could not find cross-reference target '(.*)'$", re.S)
_PYTHON_PATH = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$")


class _FormulaNotReference(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        m = _TARGET.search(record.getMessage())
        if m and not _PYTHON_PATH.match(m.group(1).strip()):
            record.levelno, record.levelname = logging.INFO, "INFO"
        return True


def on_startup(**kwargs) -> None:
    for name in ("mkdocs.plugins.mkdocs_autorefs._internal.plugin", "mkdocs.plugins.mkdocs_autorefs.plugin"):
        logging.getLogger(name).addFilter(_FormulaNotReference())


_ROLE = re.compile(r":(?:func|class|mod|meth|data|attr|obj|exc):(<code>)~?")


def on_page_content(html: str, **kwargs) -> str:
    """Drop the reST role prefixes (``:func:``, ``:class:`~...```) that the docstrings use for
    cross-references: rendered as Markdown they would show as ":func:" before the code span."""
    return _ROLE.sub(r"\1", html)
