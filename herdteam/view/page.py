"""One self-contained HTML page per game: the data, the script and the style inline.

The page loads nothing (its Content-Security-Policy forbids any fetch), so it works opened
from disk and offline. The script is ``assets/page.js``; the data is :func:`game_json`.
"""

from __future__ import annotations

import html
import json
from importlib import resources

from herdteam.view.encode import game_json
from herdteam.view.game import Game
from herdteam.view.palette import palette_json


def _asset(name: str) -> str:
    return resources.files("herdteam.view").joinpath("assets", name).read_text(encoding="utf-8")


def _script_json(obj: object) -> str:
    """JSON that is safe inside a <script> element: no "<" at all, so neither "</script"
    nor "<!--" can end or bend it."""
    text = json.dumps(obj, ensure_ascii=False, separators=(",", ":"))
    return text.replace("<", "\\u003c").replace("\u2028", "\\u2028").replace("\u2029", "\\u2029")


def render_page(game: Game) -> str:
    parts = {
        "<!--HERDVIEW-TITLE-->": html.escape(game.title),
        "<!--HERDVIEW-CSS-->": _asset("page.css"),
        "<!--HERDVIEW-JS-->": _asset("page.js"),
        "<!--HERDVIEW-PALETTE-->": _script_json(palette_json()),
        "<!--HERDVIEW-DATA-->": _script_json(game_json(game)),
    }
    page = _asset("page.html")
    for marker, text in parts.items():
        page = page.replace(marker, text)
    return page
