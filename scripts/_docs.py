"""Replace the generated blocks of a Markdown document (the scripts that regenerate docs/)."""

from __future__ import annotations

import re


def replace_block(text: str, name: str, body: str, doc: str = "the document") -> str:
    """The text with the part between ``<!-- BEGIN name -->`` and ``<!-- END name -->`` replaced."""
    pattern = re.compile(rf"(<!-- BEGIN {name} -->\n).*?(<!-- END {name} -->)", re.S)
    if not pattern.search(text):
        raise SystemExit(f"{doc} has no '{name}' block markers")
    return pattern.sub(lambda m: m.group(1) + body.rstrip() + "\n" + m.group(2), text)
