"""Herd detection and the paper's cooperation groups for a whole team, G games at once.

The paper's detector (Fig. 3) clusters the cows an agent sees (two cows are linked when
their Chebyshev distance is at most the threshold; clusters are the linked components)
and takes the most populous cluster as the agent's herd, ties to the one whose centre is
nearest. Here the cows the whole team sees outside its corral are clustered once per game
(all games in one call: a game's cows are shifted along x so no link crosses games), and
every agent keeps the clusters' cows *it* sees: the same clusters whenever a cluster's
links lie in the agent's view, and possibly joined through a cow only an ally sees (the
team pools its perceptions anyway).

Cooperation (Section 5, Algorithm 2 line 44): allies in sight of each other (Chebyshev
distance at most the line of sight's radius) that push the same herd form a group; every
member works the union of the members' herds. "The same herd" is read as "herds of the
same cluster", which is what sharing a cow or having cows within the threshold comes to
whenever the cluster is seen whole. Groups are the connected components of that relation,
led by their lowest-numbered agent.

Shapes: K = G * N agents in game-major order (agent k is agent k % N of game k // N).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from herdteam import kernels, numerics
from herdteam.tactics.herd import cluster_labels

IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]
FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True, eq=False)
class Herds:
    """Every agent's herd this step (rows of agents K, columns of cow keys C)."""

    member: BoolArray  # (K, C): the cows of agent k's herd (its group's, in a group)
    has: BoolArray  # (K,): agent k has a herd
    label: IntArray  # (K,): its cluster (-1: none)
    leader: IntArray  # (K,): the agent index (in its game) leading its group
    size: IntArray  # (K,): members of its group (1: alone; 0: no herd)
    gcm: FloatArray  # (K, 2): the herd's centre of mass (the paper's GCM)
    radius: FloatArray  # (K,): largest cow distance from the GCM
    count: IntArray  # (K,): cows in the herd

    @property
    def group(self) -> BoolArray:
        out: BoolArray = self.size >= 2
        return out


def cluster_team_cows(cow_xy: IntArray, team: BoolArray, threshold: int, width: int) -> IntArray:
    """(G, C) cluster label of every cow the team sees (-1 elsewhere); labels are unique
    over all games (a label is the flat index of the cluster's first cow)."""
    fg, fc = np.nonzero(team)
    labels = np.full(team.shape, -1, dtype=np.int64)
    if not len(fg):
        return labels
    pos = cow_xy[fg, fc].copy()
    pos[:, 0] += fg * (width + threshold + 1)  # games apart: no link crosses them
    labels[fg, fc] = cluster_labels(pos, threshold)
    return labels


