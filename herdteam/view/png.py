"""Still frames as PNG, drawn with numpy and written with zlib (no browser, no matplotlib).

The same colours and cell geometry as the page (``palette``), so a frame in a report
looks like the page at that step. A caption strip above the board gives the step and the
two scores in the teams' colours, in a built-in 3x5 pixel font.
"""

from __future__ import annotations

import struct
import zlib

import numpy as np
import numpy.typing as npt

from herdteam.view import palette
from herdteam.view.game import ABSENT, UNKNOWN_SCORE, Game

Image = npt.NDArray[np.uint8]

# 3x5 glyphs, rows top to bottom, bits left to right
_FONT: dict[str, tuple[int, ...]] = {
    "0": (7, 5, 5, 5, 7), "1": (2, 6, 2, 2, 7), "2": (7, 1, 7, 4, 7), "3": (7, 1, 7, 1, 7),
    "4": (5, 5, 7, 1, 1), "5": (7, 4, 7, 1, 7), "6": (7, 4, 7, 5, 7), "7": (7, 1, 1, 2, 2),
    "8": (7, 5, 7, 5, 7), "9": (7, 5, 7, 1, 7), ":": (0, 2, 0, 2, 0), "?": (6, 1, 2, 0, 2),
    "-": (0, 0, 7, 0, 0), " ": (0, 0, 0, 0, 0), "S": (7, 4, 7, 1, 7), "T": (7, 2, 2, 2, 2),
    "E": (7, 4, 6, 4, 7), "P": (7, 5, 7, 4, 4), "H": (5, 5, 7, 5, 5), "G": (7, 4, 5, 5, 7),
    "F": (7, 4, 6, 4, 4), "A": (2, 5, 7, 5, 5), "B": (6, 5, 6, 5, 6), "C": (3, 4, 4, 4, 3),
    "D": (6, 5, 5, 5, 6), "I": (7, 2, 2, 2, 7), "J": (1, 1, 1, 5, 2), "K": (5, 5, 6, 5, 5),
    "L": (4, 4, 4, 4, 7), "M": (5, 7, 7, 5, 5), "N": (6, 5, 5, 5, 5), "O": (2, 5, 5, 5, 2),
    "Q": (2, 5, 5, 6, 3), "R": (6, 5, 6, 5, 5), "U": (5, 5, 5, 5, 7), "V": (5, 5, 5, 5, 2),
    "W": (5, 5, 7, 7, 5), "X": (5, 5, 2, 5, 5), "Y": (5, 5, 2, 2, 2), "Z": (7, 1, 2, 4, 7),
    "/": (1, 1, 2, 4, 4),
}  # fmt: skip
CAPTION_SCALE = 2
CAPTION_HEIGHT = 5 * CAPTION_SCALE + 8
TEXT: palette.RGB = (40, 40, 40)


def _text(img: Image, x: int, y: int, text: str, colour: palette.RGB, scale: int) -> int:
    """Draw ``text`` with its top-left at (x, y), clipped; returns the x after it."""
    h, w = img.shape[:2]
    for ch in text.upper():
        rows = _FONT.get(ch, _FONT["?"])
        for r, bits in enumerate(rows):
            for c in range(3):
                if bits & (4 >> c):
                    y0, x0 = y + r * scale, x + c * scale
                    y1, x1 = min(h, y0 + scale), min(w, x0 + scale)
                    if y1 > max(0, y0) and x1 > max(0, x0):
                        img[max(0, y0) : y1, max(0, x0) : x1] = colour
        x += 4 * scale
    return x


def _ring(img: Image, x: int, y: int, cell: int, width: int, colour: palette.RGB) -> None:
    px, py = x * cell, y * cell
    img[py : py + width, px : px + cell] = colour
    img[py + cell - width : py + cell, px : px + cell] = colour
    img[py : py + cell, px : px + width] = colour
    img[py : py + cell, px + cell - width : px + cell] = colour


def _disc(cell: int) -> npt.NDArray[np.bool_]:
    centre = np.arange(cell) + 0.5 - cell / 2
    return (centre[:, None] ** 2 + centre[None, :] ** 2) <= (0.45 * cell) ** 2


