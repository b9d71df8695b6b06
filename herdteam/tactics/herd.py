"""Herd detector and herd aggregator (Fig. 3).

Detector: cows an agent sees are clustered by a proximity threshold (two cows are linked
when their Chebyshev distance is at most ``threshold``; clusters are the connected
components of that graph), and the most populous cluster is the agent's herd (ties: the
one whose centre is nearest the agent). Aggregator: cooperating agents' herds are merged
into one (union by cow id), whose centre of mass (the paper's GCM) is the mean position.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from herdteam import kernels, numerics

IntArray = npt.NDArray[np.int64]
# Herds of more cows than this get their radius from numpy (plain Python is faster below).
_RADIUS_NUMPY = 16


@dataclass(frozen=True, slots=True, eq=False)
class Herd:
    """A cluster of cows: ids and (n, 2) integer positions, plus its centre of mass.

    ``keys``: the team's stable integer keys of the cows (parallel to ``ids``), if the
    herd came from :class:`TeamSightings` with keys; they let the reward follow the
    herd's cows into the next step with array lookups.
    """

    ids: tuple[str, ...]
    positions: IntArray
    gcm: tuple[float, float]
    keys: IntArray | None = None
    # radius, worked out on first use (the agents of a group share one herd)
    _radius: float | None = field(default=None, init=False, repr=False, compare=False)

    @classmethod
    def of(cls, ids: Sequence[str], positions: npt.ArrayLike, keys: IntArray | None = None) -> Herd:
        pos = np.asarray(positions, dtype=np.int64).reshape(-1, 2)
        n = len(pos)
        if n == 0:
            raise ValueError("a herd has at least one cow")
        # The integer sums are exact, so sum / n is the float64 mean numpy gives.
        sx, sy = pos.sum(axis=0).tolist()
        return cls(tuple(ids), pos, (sx / n, sy / n), keys)

    @property
    def size(self) -> int:
        return len(self.ids)

    @property
    def radius(self) -> float:
        """Largest cow distance from the GCM (0 for one cow)."""
        r = self._radius
        if r is None:
            gx, gy = self.gcm
            pos = self.positions
            if len(pos) > _RADIUS_NUMPY:
                # The same float64 operations elementwise (int - float, squares, sum).
                d = pos - (gx, gy)
                d *= d
                r = math.sqrt(float((d[:, 0] + d[:, 1]).max()))
            else:
                r = math.sqrt(
                    max((x - gx) * (x - gx) + (y - gy) * (y - gy) for x, y in pos.tolist())
                )
            object.__setattr__(self, "_radius", r)
        return r


def cluster_labels(positions: npt.ArrayLike, threshold: int) -> IntArray:
    """Connected-component labels (label = smallest member index) under Chebyshev <= t.

    Neighbours come from one gather on a scratch grid of cow indices (a (2t+1)^2 window
    per cow, so the cost grows with n, not n^2); components by min-label propagation with
    pointer jumping, a handful of passes.
    """
    pos = np.asarray(positions, dtype=np.int64).reshape(-1, 2)
    n = len(pos)
    if n > 1 and kernels.cluster_labels is not None:  # the same labels (integers)
        return kernels.cluster_labels(kernels.argument(pos, np.int64), int(threshold))
    labels = np.arange(n, dtype=np.int64)
    if n <= 1:
        return labels
    t = int(threshold)
    lo = pos.min(axis=0) - t
    rel = pos - lo
    w, h = int(rel[:, 0].max()) + t + 1, int(rel[:, 1].max()) + t + 1
    grid = np.full((w, h), -1, dtype=np.int32)
    grid[rel[:, 0], rel[:, 1]] = labels
    if (grid[rel[:, 0], rel[:, 1]] != labels).any():
        # Several cows on one cell (start cells may be shared): cluster the cells.
        key = rel[:, 0] * h + rel[:, 1]
        _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
        cell_labels = cluster_labels(pos[first], threshold)
        comp = np.asarray(first[cell_labels][inverse.reshape(-1)], dtype=np.int64)
        smallest = np.full(n, n, dtype=np.int64)
        np.minimum.at(smallest, comp, labels)
        return smallest[comp]
    off = _window_offsets(t, h)
    nb = grid.reshape(-1).take((rel[:, 0] * h + rel[:, 1])[:, None] + off[None, :])
    # Each cow's neighbours (itself included: offset 0), row by row, as one flat list:
    # the passes then touch only real neighbours, not the whole (2t+1)^2 window.
    valid = nb >= 0
    cols = nb[valid]
    starts = np.zeros(n, dtype=np.intp)
    np.cumsum(np.add.reduce(valid, axis=1, dtype=np.intp)[:-1], out=starts[1:])
    while True:
        new = np.minimum.reduceat(labels.take(cols), starts)
        new = new.take(new)  # pointer jumping: adopt the label's label
        if not (new != labels).any():  # np.array_equal's test without its checks
            return labels
        labels = new


_OFFSET_CACHE: dict[tuple[int, int], IntArray] = {}


def _window_offsets(t: int, h: int) -> IntArray:
    key = (t, h)
    off = _OFFSET_CACHE.get(key)
    if off is None:
        d = np.arange(-t, t + 1)
        off = (d[:, None] * h + d[None, :]).reshape(-1).astype(np.int64)
        if len(_OFFSET_CACHE) > 256:
            _OFFSET_CACHE.clear()
        _OFFSET_CACHE[key] = off
    return off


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
    counts = np.bincount(labels, minlength=len(pos))
    candidates = np.flatnonzero(counts == counts.max())
    chosen = int(candidates[0])
    if len(candidates) > 1:
        # Tie: the cluster whose centre is nearest the agent.
        c = counts[candidates].astype(np.float64)
        cx = np.bincount(labels, weights=pos[:, 0], minlength=len(pos))[candidates] / c
        cy = np.bincount(labels, weights=pos[:, 1], minlength=len(pos))[candidates] / c
        d2 = (cx - agent[0]) * (cx - agent[0]) + (cy - agent[1]) * (cy - agent[1])
        chosen = int(candidates[int(np.argmin(numerics.fixed_np(d2)))])
    members = np.flatnonzero(labels == chosen)
    return Herd.of([cows[i][0] for i in members.tolist()], pos[members])


class TeamSightings:
    """This step's cows as the whole team sees them, clustered once for all detectors.

    The paper's detector clusters what one agent sees. Clustering the pooled sightings once
    and letting each agent keep only the cows *it* sees gives the same clusters whenever a
    cluster's links lie inside the agent's view, costs one clustering per step instead of
    six, and may additionally join two of the agent's clusters through a cow only an ally
    sees (the team shares its perceptions anyway). Cows in the own corral are left out.
    """

    def __init__(
        self,
        cows: dict[str, tuple[int, int]],
        threshold: int,
        keys: IntArray | None = None,
        positions: IntArray | None = None,
    ) -> None:
        """``positions``: the cows' cells as an (n, 2) array, if the caller has it
        (numpy makes an array from a list of pairs slowly)."""
        self.ids = list(cows)
        self.keys = keys
        if positions is None:
            positions = np.array(list(cows.values()), dtype=np.int64).reshape(-1, 2)
        self.positions = positions
        self.labels = cluster_labels(self.positions, threshold)

    # What only :meth:`herd_of` reads (ties, one agent at a time), made on first use.
    @functools.cached_property
    def index(self) -> dict[str, int]:
        return {cow: i for i, cow in enumerate(self.ids)}

    @functools.cached_property
    def cells(self) -> list[list[int]]:
        return self.positions.tolist()

    @functools.cached_property
    def _labels(self) -> list[int]:
        return self.labels.tolist()

    def herd_of(self, visible: Sequence[str], agent: tuple[int, int]) -> Herd | None:
        """The most populous cluster among the agent's own visible cows (ties: nearest).

        Plain Python over the few visible cows (numpy's per-call cost dominates at this
        size); the arithmetic is the vectorised version's, so the result is the same.
        """
        index = self.index
        rows = [index[c] for c in visible if c in index]
        if not rows:
            return None
        labels = self._labels
        counts: dict[int, int] = {}
        for r in rows:
            label = labels[r]
            counts[label] = counts.get(label, 0) + 1
        most = max(counts.values())
        candidates = sorted(label for label, c in counts.items() if c == most)
        chosen = candidates[0]
        if len(candidates) > 1:
            # Tie: the cluster whose visible cows' centre is nearest the agent (first
            # candidate, in label order, of the nearest).
            cells = self.cells
            sums = {label: [0, 0] for label in candidates}
            for r in rows:
                acc = sums.get(labels[r])
                if acc is not None:
                    acc[0] += cells[r][0]
                    acc[1] += cells[r][1]
            best = math.inf
            for label in candidates:
                sx, sy = sums[label]
                dx = sx / most - agent[0]
                dy = sy / most - agent[1]
                d2 = dx * dx + dy * dy
                if d2 < best:
                    best, chosen = d2, label
        members = [r for r in rows if labels[r] == chosen]
        cells = self.cells
        n = len(members)
        gx = sum(cells[r][0] for r in members) / n
        gy = sum(cells[r][1] for r in members) / n
        keys = None if self.keys is None else self.keys[members]
        ids = tuple(self.ids[r] for r in members)
        return Herd(ids, self.positions[members], (gx, gy), keys)


    def herds_of(
        self, visible: Sequence[Sequence[int]], agents: Sequence[tuple[int, int]]
    ) -> list[Herd | None]:
        """:meth:`herd_of` for several agents at once. ``visible[i]``: agent i's visible
        cows as rows of this step's sightings (indices into ``ids``, in its perception's
        order). One set of array operations for the team; ties go to :meth:`herd_of`."""
        out: list[Herd | None] = [None] * len(visible)
        todo = [i for i, rows in enumerate(visible) if rows]
        if not todo:
            return out
        n, k = len(self.ids), len(todo)
        sizes = [len(visible[i]) for i in todo]
        rows = np.fromiter(
            itertools.chain.from_iterable(visible[i] for i in todo), np.intp, sum(sizes)
        )
        owner = np.arange(k).repeat(sizes)
        labels = self.labels[rows]
        counts = np.bincount(owner * n + labels, minlength=k * n).reshape(k, n)
        chosen = counts.argmax(axis=1)  # the first (smallest) label of the most cows
        most = counts[np.arange(k), chosen]
        tied = ((counts == most[:, None]).sum(axis=1) > 1).tolist()
        members = rows[labels == chosen[owner]]  # grouped by agent, in visible order
        ends = most.cumsum()
        starts = ends - most
        positions = self.positions[members]
        # Integer sums are exact, so sum / n is the float64 mean of the herd's cells.
        gcm = (np.add.reduceat(positions, starts, axis=0) / most[:, None]).tolist()
        keys = None if self.keys is None else self.keys[members]
        ids = self.ids
        member_list = members.tolist()
        for j, (i, a, b) in enumerate(zip(todo, starts.tolist(), ends.tolist(), strict=True)):
            if tied[j]:
                out[i] = self.herd_of([ids[r] for r in visible[i]], agents[i])
                continue
            out[i] = Herd(
                tuple(map(ids.__getitem__, member_list[a:b])),
                positions[a:b],
                (gcm[j][0], gcm[j][1]),
                None if keys is None else keys[a:b],
            )
        return out


def aggregate_herds(herds: Sequence[Herd]) -> Herd:
    """Herd aggregator: the union (by cow id, first position wins) of cooperating herds."""
    if not herds:
        raise ValueError("nothing to aggregate")
    if len(herds) == 1:
        return herds[0]
    if all(h.keys is not None for h in herds):
        # Keyed herds: the same union in array form (first occurrence of a key wins).
        all_keys = np.concatenate([h.keys for h in herds if h.keys is not None])
        _, first = np.unique(all_keys, return_index=True)
        first.sort()
        all_ids = [cow for h in herds for cow in h.ids]
        pos = np.concatenate([h.positions for h in herds])[first]
        return Herd.of([all_ids[i] for i in first.tolist()], pos, all_keys[first])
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
    if not set(a.ids).isdisjoint(b.ids):
        return True
    d = np.abs(a.positions[:, None, :] - b.positions[None, :, :]).max(axis=2)
    return bool((d <= threshold).any())


def seeded_clusters(
    positions: npt.ArrayLike, link: float = 3.0, cap: int = 15, limit: int | None = None
) -> list[IntArray]:
    """Clusters grown from seeds (the Jason 2008 team's rule, peer-teams.md): the seed is
    the cow nearest the mean of the cows not yet clustered; a cow joins when it is within
    Euclidean distance < ``link`` of a member, transitively, until the cluster holds
    ``cap`` cows (nearest candidates first). Repeats on the rest; at most ``limit``
    clusters. Returns index arrays into ``positions``, in the order they were grown."""
    pos = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
    n = len(pos)
    if n == 0:
        return []
    # Squared distances of the cells, in fixed point: exact for cells (integers), and
    # what is compared (a cow at exactly ``link`` is not linked, on every machine).
    dx = pos[:, None, 0] - pos[None, :, 0]
    dy = pos[:, None, 1] - pos[None, :, 1]
    d = numerics.fixed_np(dx * dx + dy * dy)
    near = d < numerics.fixed(link * link)
    free = np.ones(n, dtype=np.bool_)
    out: list[IntArray] = []
    while free.any() and (limit is None or len(out) < limit):
        idx = np.flatnonzero(free)
        mean = pos[idx].mean(axis=0)
        rel = pos[idx] - mean
        spread = numerics.fixed_np(rel[:, 0] * rel[:, 0] + rel[:, 1] * rel[:, 1])
        seed = int(idx[int(np.argmin(spread))])
        members = [seed]
        free[seed] = False
        frontier = [seed]
        while frontier and len(members) < cap:
            cand = np.flatnonzero(near[frontier].any(axis=0) & free)
            if not len(cand):
                break
            # Nearest to the seed first, so a capped cluster stays compact.
            order = np.argsort(d[seed, cand], kind="stable")
            cand = cand[order][: cap - len(members)]
            free[cand] = False
            members.extend(cand.tolist())
            frontier = cand.tolist()
        out.append(np.asarray(members, dtype=np.int64))
    return out
