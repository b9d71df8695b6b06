"""Perception cells: canonical rendering and a validated fast decoding path.

A real server (and our fake one) writes every cell in one fixed shape::

    <cell x="-6" y="-8">\\n<empty/>\\n</cell>\\n

with the children in the order agent, cow, obstacle, corral. Parsing 289 of those with
a full XML tree costs ~200 us a message; the fast path below instead splits the cell
region on ``</cell>\\n`` and looks every piece up in a table of all canonical cell
byte strings. That is sound, not a heuristic: a region is accepted only if *every*
piece is exactly the canonical serialisation of a cell (cow cells, which carry an id,
are checked with a strict full-match regex), so an accepted region is a well-formed
sequence of well-formed elements, and decodes to precisely what the tree parser would
return (tests compare both on every recorded frame and on generated ones). Anything
else, such as another whitespace layout, ``Type=`` or a comment, goes to the tree
parser.
"""

from __future__ import annotations

import re
from functools import lru_cache
from itertools import repeat

import numpy as np
import numpy.typing as npt

from herdteam.protocol.messages import Content

#: Relative coordinates covered by the lookup table: the 17-wide view of the 2008 scenario
#: (-8..8); wider views decode through the tree parser. A bigger table decodes slower.
FAST_RADIUS = 8

# (flag, text) in the order a real server writes a cell's children; plain ints, since
# IntFlag arithmetic costs microseconds per operation on this hot path.
_ORDERED_CHILDREN: tuple[tuple[int, bytes], ...] = (
    (int(Content.ALLY), b'<agent type="ally"/>\n'),
    (int(Content.ENEMY), b'<agent type="enemy"/>\n'),
    (int(Content.COW), b""),  # rendered with its id
    (int(Content.OBSTACLE), b"<obstacle/>\n"),
    (int(Content.CORRAL_ALLY), b'<corral type="ally"/>\n'),
    (int(Content.CORRAL_ENEMY), b'<corral type="enemy"/>\n'),
    (int(Content.EMPTY), b"<empty/>\n"),
)
_COW_FLAG = int(Content.COW)
_UNKNOWN_FLAG = int(Content.UNKNOWN)


def render_children(flags: int, cow_id: str | None = None) -> bytes:
    """Canonical children of a cell with ``flags`` (a :class:`Content` bit set)."""
    flags = int(flags)
    if flags & _UNKNOWN_FLAG:
        return b"<unknown/>\n"
    out = []
    for flag, text in _ORDERED_CHILDREN:
        if flags & flag:
            if flag == _COW_FLAG:
                out.append(b'<cow ID="' + _escape_attr(cow_id or "").encode() + b'"/>\n')
            else:
                out.append(text)
    return b"".join(out)


def _escape_attr(value: str) -> str:
    value = value.replace("&", "&amp;").replace("<", "&lt;").replace('"', "&quot;")
    value = value.replace(">", "&gt;")
    # a parser normalises raw tabs and newlines in attributes to spaces: keep them exact
    return value.replace("\t", "&#9;").replace("\n", "&#10;").replace("\r", "&#13;")


# Flag combinations a cow-free cell can have on the wire (the table's rows).
_PLAIN_FLAGS: tuple[int, ...] = tuple(
    sorted(
        {
            int(Content.EMPTY),
            int(Content.OBSTACLE),
            int(Content.UNKNOWN),
            int(Content.NONE),
            *(
                int(agent | corral)
                for agent in (Content.NONE, Content.ALLY, Content.ENEMY)
                for corral in (Content.NONE, Content.CORRAL_ALLY, Content.CORRAL_ENEMY)
                if agent | corral
            ),
        }
    )
)


def _pack(rx: int, ry: int, flags: int) -> int:
    return ((rx + 128) << 16) | ((ry + 128) << 8) | flags


@lru_cache(maxsize=1)
def _piece_table() -> dict[bytes, int]:
    """Canonical cow-free cell text (without ``</cell>\\n``) -> packed (rx, ry, flags)."""
    table: dict[bytes, int] = {}
    for rx in range(-FAST_RADIUS, FAST_RADIUS + 1):
        for ry in range(-FAST_RADIUS, FAST_RADIUS + 1):
            head = b'<cell x="%d" y="%d">\n' % (rx, ry)
            for flags in _PLAIN_FLAGS:
                table[head + render_children(flags)] = _pack(rx, ry, flags)
    return table