def _dashed_line(
    img: Image, a: tuple[float, float], b: tuple[float, float], colour: palette.RGB
) -> None:
    n = int(max(abs(b[0] - a[0]), abs(b[1] - a[1])))
    if n == 0:
        return
    i = np.arange(n + 1)
    xs = np.round(a[0] + (b[0] - a[0]) * i / n).astype(int)
    ys = np.round(a[1] + (b[1] - a[1]) * i / n).astype(int)
    on = (i // 3) % 2 == 0
    ok = on & (xs >= 0) & (ys >= 0) & (xs < img.shape[1]) & (ys < img.shape[0])
    img[ys[ok], xs[ok]] = colour


def render_board(game: Game, t: int, cell: int | None = None) -> Image:
    """The board at frame ``t`` as an (height, width, 3) RGB array, as the page draws it."""
    cs = cell or palette.cell_size(game.width, game.height)
    w, h = game.width, game.height
    cells = np.empty((h, w, 3), dtype=np.uint8)
    cells[:] = palette.PASTURE
    for team, r in enumerate(game.corrals):
        if r is not None:
            cells[r.y0 : r.y1 + 1, r.x0 : r.x1 + 1] = palette.CORRAL[team]
    for x, y in game.obstacles:
        cells[y, x] = palette.OBSTACLE
    if game.first_seen is not None:
        cells[(game.first_seen < 0) | (game.first_seen > t)] = palette.UNSEEN
    img = np.repeat(np.repeat(cells, cs, axis=0), cs, axis=1)
    inset = palette.cow_inset(cs)
    cows = game.cow_pos[t]
    for x, y in cows[cows[:, 0] != ABSENT].tolist():
        img[y * cs + inset : (y + 1) * cs - inset, x * cs + inset : (x + 1) * cs - inset] = (
            palette.COW
        )
    agents = game.agent_pos[t]
    notes = game.notes_at(t)
    thick = max(1, cs // 5)
    for slot, note in sorted(notes.items()):
        colour = palette.behaviour_colour(
            game.behaviours[note.behaviour] if note.behaviour >= 0 else ""
        )
        for c in note.herd:
            x, y = cows[c].tolist()
            if x != ABSENT:
                _ring(img, x, y, cs, 1, colour)
        if note.target is not None:
            tx, ty = note.target
            _ring(img, tx, ty, cs, thick, colour)
            ax, ay = agents[slot].tolist()
            if ax != ABSENT:
                _dashed_line(
                    img,
                    ((ax + 0.5) * cs, (ay + 0.5) * cs),
                    ((tx + 0.5) * cs, (ty + 0.5) * cs),
                    colour,
                )
    disc = _disc(cs) if cs >= 5 else np.ones((cs, cs), dtype=np.bool_)
    for slot, (x, y) in enumerate(agents.tolist()):
        if x != ABSENT:
            img[y * cs : (y + 1) * cs, x * cs : (x + 1) * cs][disc] = palette.TEAM[
                game.agents[slot].team
            ]
    if cs >= 8:
        for slot, note in notes.items():
            x, y = agents[slot].tolist()
            behaviour = game.behaviours[note.behaviour] if note.behaviour >= 0 else ""
            role = game.roles[note.role] if note.role >= 0 else ""
            label = palette.note_label(behaviour, role)
            if x != ABSENT and label:
                colour = palette.behaviour_colour(behaviour)
                _text(img, (x + 1) * cs, y * cs - 4, label, colour, 1)
    return img


def render_frame(game: Game, t: int) -> Image:
    """The board with a caption strip: ``STEP t`` and ``ours : theirs`` in team colours."""
    board = render_board(game, t)
    img = np.empty((board.shape[0] + CAPTION_HEIGHT, board.shape[1], 3), dtype=np.uint8)
    img[:CAPTION_HEIGHT] = (255, 255, 255)
    img[CAPTION_HEIGHT:] = board
    y = (CAPTION_HEIGHT - 5 * CAPTION_SCALE) // 2
    x = _text(img, 4, y, f"STEP {t}", TEXT, CAPTION_SCALE) + 4 * CAPTION_SCALE
    ours, theirs = (("?" if s == UNKNOWN_SCORE else str(s)) for s in game.scores[t].tolist())
    x = _text(img, x, y, ours, palette.TEAM[0], CAPTION_SCALE)
    x = _text(img, x, y, ":", TEXT, CAPTION_SCALE)
    _text(img, x, y, theirs, palette.TEAM[1], CAPTION_SCALE)
    return img


def encode_png(img: Image) -> bytes:
    """An 8-bit RGB PNG: every row with filter 0, one IDAT chunk."""
    h, w = img.shape[:2]
    raw = np.zeros((h, 1 + 3 * w), dtype=np.uint8)
    raw[:, 1:] = img.reshape(h, 3 * w)

    def chunk(kind: bytes, body: bytes) -> bytes:
        return (
            struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))
        )

    header = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", zlib.compress(raw.tobytes(), 9))
        + chunk(b"IEND", b"")
    )


def render_png(game: Game, t: int) -> bytes:
    return encode_png(render_frame(game, t))
