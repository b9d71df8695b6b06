"""What a learning team perceives in one step, as arrays with the game first.

The learning team's decision code (:mod:`herdteam.learning.core`) reads one
:class:`TeamObservation` per step for G games at once: the batched experiment runner
makes it straight from the simulator's arrays (``herdteam.experiments.batchplay``), live
play makes it from the step's :class:`~herdteam.protocol.messages.Perception` objects
(:func:`from_perceptions`, G = 1). Cows are integer *keys*: in live play assigned once,
in first-sighting order, by :class:`CowKeys`; in the batch runner the world's cow indices.

Shapes: G games, N agents of the team, C cow keys (a capacity: keys not seen are simply
never marked), E enemy agents, L the line of sight (the window's side).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from herdteam.protocol.messages import Content, Perception

IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]

_UNKNOWN = np.uint8(Content.UNKNOWN)
_OBSTACLE = np.uint8(Content.OBSTACLE)
_ENEMY = np.uint8(Content.ENEMY)
_THEIR_CORRAL = np.uint8(Content.CORRAL_ENEMY)


@dataclass(frozen=True, slots=True, eq=False)
class TeamObservation:
    """One step of the team's perceptions, for G games (see the module text).

    ``present[g, n]``: agent n of game g has a perception this step (an agent whose
    connection is down has none: it neither acts nor learns). ``cow_xy[g, c]`` is the
    cell of cow key c where some agent of game g sees it this step (anything elsewhere).
    ``seen`` and ``obstacles`` are each agent's window (origin: its cell minus L // 2):
    the cells it perceived (in the grid, not distorted) and those holding an obstacle.
    ``enemy_xy[g, e]`` with ``enemy_seen[g, e]``: the enemy agents some agent sees.
    """

    step: int
    pos: IntArray  # (G, N, 2)
    present: BoolArray  # (G, N)
    cow_xy: IntArray  # (G, C, 2)
    cow_seen: BoolArray  # (G, N, C)
    seen: BoolArray  # (G, N, L, L)
    obstacles: BoolArray  # (G, N, L, L)
    enemy_xy: IntArray  # (G, E, 2)
    enemy_seen: BoolArray  # (G, E)
    score: IntArray  # (G,)
    enemy_corral: BoolArray | None = None  # (G, N, L, L): cells of the opponent's corral

    @property
    def games(self) -> int:
        return int(self.pos.shape[0])

    @property
    def agents(self) -> int:
        return int(self.pos.shape[1])

    @property
    def cows(self) -> int:
        return int(self.cow_xy.shape[1])

    @property
    def sight(self) -> int:
        return int(self.seen.shape[2])

    def team_cows(self) -> BoolArray:
        """(G, C): cows some agent of the game sees this step."""
        return np.asarray(self.cow_seen.any(axis=1), dtype=np.bool_)


class CowKeys:
    """Integer keys for cow ids, assigned once, in first-sighting order (live play)."""

    def __init__(self) -> None:
        self.index: dict[str, int] = {}
        self.ids: list[str] = []  # key -> cow id

    def __len__(self) -> int:
        return len(self.index)

    def key(self, cow_id: str) -> int:
        k = self.index.get(cow_id)
        if k is None:
            k = self.index[cow_id] = len(self.index)
            self.ids.append(cow_id)
        return k


def _capacity(n: int) -> int:
    """Cow-key capacity for n keys: a power of two (arrays grow rarely)."""
    c = 64
    while c < n:
        c *= 2
    return c


def from_perceptions(
    perceptions: Mapping[str, Perception],
    agents: Sequence[str],
    keys: CowKeys,
    sight: int,
) -> TeamObservation:
    """The observation (G = 1) of one step's perceptions of the team ``agents``.

    Cow keys come from ``keys`` (new ids get new keys, in the order of ``agents`` and of
    each perception's cows); an enemy agent seen by several agents counts once.
    """
    n = len(agents)
    pos = np.zeros((1, n, 2), dtype=np.int64)
    present = np.zeros((1, n), dtype=np.bool_)
    windows = np.zeros((3, 1, n, sight, sight), dtype=np.bool_)  # seen, obstacle, theirs
    r = sight // 2
    step, score = 0, 0
    got = [(i, perceptions.get(name)) for i, name in enumerate(agents)]
    here = [(i, p) for i, p in got if p is not None]
    cow_rows: list[int] = []
    cow_keys: list[int] = []
    cow_x: list[int] = []
    cow_y: list[int] = []
    key = keys.key
    for i, p in here:
        present[0, i] = True
        pos[0, i] = (p.posx, p.posy)
        step, score = max(step, p.step), max(score, p.score)
        for cow_id, x, y in p.cows:
            cow_rows.append(i)
            cow_keys.append(key(cow_id))
            cow_x.append(x)
            cow_y.append(y)
    enemies = np.zeros((0, 2), dtype=np.int64)
    if here:
        # every perceived cell of the step in one set of arrays
        lens = [len(p.xs) for _, p in here]
        who = np.repeat(np.array([i for i, _ in here]), lens)
        ox = np.repeat(np.array([p.posx - r for _, p in here]), lens)
        oy = np.repeat(np.array([p.posy - r for _, p in here]), lens)
        xs = np.concatenate([p.xs for _, p in here]).astype(np.int64)
        ys = np.concatenate([p.ys for _, p in here]).astype(np.int64)
        cs = np.concatenate([p.contents for _, p in here])
        wx, wy = xs - ox, ys - oy
        known = (wx >= 0) & (wx < sight) & (wy >= 0) & (wy < sight) & ((cs & _UNKNOWN) == 0)
        for plane, flag in ((0, None), (1, _OBSTACLE), (2, _THEIR_CORRAL)):
            m = known if flag is None else known & ((cs & flag) != 0)
            windows[plane, 0, who[m], wx[m], wy[m]] = True
        em = known & ((cs & _ENEMY) != 0)
        if em.any():
            enemies = np.unique(np.stack([xs[em], ys[em]], axis=1), axis=0)
    c = _capacity(len(keys))
    cow_xy = np.zeros((1, c, 2), dtype=np.int64)
    cow_seen = np.zeros((1, n, c), dtype=np.bool_)
    if cow_keys:
        k = np.array(cow_keys, dtype=np.int64)
        cow_xy[0, k, 0] = cow_x
        cow_xy[0, k, 1] = cow_y
        cow_seen[0, cow_rows, k] = True
    e = enemies.reshape(1, -1, 2)
    return TeamObservation(
        step=step,
        pos=pos,
        present=present,
        cow_xy=cow_xy,
        cow_seen=cow_seen,
        seen=windows[0],
        obstacles=windows[1],
        enemy_xy=e,
        enemy_seen=np.ones(e.shape[:2], dtype=np.bool_),
        score=np.array([score], dtype=np.int64),
        enemy_corral=windows[2],
    )
