"""The world's rules as pure functions over a padded, bit-coded board: one place for both
the simulator core (which samples them) and the fidelity check (which compares them with a
real server's world traces, ``fake_massim.fidelity``).

Two rule profiles (:class:`RulesProfile`):

``MASSIM2011`` (the default) is what the real server does, read off its world traces and
its source (``massim.competition2008.GridSimulation`` and ``GridSimulationCowAgent``):

- a cow's move direction comes from the exact weighted vector (``SectorRule.SERVER``);
- a cow whose wanted cell is taken (agent, cow, obstacle, off-grid) draws uniformly among
  its free neighbours and "skip"; the server misspells the three westward names
  ("weast", "southweast", "northweast"), so drawing one of them leaves the cow where it is;
- the cows due in the step move one by one in a random order, each into its cell if that
  is still free; every due cow then clears the board's cow mark of the cell it left and
  marks the cell it stands on (also when it stayed). The board keeps one cow mark per
  cell, so a cow whose twin left their shared cell is *hidden*: not perceived, not an
  obstacle to agents or cows, until its own turn marks its cell again;
- a cow's phase is drawn as the server does (``Math.random() > 0.66`` -> 0, ``< 0.33`` ->
  1, else 2) and the cow moves in server step k when ``k % period == phase``; the server's
  step k is the one that leads from perception k-1 to perception k.

``PROTOCOL2008`` is the 2008 documents read literally: the vector's components cut to two
decimals (``SectorRule.DOCUMENTS``), a blocked cow's draw over all free neighbours and
staying, uniform phases, a cow due in world step s when ``s % period == phase``. The board
mechanics (one mark per cell) are the same; the documents do not speak of shared cells.

Agents are the same under both: an action fails (becomes a skip) with probability
``p_fail``; a move needs its cell inside the grid and free (no agent, no cow mark, no
obstacle) at the start of the step, and among several agents aiming at one cell a random
one gets it.

Directions are indices into ``ALL_DIRECTIONS`` (0 = skip, 1..8 = east counter-clockwise).

The functions work on one board or on a batch of games (``fake_massim.batch``): the games'
padded boards stacked along x form one tall board, and a flat index names a cell of one
game (the game's offset plus the cell's index in its board), so claims and conflicts of all
games are one set of array operations. The random draws stay per game: given one
generator per game and the game of each row (rows grouped by game in ascending order),
each game draws its rows from its own generator in one call, in the order a lone game
draws them, so a game's draws do not depend on the other games of its batch.
"""

from __future__ import annotations

from collections.abc import Sequence
from enum import Enum

import numpy as np
import numpy.typing as npt

from fake_massim import board as B
from herdteam.cowmodel import DIRECTION_OFFSETS, WESTWARD, SectorRule, blocked_draw_probabilities
from herdteam.protocol.messages import ALL_DIRECTIONS

IntArray = npt.NDArray[np.intp]
FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

N_MOVES = len(ALL_DIRECTIONS)  # skip + the eight directions
#: One generator, or one per game of a batch (then with the game of each row).
Generators = np.random.Generator | Sequence[np.random.Generator]


class RulesProfile(Enum):
    MASSIM2011 = "massim2011"
    PROTOCOL2008 = "protocol2008"

    @property
    def sector_rule(self) -> SectorRule:
        if self is RulesProfile.MASSIM2011:
            return SectorRule.SERVER
        return SectorRule.DOCUMENTS


def flat_steps(board_height: int) -> IntArray:
    """Flat-index offset of each direction on a padded board of ``board_height`` rows."""
    return (DIRECTION_OFFSETS[:, 0] * board_height + DIRECTION_OFFSETS[:, 1]).astype(np.intp)


# --- per-game draws -----------------------------------------------------------------------


def _one_stream(rng: Generators, games: IntArray | None) -> np.random.Generator | None:
    """The generator when every row draws from one, else None (check the batch's rows)."""
    if isinstance(rng, np.random.Generator):
        return rng
    if games is None:
        raise ValueError("one generator per game needs the game of each row")
    if len(rng) > 1 and len(games) > 1 and bool((games[1:] < games[:-1]).any()):
        raise ValueError("rows must be grouped by game in ascending order")
    return None