@lru_cache(maxsize=1)
def _render_table() -> dict[int, bytes]:
    """Packed (rx, ry, flags) -> full canonical cell text, the inverse of the piece table."""
    return {packed: piece + b"</cell>\n" for piece, packed in _piece_table().items()}


def render_cells(
    rxs: npt.NDArray[np.integer],
    rys: npt.NDArray[np.integer],
    flags: npt.NDArray[np.uint8],
    cow_ids: dict[int, str],
) -> bytes:
    """Canonical text of many cells at once (``cow_ids``: cell index -> cow id)."""
    packed = ((rxs.astype(np.int32) + 128) << 16) | ((rys.astype(np.int32) + 128) << 8)
    packed |= flags.astype(np.int32)
    near = (np.abs(rxs) <= FAST_RADIUS) & (np.abs(rys) <= FAST_RADIUS)
    packed[~near] = -1
    table = _render_table()
    parts = list(map(table.get, packed.tolist(), repeat(None)))
    # Not in the table: cow cells (their text holds the id) and cells beyond its radius.
    special = ~near | (((flags & _COW_FLAG) != 0) & ((flags & _UNKNOWN_FLAG) == 0))
    missing = np.flatnonzero(special).tolist()
    if missing:
        rx, ry, fl = rxs.tolist(), rys.tolist(), flags.tolist()
        for i in missing:
            head = b'<cell x="%d" y="%d">\n' % (rx[i], ry[i])
            parts[i] = head + _children_cached(fl[i], cow_ids.get(i)) + b"</cell>\n"
    return b"".join(parts)  # type: ignore[arg-type]


@lru_cache(maxsize=65536)
def _children_cached(flags: int, cow_id: str | None) -> bytes:
    return render_children(flags, cow_id)


_COW_PIECE = re.compile(
    rb'<cell x="(-?\d{1,4})" y="(-?\d{1,4})">\n'
    rb'(?:<agent type="(ally|enemy)"/>\n)?'
    rb'<cow ID="([A-Za-z0-9_.:-]{0,64})"/>\n'
    rb"(?:<corral type=\"(ally|enemy)\"/>\n)?"
)
_AGENT_FLAG = {b"ally": int(Content.ALLY), b"enemy": int(Content.ENEMY)}
_CORRAL_FLAG = {b"ally": int(Content.CORRAL_ALLY), b"enemy": int(Content.CORRAL_ENEMY)}

#: relative xs, relative ys, content flags, (cell index, cow id) pairs
CellArrays = tuple[
    npt.NDArray[np.integer], npt.NDArray[np.integer], npt.NDArray[np.uint8], list[tuple[int, str]]
]


def fast_cells(region: bytes) -> CellArrays | None:
    """Decode a canonical cell region, or None if it is not canonical.

    ``region`` runs from the first ``<cell`` to just after the last ``</cell>\\n``.
    Returns relative xs, ys, content flags, and (cell index, cow id) pairs.
    """
    pieces = region.split(b"</cell>\n")
    if pieces[-1]:
        return None
    pieces.pop()
    table = _piece_table()
    # C-speed lookups; -1 marks a piece that is not a cow-free canonical cell.
    arr = np.fromiter(map(table.get, pieces, repeat(-1)), dtype=np.int32, count=len(pieces))
    cows: list[tuple[int, str]] = []
    for i in np.flatnonzero(arr < 0).tolist():
        m = _COW_PIECE.fullmatch(pieces[i])
        if m is None:
            return None
        rx, ry = int(m.group(1)), int(m.group(2))
        if not (-128 <= rx < 128 and -128 <= ry < 128):
            return None
        flags = int(Content.COW)
        if m.group(3):
            flags |= _AGENT_FLAG[m.group(3)]
        if m.group(5):
            flags |= _CORRAL_FLAG[m.group(5)]
        arr[i] = _pack(rx, ry, flags)
        cows.append((i, m.group(4).decode("ascii")))
    coords = np.sort(arr >> 8)
    if len(coords) > 1 and bool((coords[1:] == coords[:-1]).any()):
        return None  # a repeated cell: the tree parser applies first-occurrence-wins
    xs = ((arr >> 16) - 128).astype(np.int16)
    ys = (((arr >> 8) & 0xFF) - 128).astype(np.int16)
    flags_arr = (arr & 0xFF).astype(np.uint8)
    return xs, ys, flags_arr, cows
