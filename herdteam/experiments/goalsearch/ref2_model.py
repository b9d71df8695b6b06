"""Reference [2]'s model of a stochastic world: per-cell on-line clustering of outcomes.

Algorithm 2 of [2] ("Incremental Model Learning for Stochastic Environment"), as far as
it is known (see the notes): for the discrete pair (s, a) = (phi(x), a) the model keeps
a list of clusters of observed *variations* (dx, dy, r). A new observation, normalised
to v = (dx / L, dy / L, r / rs), joins the nearest cluster if its Euclidean distance to
the cluster centre (the cluster's normalised mean) is at most D_th, updating the running
mean and variance (Welford, our assumption for Eqs. 5-8); otherwise it founds a new
cluster. P(cluster l | s, a) = N_l / sum N. We also count how many of a cluster's
observations ended the episode (the goal), so replay knows terminal outcomes.

Fusing (assumed form of [2]'s knowledge-fusing step): a received cluster merges into the
nearest own cluster when within D_th (count-weighted means, parallel-axis variances),
otherwise it is appended.
"""

from __future__ import annotations

import math


class Cluster:
    """Statistics of one outcome cluster (mutable: it is updated in place)."""

    __slots__ = ("mean", "n", "n_terminal", "var")

    def __init__(self, n: float, mean: list[float], var: list[float], n_terminal: float) -> None:
        self.n = n
        self.mean = mean  # [dx, dy, r]
        self.var = var  # population variances of dx, dy, r
        self.n_terminal = n_terminal

    def copy(self, weight: float = 1.0) -> Cluster:
        return Cluster(self.n * weight, list(self.mean), list(self.var), self.n_terminal * weight)

    def __repr__(self) -> str:
        return f"Cluster(n={self.n}, mean={self.mean}, var={self.var}, term={self.n_terminal})"


class ModelScale:
    """Normalisation of variations: one threshold then fits every dimension."""

    __slots__ = ("inv_r", "inv_step", "threshold")

    def __init__(self, step: float, reward_scale: float, threshold: float) -> None:
        self.inv_step = 1.0 / step
        self.inv_r = 1.0 / reward_scale
        self.threshold = threshold

    def distance(self, c: Cluster, dx: float, dy: float, r: float) -> float:
        """Euclidean distance between a cluster centre and a raw variation, normalised."""
        m = c.mean
        ex = (m[0] - dx) * self.inv_step
        ey = (m[1] - dy) * self.inv_step
        er = (m[2] - r) * self.inv_r
        return math.sqrt(ex * ex + ey * ey + er * er)


def nearest(
    clusters: list[Cluster], dx: float, dy: float, r: float, ms: ModelScale
) -> tuple[int, float]:
    """Index of the (first) nearest cluster centre to a raw variation, and its distance.

    :meth:`ModelScale.distance` written out in the loop (the same floats): with a small
    D_th a pair holds tens of clusters and this loop is most of Algorithm 2's cost.
    """
    si, ri = ms.inv_step, ms.inv_r
    sqrt = math.sqrt
    best, best_d = 0, math.inf
    for k, c in enumerate(clusters):
        m = c.mean
        ex = (m[0] - dx) * si
        ey = (m[1] - dy) * si
        er = (m[2] - r) * ri
        d = sqrt(ex * ex + ey * ey + er * er)
        if d < best_d:
            best, best_d = k, d
    return best, best_d


def learn_transition(
    cells: dict[int, list[Cluster]],
    key: int,
    dx: float,
    dy: float,
    r: float,
    done: bool,
    ms: ModelScale,
) -> Cluster:
    """Algorithm 2: add one observed variation of pair ``key`` to the model."""
    term = 1.0 if done else 0.0
    clusters = cells.get(key)
    if not clusters:
        c = Cluster(1.0, [dx, dy, r], [0.0, 0.0, 0.0], term)
        cells[key] = [c]
        return c
    k, d = nearest(clusters, dx, dy, r, ms)
    if d > ms.threshold:
        c = Cluster(1.0, [dx, dy, r], [0.0, 0.0, 0.0], term)
        clusters.append(c)
        return c
    c = clusters[k]
    n = c.n
    n1 = n + 1.0
    mean, var = c.mean, c.var  # updated in place
    m0, m1, m2 = mean  # Welford, one observation, per dimension (written out)
    v0, v1, v2 = var
    mean[0] = u0 = m0 + (dx - m0) / n1
    mean[1] = u1 = m1 + (dy - m1) / n1
    mean[2] = u2 = m2 + (r - m2) / n1
    var[0] = (n * v0 + (dx - m0) * (dx - u0)) / n1
    var[1] = (n * v1 + (dy - m1) * (dy - u1)) / n1
    var[2] = (n * v2 + (r - m2) * (r - u2)) / n1
    c.n = n1
    c.n_terminal += term
    return c


def merge_into(own: Cluster, other: Cluster, weight: float = 1.0) -> None:
    """Count-weighted merge of ``other`` (counts scaled by ``weight``) into ``own``."""
    n_i, n_j = own.n, other.n * weight
    n = n_i + n_j
    for k in range(3):
        mu_i, mu_j = own.mean[k], other.mean[k]
        mu = (n_i * mu_i + n_j * mu_j) / n
        own.var[k] = (
            n_i * (own.var[k] + (mu_i - mu) * (mu_i - mu))
            + n_j * (other.var[k] + (mu_j - mu) * (mu_j - mu))
        ) / n
        own.mean[k] = mu
    own.n = n
    own.n_terminal += other.n_terminal * weight


def fuse_cell(
    own: list[Cluster], received: list[Cluster], ms: ModelScale, weight: float = 1.0
) -> None:
    """Knowledge fusing for one (s, a): merge close clusters, append the others."""
    for cj in received:
        if own:
            k, d = nearest(own, cj.mean[0], cj.mean[1], cj.mean[2], ms)
            if d <= ms.threshold:
                merge_into(own[k], cj, weight)
                continue
        own.append(cj.copy(weight))


def count_at_least(clusters: list[Cluster] | None, bound: float) -> bool:
    """Whether the clusters' total count N reaches ``bound``.

    The sum is taken in list order as ``sum`` would and stops once it reaches the bound:
    counts are positive, so a partial sum that reaches it means the total does too.
    """
    if bound <= 0.0:
        return True
    total = 0.0
    for c in clusters or ():
        total += c.n
        if total >= bound:
            return True
    return False