def uniforms(rng: Generators, games: IntArray | None, rows: IntArray) -> FloatArray:
    """One uniform in [0, 1) for each of ``rows``: from ``rng``, or, with one generator
    per game, from the generator of each row's game ``games[rows]``, one call per game."""
    one = _one_stream(rng, games)
    if one is not None:
        return one.random(len(rows))
    assert games is not None and not isinstance(rng, np.random.Generator)
    if len(rng) == 1:
        return rng[0].random(len(rows))
    counts = np.bincount(games[rows], minlength=len(rng)).tolist()
    parts = [rng[g].random(c) for g, c in enumerate(counts) if c]
    return np.concatenate(parts) if parts else np.zeros(0)


def draw_ranks(rng: Generators, games: IntArray | None, n: int) -> IntArray:
    """A random processing order of ``n`` rows: each row's rank among the rows of its
    game (a permutation per game: the one generator's, or each game's own)."""
    one = _one_stream(rng, games)
    if one is not None:
        return one.permutation(n).astype(np.intp)
    assert games is not None and not isinstance(rng, np.random.Generator)
    if len(rng) == 1:
        return rng[0].permutation(n).astype(np.intp)
    counts = np.bincount(games, minlength=len(rng)).tolist()
    parts = [rng[g].permutation(c) for g, c in enumerate(counts) if c]
    return np.concatenate(parts).astype(np.intp) if parts else np.zeros(0, dtype=np.intp)


def draw_failures(
    rngs: Sequence[np.random.Generator], p_fail: FloatArray, draws: FloatArray
) -> BoolArray:
    """(G, N): which actions fail this step, each game drawing its row of ``draws`` (a
    (G, N) buffer, overwritten) from its own stream."""
    for rng, row in zip(rngs, draws, strict=True):
        rng.random(out=row)
    out: BoolArray = draws < p_fail[:, None]
    return out


# --- cow phases ---------------------------------------------------------------------------


def draw_cow_phases(
    rng: np.random.Generator, n: int, period: int, profile: RulesProfile
) -> IntArray:
    """Each cow's phase in ``0..period-1``."""
    if profile is RulesProfile.MASSIM2011 and period == 3:
        r = rng.random(n)
        return np.where(r > 0.66, 0, np.where(r < 0.33, 1, 2)).astype(np.intp)
    return rng.integers(0, period, size=n).astype(np.intp)


def phase_of_world_step(step: int, period: int, profile: RulesProfile) -> int:
    """The phase whose cows move in world step ``step`` (perception ``step`` -> ``step+1``)."""
    server_step = step + 1 if profile is RulesProfile.MASSIM2011 else step
    return server_step % period


# --- cow claims -----------------------------------------------------------------------------


def _wanted_blocked(
    flat_board: npt.NDArray[np.uint8], base: IntArray, wanted: IntArray, steps: IntArray
) -> npt.NDArray[np.bool_]:
    """Which cows want to move (``wanted`` != 0) onto a blocking cell: they draw instead."""
    target_free = (flat_board[base + steps[wanted]] & B.BLOCKING) == 0
    return (wanted != 0) & ~target_free


def cow_claims(
    flat_board: npt.NDArray[np.uint8],
    base: IntArray,
    wanted: IntArray,
    steps: IntArray,
    profile: RulesProfile,
) -> FloatArray:
    """Probability (n, 9) of the cell each cow claims: its wanted move, or the blocked draw.

    ``base`` is each cow's flat index on the padded board, ``wanted`` its preferred direction
    from the weighted vector (0 = stay). Column 0 is "stays put"; a claim only says where
    the cow tries to go, the move phase (:func:`first_claims`) decides who gets a cell.
    """
    n = len(wanted)
    probs = np.zeros((n, N_MOVES))
    plain = ~_wanted_blocked(flat_board, base, wanted, steps)
    probs[plain.nonzero()[0], wanted[plain]] = 1.0
    blocked = (~plain).nonzero()[0]
    if len(blocked):
        probs[blocked] = blocked_draw(flat_board, base[blocked], steps, profile)
    return probs


def blocked_draw(
    flat_board: npt.NDArray[np.uint8], base: IntArray, steps: IntArray, profile: RulesProfile
) -> FloatArray:
    """(n, 9) outcome probabilities of blocked cows' draws over free neighbours + skip
    (:func:`herdteam.cowmodel.blocked_draw_probabilities`; massim2011: the west bug)."""
    free = (flat_board[base[:, None] + steps[None, 1:]] & B.BLOCKING) == 0
    return blocked_draw_probabilities(free, profile is RulesProfile.MASSIM2011)


