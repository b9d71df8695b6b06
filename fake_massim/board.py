"""The layered board of the simulator: one uint8 bit-coded grid, indexed ``[x, y]``.

Every cell's code ORs the bits below. The board is padded with ``PAD`` off-grid cells on
each side so that neighbour and cow-sight look-ups never need bounds checks: an off-grid
cell carries ``OFFGRID`` (blocks moves, weighs 0 for cows, is never perceived).

Look-up tables turn a code into what each consumer needs in one fancy index:
the :class:`~herdteam.protocol.messages.Content` flags a team's agent perceives, and the
cow weights (``herdteam.cowmodel.weight_tables``).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from herdteam.protocol.messages import Content

OBSTACLE = 1
COW = 2
AGENT0 = 4  # an agent of team 0
AGENT1 = 8  # an agent of team 1
CORRAL0 = 16  # team 0's corral
CORRAL1 = 32
OFFGRID = 64
N_CODES = 128

AGENT_BITS = (AGENT0, AGENT1)
CORRAL_BITS = (CORRAL0, CORRAL1)
ANY_AGENT = AGENT0 | AGENT1
#: What makes a cell impossible to enter for an agent or a cow (corrals never block).
BLOCKING = OBSTACLE | COW | ANY_AGENT | OFFGRID

#: Off-grid margin: the cow sight radius of the 2008 weights is 4; 8 leaves room for wider.
DEFAULT_PAD = 8

ContentTable = npt.NDArray[np.uint8]


def content_table(team: int) -> ContentTable:
    """Code -> Content flags as seen by an agent of ``team`` (0 or 1).

    Mirrors the real server's encoder: agent, cow, obstacle and corral elements as they
    apply, ``<empty/>`` only when none of them does. A corral cell with nothing on it is
    therefore just CORRAL_ALLY / CORRAL_ENEMY, without EMPTY (protocol document 3.4.7
    example; the MASSIM ``GridSimulationAgentPerception`` sets ``empty = false`` for a corral).
    """
    codes = np.arange(N_CODES)
    out = np.zeros(N_CODES, dtype=np.uint8)
    own_agent, other_agent = AGENT_BITS[team], AGENT_BITS[1 - team]
    own_corral, other_corral = CORRAL_BITS[team], CORRAL_BITS[1 - team]
    pairs = (
        (own_agent, Content.ALLY),
        (other_agent, Content.ENEMY),
        (COW, Content.COW),
        (OBSTACLE, Content.OBSTACLE),
        (own_corral, Content.CORRAL_ALLY),
        (other_corral, Content.CORRAL_ENEMY),
    )
    for bit, flag in pairs:
        out[(codes & bit) != 0] |= np.uint8(flag)
    out[out == 0] = np.uint8(Content.EMPTY)
    out[(codes & OFFGRID) != 0] = 0
    return out


def empty_board(width: int, height: int, pad: int = DEFAULT_PAD) -> npt.NDArray[np.uint8]:
    board = np.full((width + 2 * pad, height + 2 * pad), OFFGRID, dtype=np.uint8)
    board[pad : pad + width, pad : pad + height] = 0
    return board


__all__ = [
    "AGENT0",
    "AGENT1",
    "AGENT_BITS",
    "ANY_AGENT",
    "BLOCKING",
    "CORRAL0",
    "CORRAL1",
    "CORRAL_BITS",
    "COW",
    "DEFAULT_PAD",
    "N_CODES",
    "OBSTACLE",
    "OFFGRID",
    "content_table",
    "empty_board",
]
