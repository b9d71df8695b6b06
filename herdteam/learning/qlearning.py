"""Action selection and reward calculation units: tabular Q-learning with visit counts.

The update is the standard one-step Q-learning rule (the paper's Eq. 1 is garbled in
print; with its Eq. 2, V(s') = max_a Q(s', a)):

    Q(s, a) <- Q(s, a) + alpha * (r + gamma * V(s') - Q(s, a))

Each agent keeps one (S, A) table per behaviour, stacked as ``q[b, s, a]``, and a parallel
count ``m[b, s, a]`` of its *own* updates of the pair: the weights M_i(s, a) of Eq. 5.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from herdteam import numerics

FloatArray = npt.NDArray[np.float64]
CountArray = npt.NDArray[np.int64]


@dataclass(frozen=True, slots=True)
class CellUpdate:
    """One changed (behaviour, state, action) cell and its new value and count."""

    behaviour: int
    state: int
    action: int
    q: float
    m: int


class QTables:
    """An agent's six Q-tables and visit counts."""

    def __init__(self, n_behaviours: int, n_states: int, n_actions: int) -> None:
        self.q: FloatArray = np.zeros((n_behaviours, n_states, n_actions), dtype=np.float64)
        self.m: CountArray = np.zeros((n_behaviours, n_states, n_actions), dtype=np.int64)

    @property
    def shape(self) -> tuple[int, int, int]:
        b, s, a = self.q.shape
        return (b, s, a)

    def value(self, behaviour: int, state: int) -> float:
        """V(s) of Eq. 2: the best action value of the state in that behaviour's table."""
        # max() over a list: the same value as ndarray.max() on nine floats, a tenth of
        # the cost (the agents ask every step).
        return max(self.q[behaviour, state].tolist())

    def update(
        self,
        behaviour: int,
        state: int,
        action: int,
        reward: float,
        next_value: float,
        alpha: float,
        gamma: float,
    ) -> CellUpdate:
        """One Q-learning step on the pair; returns the changed cell for the coordinator."""
        key = (behaviour, state, action)
        old = float(self.q[key])
        new = old + alpha * (reward + gamma * next_value - old)
        self.q[key] = new
        count = int(self.m[key]) + 1
        self.m[key] = count
        return CellUpdate(behaviour, state, action, new, count)

    def greedy(self, behaviour: int, state: int, rng: np.random.Generator) -> int:
        """argmax_a Q(s, a), ties broken uniformly at random (an all-zero row is random).

        The values are compared in fixed point (:func:`herdteam.numerics.fixed`, a
        millionth): values within float noise of each other tie, and the draw decides,
        rather than their last bits."""
        return _draw_best([numerics.fixed(v) for v in self.q[behaviour, state].tolist()], rng)

    def greedy_with(
        self, behaviour: int, state: int, hint: int, xi: float, rng: np.random.Generator
    ) -> int:
        """HAQL (Bianchi et al. 2008): argmax_a Q(s, a) + xi * H(s, a), H = 1 on ``hint``."""
        row = self.q[behaviour, state].tolist()
        row[hint] += xi
        return _draw_best([numerics.fixed(v) for v in row], rng)

    def assign(
        self,
        behaviours: npt.NDArray[np.intp],
        states: npt.NDArray[np.intp],
        actions: npt.NDArray[np.intp],
        values: FloatArray,
        flat: npt.NDArray[np.intp] | None = None,
        gate: int = 0,
    ) -> None:
        """Algorithm 2 line 41: take the coordinator's merged values (counts stay own).

        ``flat``: the same cells as flat indices, if known (one ``put``, no index
        arithmetic). ``gate`` > 0 (not the paper): only the cells this agent visited
        fewer than ``gate`` times take the merged value; the others keep their own."""
        if gate > 0:
            if flat is None:
                flat = np.ravel_multi_index((behaviours, states, actions), self.q.shape)
            novice = self.m.reshape(-1)[flat] < gate
            self.q.put(flat[novice], values[novice])
        elif flat is not None:
            self.q.put(flat, values)
        else:
            self.q[behaviours, states, actions] = values


def _draw_best(scores: list[int], rng: np.random.Generator) -> int:
    """The index of the highest score; several: one of them uniformly (one draw)."""
    top = max(scores)
    best = [i for i, v in enumerate(scores) if v == top]
    if len(best) == 1:
        return best[0]
    return best[int(rng.integers(len(best)))]


def is_exploring(epsilon: float, rng: np.random.Generator) -> bool:
    """IsExploring() of Algorithm 2: epsilon-greedy's coin."""
    return bool(rng.random() < epsilon)