def sample_claims(probs: FloatArray, rng: Generators, games: IntArray | None = None) -> IntArray:
    """One direction per row of ``probs``; rows with a single certain outcome draw nothing.

    ``rng``: one generator, or one per game with ``games`` the game of each row
    (:func:`uniforms`)."""
    out = probs.argmax(axis=1).astype(np.intp)
    uncertain = (probs.max(axis=1) < 1.0).nonzero()[0]
    if len(uncertain):
        cum = probs[uncertain].cumsum(axis=1)
        u = uniforms(rng, games, uncertain) * cum[:, -1]
        out[uncertain] = (cum > u[:, None]).argmax(axis=1)
    return out


def sample_cow_moves(
    flat_board: npt.NDArray[np.uint8],
    base: IntArray,
    wanted: IntArray,
    steps: IntArray,
    profile: RulesProfile,
    rng: Generators,
    games: IntArray | None = None,
) -> IntArray:
    """``sample_claims(cow_claims(...), rng, games)`` without the (n, 9) table of the cows
    whose claim is certain (their wanted move): only the blocked cows' rows are built and
    drawn from, in the same order, so the draws and the result are the same."""
    blocked = _wanted_blocked(flat_board, base, wanted, steps).nonzero()[0]
    out = wanted.astype(np.intp, copy=True)
    if len(blocked):
        probs = blocked_draw(flat_board, base[blocked], steps, profile)
        out[blocked] = sample_claims(probs, rng, None if games is None else games[blocked])
    return out


def first_claims(keys: IntArray, rank: IntArray) -> IntArray:
    """Indices into ``keys`` of the claimant with the lowest ``rank`` for each distinct key.

    In a batch the keys are flat indices (a cell of one game) and the ranks per game."""
    if len(keys) <= 1:
        return np.arange(len(keys))
    order = np.lexsort((rank, keys))
    k = keys[order]
    first = np.ones(len(k), dtype=bool)
    first[1:] = k[1:] != k[:-1]
    return order[first]


# --- agents ---------------------------------------------------------------------------------


def agent_targets(
    flat_board: npt.NDArray[np.uint8],
    base: IntArray,
    actions: IntArray,
    failed: BoolArray,
    steps: IntArray,
) -> IntArray:
    """Flat target cell per agent, or -1 where it stays (skip, failed, or cell not free)."""
    target = base + steps[actions]
    free = (flat_board[target] & B.BLOCKING) == 0
    return np.where((actions != 0) & ~failed & free, target, -1)


def agent_winners(keys: IntArray, rng: Generators, games: IntArray | None = None) -> IntArray:
    """Indices into ``keys`` (the claimed flat cells of the agents that may move, in agent
    order) of the agents that get their cells: all of them, but where a cell is contested
    a random claimant. A game with a contested cell draws one permutation of all its
    claimants (its rank order); a game without draws nothing."""
    if len(keys) < 2 or len(set(keys.tolist())) == len(keys):
        return np.arange(len(keys))
    one = _one_stream(rng, games)
    if one is not None:
        return first_claims(keys, one.permutation(len(keys)).astype(np.intp))
    assert games is not None and not isinstance(rng, np.random.Generator)
    order = np.argsort(keys, kind="stable")
    dup = keys[order][1:] == keys[order][:-1]
    contested = np.zeros(len(rng), dtype=np.bool_)
    contested[games[order][1:][dup]] = True
    sel = contested[games]
    rank = np.zeros(len(keys), dtype=np.intp)
    rank[sel] = draw_ranks(rng, games[sel], int(sel.sum()))
    return first_claims(keys, rank)


__all__ = [
    "N_MOVES",
    "WESTWARD",
    "Generators",
    "RulesProfile",
    "agent_targets",
    "agent_winners",
    "blocked_draw",
    "cow_claims",
    "draw_cow_phases",
    "draw_failures",
    "draw_ranks",
    "first_claims",
    "flat_steps",
    "phase_of_world_step",
    "sample_claims",
    "sample_cow_moves",
    "uniforms",
]
