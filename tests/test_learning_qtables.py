"""Q-table files: round trip, atomic versioned writes, clear mismatch errors."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from herdteam.errors import QTableFileError
from herdteam.learning import qtable_io
from herdteam.learning.config import LearningConfig
from herdteam.learning.team import LearningTeamPolicy
from herdteam.protocol.messages import SimStart


def _sim(size: int = 30) -> SimStart:
    return SimStart("0", "", 100, size, size, 0, 5, size - 6, size - 1, 17)


def _started(path: Path, **kw: object) -> LearningTeamPolicy:
    pol = LearningTeamPolicy(LearningConfig(qtables=path, **kw))  # type: ignore[arg-type]
    pol.start(_sim(), [f"a{i}" for i in range(6)], np.random.default_rng(0))
    return pol


def test_round_trip_carries_tables_and_counts(tmp_path: Path) -> None:
    path = tmp_path / "q" / "tables.npz"
    pol = _started(path)
    pol.players[2].q.q[1, 3, 4] = 2.5
    pol.players[2].q.m[1, 3, 4] = 7
    pol.players[4].q.q[1, 3, 4] = 0.5
    pol.players[4].q.m[1, 3, 4] = 1
    pol.trained_steps = 1234
    pol.end(0)
    assert path.exists() and not list(path.parent.glob("*.tmp"))
    again = _started(path)
    assert again.trained_steps == 1234
    assert again.players[2].q.m[1, 3, 4] == 7
    # Transfer on: the loaded tables are merged with Eq. 5 at start: (2.5*7 + 0.5*1) / 8.
    assert again.players[0].q.q[1, 3, 4] == pytest.approx(18.0 / 8.0)
    indep = _started(path, transfer=False)
    assert indep.players[4].q.q[1, 3, 4] == 0.5


def test_mismatch_is_a_clear_error(tmp_path: Path) -> None:
    path = tmp_path / "t.npz"
    _started(path).end(0)
    with pytest.raises(QTableFileError, match="d is 20 in the file but 10 now"):
        _started(path, d=10)


def test_garbage_and_wrong_version(tmp_path: Path) -> None:
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a table")
    with pytest.raises(QTableFileError):
        qtable_io.load(bad)
    path = tmp_path / "t.npz"
    pol = _started(path)
    meta = pol._meta()
    shape = (6, 6, pol.settings.space.size, 9)
    data = qtable_io.QTableFile(
        replace(meta, version=99), np.zeros(shape), np.zeros(shape, dtype=np.int64)
    )
    qtable_io.save(path, data)
    with pytest.raises(QTableFileError, match="version 99"):
        qtable_io.load(path)
