"""Knowledge transfer: the count-weighted Q-table merge of the paper's Eq. 5.

    Q(s, a) = sum_i Q_i(s, a) * M_i(s, a) / sum_i M_i(s, a)

``M_i(s, a)`` counts how often agent i itself experienced the pair. Pairs that nobody
visited (the denominator is 0) keep their value: the caller says which value through
``fallback`` (by default the first table's, so identical tables stay identical).
Used by the herding coordinator (one merge per behaviour) and by the goal-search
coordinator (one merge per area).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
CountArray = npt.NDArray[np.int64]


def merge_count_weighted(
    q_tables: Sequence[FloatArray] | FloatArray,
    counts: Sequence[CountArray] | CountArray,
    fallback: FloatArray | None = None,
) -> FloatArray:
    """Eq. 5 over N tables of equal shape; vectorised (one pass over N x S x A).

    ``q_tables`` and ``counts`` are sequences (or stacked arrays) of N tables each.
    Returns a new array; inputs are not modified.
    """
    q = np.asarray(q_tables, dtype=np.float64)
    m = np.asarray(counts, dtype=np.float64)
    if q.shape != m.shape:
        raise ValueError(f"Q-tables {q.shape} and counts {m.shape} differ in shape")
    if q.ndim < 2 or q.shape[0] == 0:
        raise ValueError("need a stack of at least one table")
    if (m < 0).any():
        raise ValueError("visit counts cannot be negative")
    total = m.sum(axis=0)
    weighted = (q * m).sum(axis=0)
    keep = q[0] if fallback is None else np.asarray(fallback, dtype=np.float64)
    out: FloatArray = np.where(total > 0, weighted / np.where(total > 0, total, 1.0), keep)
    return out
