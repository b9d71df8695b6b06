"""Small tabular Q-learning helpers on plain Python lists (fast in tight loops)."""

from __future__ import annotations

from herdteam.experiments.goalsearch.env import N_ACTIONS, RandomStream


def new_table(n_states: int, value: float) -> list[list[float]]:
    return [[value] * N_ACTIONS for _ in range(n_states)]


def greedy(row: list[float], rs: RandomStream) -> int:
    """Arg-max action, ties broken uniformly at random (matters with equal initial values)."""
    best = max(row)
    if row.count(best) == 1:
        return row.index(best)
    ties = [k for k in range(N_ACTIONS) if row[k] == best]
    return ties[rs.below(len(ties))]


def epsilon_greedy(row: list[float], epsilon: float, rs: RandomStream) -> int:
    if epsilon > 0.0 and rs.uniform() < epsilon:
        return rs.below(N_ACTIONS)
    return greedy(row, rs)