def choose_herds(
    visible: BoolArray, labels: IntArray, cow_xy: IntArray, agents: IntArray, able: BoolArray
) -> tuple[IntArray, BoolArray]:
    """Each agent's chosen cluster and its herd (the cluster's cows it sees).

    ``visible`` (G, N, C): the cows each agent sees outside the corral; ``agents``
    (G, N, 2) their cells; ``able`` (G, N) who detects. The most cows wins, then the
    nearest centre of the seen cows (squared distance in fixed point), then the lowest
    label. Returns ``chosen`` (K,) (-1: no herd) and ``member`` (K, C).
    """
    g_n, n_n, c_n = visible.shape
    vis = (visible & able[:, :, None]).reshape(g_n * n_n, c_n)
    chosen = np.full(g_n * n_n, -1, dtype=np.int64)
    kk, cc = np.nonzero(vis)
    if not len(kk):
        return chosen, vis
    game = kk // n_n
    lab = labels[game, cc]
    span = int(labels.max()) + 1
    pair, inverse, count = np.unique(kk * span + lab, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    xy = cow_xy[game, cc]
    sx = np.bincount(inverse, weights=xy[:, 0], minlength=len(pair))
    sy = np.bincount(inverse, weights=xy[:, 1], minlength=len(pair))
    pk, pl = pair // span, pair % span
    a = agents.reshape(-1, 2)[pk]
    dx, dy = sx / count - a[:, 0], sy / count - a[:, 1]
    near = numerics.fixed_np(dx * dx + dy * dy)
    order = np.lexsort((pl, near, -count, pk))
    first = np.ones(len(order), dtype=np.bool_)
    first[1:] = pk[order[1:]] != pk[order[:-1]]
    best = order[first]
    chosen[pk[best]] = pl[best]
    member = vis & (labels.reshape(g_n, 1, c_n) == chosen.reshape(g_n, n_n, 1)).reshape(
        g_n * n_n, c_n
    )
    return chosen, member


def groups(chosen: IntArray, agents: IntArray, radius: int) -> IntArray:
    """Each agent's group leader (the lowest agent index of its linked component; itself
    when alone or without a herd), as (G, N): agents are linked when both have a herd of
    the same cluster and stand within ``radius`` (Chebyshev) of each other."""
    g_n, n_n = agents.shape[:2]
    lab = chosen.reshape(g_n, n_n)
    gap = np.abs(agents[:, :, None, :] - agents[:, None, :, :]).max(axis=3)
    link = (lab[:, :, None] == lab[:, None, :]) & (lab[:, :, None] >= 0) & (gap <= radius)
    leader = np.broadcast_to(np.arange(n_n, dtype=np.int64), (g_n, n_n)).copy()
    big = np.int64(n_n)
    for _ in range(n_n):  # min-label propagation: at most N rounds
        nxt = np.where(link, leader[:, None, :], big).min(axis=2)
        nxt = np.minimum(nxt, leader)
        if np.array_equal(nxt, leader):
            break
        leader = nxt
    return leader


def team_herds(
    visible: BoolArray,
    cow_xy: IntArray,
    agents: IntArray,
    able: BoolArray,
    threshold: int,
    width: int,
    cooperate: bool,
    radius: int,
) -> Herds:
    """The step's herds (see the module text); ``cooperate``: form the paper's groups."""
    if kernels.team_herds is not None:  # the same herds (integers, exact sums)
        parts = kernels.team_herds(
            kernels.argument(visible, np.bool_), kernels.argument(cow_xy, np.int64),
            kernels.argument(agents, np.int64), kernels.argument(able, np.bool_),
            int(threshold), int(width), bool(cooperate), int(radius),
        )  # fmt: skip
        return Herds(*parts)
    g_n, n_n, c_n = visible.shape
    team = np.asarray(visible.any(axis=1), dtype=np.bool_)
    labels = cluster_team_cows(cow_xy, team, threshold, width)
    chosen, own = choose_herds(visible, labels, cow_xy, agents, able)
    has = chosen >= 0
    if cooperate:
        leader = groups(chosen, agents, radius)
    else:
        leader = np.broadcast_to(np.arange(n_n, dtype=np.int64), (g_n, n_n)).copy()
    same = leader[:, :, None] == leader[:, None, :]  # (G, N, N) same group
    size = np.where(has, same.sum(axis=2).reshape(-1), 0)
    if cooperate and (size >= 2).any():
        member = (same[:, :, :, None] & own.reshape(g_n, 1, n_n, c_n)).any(axis=2)
        member = member.reshape(g_n * n_n, c_n) & has[:, None]
    else:
        member = own
    gcm, rad, count = herd_shape(member, cow_xy, n_n)
    return Herds(member, has, chosen, leader.reshape(-1), size, gcm, rad, count)


def herd_shape(
    member: BoolArray, cow_xy: IntArray, n_agents: int
) -> tuple[FloatArray, FloatArray, IntArray]:
    """Centre of mass (K, 2), radius (K,) and size (K,) of every agent's herd (zeros for
    none). The centre is exact integer sums over the count; the radius the square root of
    the largest squared distance."""
    k = len(member)
    row, cow = np.nonzero(member)
    xy = cow_xy[row // n_agents, cow].astype(np.float64)
    count = np.bincount(row, minlength=k)
    safe = np.maximum(count, 1)
    gcm = np.stack(
        [
            np.bincount(row, weights=xy[:, 0], minlength=k) / safe,
            np.bincount(row, weights=xy[:, 1], minlength=k) / safe,
        ],
        axis=1,
    )
    d = xy - gcm[row]
    far = np.zeros(k)
    np.maximum.at(far, row, d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1])
    return gcm, np.sqrt(far), count.astype(np.int64)
