"""MkDocs hook of the API reference: Sphinx cross-reference roles shown as plain code.

The docstrings use reST roles (``:func:`name```); mkdocstrings renders the name as code but
leaves the role's text in front of it, so ``:func:`` and its kin are dropped from the HTML.
"""

from __future__ import annotations

import re

ROLE = re.compile(r":(?:py:)?(?:func|meth|class|attr|mod|data|exc|obj|const):(?=<code>)")


def on_page_content(html: str, page, config, files) -> str:
    """The page's HTML without the roles in front of code (API pages only)."""
    if not page.file.src_uri.startswith("api/"):
        return html
    return ROLE.sub("", html)
