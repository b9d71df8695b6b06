"""Herd detector and herd aggregator (Fig. 3).

Detector: cows an agent sees are clustered by a proximity threshold (two cows are linked
when their Chebyshev distance is at most ``threshold``; clusters are the connected
components of that graph), and the most populous cluster is the agent's herd (ties: the
one whose centre is nearest the agent). Aggregator: cooperating agents' herds are merged
into one (union by cow id), whose centre of mass (the paper's GCM) is the mean position.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True, slots=True, eq=False)
class Herd:
    """A cluster of cows: ids and (n, 2) integer positions, plus its centre of mass."""

    ids: tuple[str, ...]
    positions: IntArray
    gcm: tuple[float, float]

    @classmethod
    def of(cls, ids: Sequence[str], positions: npt.ArrayLike) -> Herd:
        pos = np.asarray(positions, dtype=np.int64).reshape(-1, 2)
        if len(pos) == 0:
            raise ValueError("a herd has at least one cow")
        mean = pos.mean(axis=0)
        return cls(tuple(ids), pos, (float(mean[0]), float(mean[1])))

    @property
    def size(self) -> int:
        return len(self.ids)

    @property
    def radius(self) -> float:
        """Largest cow distance from the GCM (0 for one cow)."""
        d = self.positions - np.asarray(self.gcm)
        return float(np.sqrt((d * d).sum(axis=1)).max())


def cluster_labels(positions: npt.ArrayLike, threshold: int) -> IntArray:
    """Connected-component labels (label = smallest member index) under Chebyshev <= t.

    Label propagation with pointer jumping on the n x n adjacency matrix: n is what one
    agent sees (tens of cows), so this is a handful of small array passes.
    """
    pos = np.asarray(positions, dtype=np.int64).reshape(-1, 2)
    n = len(pos)
    labels = np.arange(n, dtype=np.int64)
    if n <= 1:
        return labels
    dx = np.abs(pos[:, None, 0] - pos[None, :, 0])
    dy = np.abs(pos[:, None, 1] - pos[None, :, 1])
    adj = np.maximum(dx, dy) <= threshold
    big = np.int64(n)
    while True:
        new = np.where(adj, labels[None, :], big).min(axis=1)
        new = new[new]  # pointer jumping: adopt the label's label
        if np.array_equal(new, labels):
            return labels
        labels = new


def detect_herd(
    cows: Sequence[tuple[str, int, int]],
    threshold: int,
    agent: tuple[int, int],
    exclude: Iterable[bool] | None = None,
) -> Herd | None:
    """The most populous cluster of ``cows`` ((id, x, y), e.g. a perception's cows).

    ``exclude``: a parallel mask of cows to ignore (those already in the corral).
    """
    if exclude is not None:
        cows = [c for c, skip in zip(cows, exclude, strict=True) if not skip]
    if not cows:
        return None
    pos = np.array([(x, y) for _, x, y in cows], dtype=np.int64)
    labels = cluster_labels(pos, threshold)
    uniq, counts = np.unique(labels, return_counts=True)
    best = counts.max()
    candidates = uniq[counts == best]
    if len(candidates) > 1:
        ax, ay = agent

        def centre_distance(lab: np.int64) -> float:
            m = pos[labels == lab].mean(axis=0)
            return float((m[0] - ax) ** 2 + (m[1] - ay) ** 2)

        chosen = min(candidates, key=centre_distance)
    else:
        chosen = candidates[0]
    members = np.flatnonzero(labels == chosen)
    return Herd.of([cows[i][0] for i in members.tolist()], pos[members])


def aggregate_herds(herds: Sequence[Herd]) -> Herd:
    """Herd aggregator: the union (by cow id, first position wins) of cooperating herds."""
    if not herds:
        raise ValueError("nothing to aggregate")
    if len(herds) == 1:
        return herds[0]
    ids: list[str] = []
    rows: list[IntArray] = []
    seen: set[str] = set()
    for h in herds:
        for i, cow in enumerate(h.ids):
            if cow not in seen:
                seen.add(cow)
                ids.append(cow)
                rows.append(h.positions[i])
    return Herd.of(ids, np.stack(rows))


def herds_overlap(a: Herd, b: Herd, threshold: int) -> bool:
    """Same herd? They share a cow, or some of their cows are within the threshold."""
    if set(a.ids) & set(b.ids):
        return True
    d = np.abs(a.positions[:, None, :] - b.positions[None, :, :]).max(axis=2)
    return bool((d <= threshold).any())
