"""A round's learners merged into one table set: Eq. 5 over what each game added.

A round plays ``learners`` games from the same tables (in parallel if ``--jobs`` allows)
and merges them the way the paper's coordinator merges its agents (Eq. 5,
``Q = sum_i Q_i M_i / sum_i M_i``), with M_i the visits game i *added* (its counts minus
the round's start): for each agent and cell,

1. the games whose agent visited the cell, weighted by those visits;
2. else the games in which any agent of the team visited it (with transfer on a team's
   agents share one merged table, so another agent's visit changed this one), weighted by
   the team's visits;
3. else the cell as the first game left it (all games left it alike).

Counts add up (start + every game's visits), and the epsilon clock moves by every game's
steps. One learner per round is plain sequential training: its game's tables are taken
as they are. The merge is a pure function of the games' results in game order, so it
does not depend on ``--jobs`` or on which worker finished first.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from herdteam.experiments.training.play import TrainResult
from herdteam.learning.knowledge import Knowledge, TableKey, TableSet


def merge_tables(start: TableSet | None, games: Sequence[TableSet]) -> TableSet:
    """The merged table set of games played from ``start`` (None: empty tables)."""
    if not games:
        raise ValueError("nothing to merge")
    if len(games) == 1:
        return games[0]
    q = np.stack([g.q for g in games])  # games x agents x B x S x A
    m = np.stack([g.m for g in games])
    m0 = np.zeros_like(m[0]) if start is None else start.m
    added = (m - m0[None]).astype(np.float64)
    if (added < 0).any():
        raise ValueError("a game lost visits: its tables did not start from the round's")
    own = added.sum(axis=0)
    team_added = np.broadcast_to(added.sum(axis=1, keepdims=True), added.shape)
    team = team_added.sum(axis=0)
    by_own = (added * q).sum(axis=0) / np.where(own > 0, own, 1.0)
    by_team = (team_added * q).sum(axis=0) / np.where(team > 0, team, 1.0)
    merged = np.where(own > 0, by_own, np.where(team > 0, by_team, q[0]))
    return TableSet(merged, m0 + added.sum(axis=0).astype(np.int64))


def merge_round(start: Knowledge, results: Sequence[TrainResult]) -> Knowledge:
    """The knowledge after a round (``results`` in game order)."""
    out = Knowledge(
        dict(start.entries),
        start.trained_steps + sum(r.steps_learned for r in results),
        start.contest_epsilon,
        dict(start.provenance),
    )
    keys: list[TableKey] = []
    for r in results:
        keys += [k for k in r.learned if k not in keys]
    for key in keys:
        games = [r.learned[key] for r in results if key in r.learned]
        out.put(key, merge_tables(start.get(key), games))
    return out
