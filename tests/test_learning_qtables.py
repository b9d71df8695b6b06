"""Q-table files: round trip, atomic versioned writes, clear mismatch errors; the tables
stay in memory across simulations and are saved only where asked."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from herdteam.errors import QTableFileError
from herdteam.learning import knowledge, qtable_io
from herdteam.learning.config import LearningConfig
from herdteam.learning.team import LearningTeamPolicy
from herdteam.protocol.messages import SimStart


def _sim(size: int = 30) -> SimStart:
    return SimStart("0", "", 100, size, size, 0, 5, size - 6, size - 1, 17)


def _started(
    path: Path | None = None, save: Path | None = None, size: int = 30, **kw: object
) -> LearningTeamPolicy:
    cfg = LearningConfig(qtables=path, save_qtables=save, **kw)  # type: ignore[arg-type]
    pol = LearningTeamPolicy(cfg)
    pol.start(_sim(size), [f"a{i}" for i in range(6)], np.random.default_rng(0))
    return pol


def _with(pol: LearningTeamPolicy, *cells: tuple[int, tuple[int, int, int], float, int]) -> None:
    """Put values (agent, (b, s, a), q, m) into the running tables (Eq. 5 with transfer)."""
    q, m = pol.tables()
    for agent, cell, value, count in cells:
        q[(agent, *cell)] = value
        m[(agent, *cell)] = count
    pol.load_tables(q, m)


def test_round_trip_carries_tables_and_counts(tmp_path: Path) -> None:
    path = tmp_path / "q" / "tables.npz"
    pol = _started(save=path, transfer=False)
    _with(pol, (2, (1, 3, 4), 2.5, 7), (4, (1, 3, 4), 0.5, 1))
    pol.trained_steps = 1234
    pol.end(0)
    assert path.exists() and not list(path.parent.glob("*.tmp"))
    again = _started(path)
    q, m = again.tables()
    assert again.trained_steps == 1234
    assert m[2, 1, 3, 4] == 7
    # Transfer on: the loaded tables are merged with Eq. 5 at start: (2.5*7 + 0.5*1) / 8.
    assert q[:, 1, 3, 4].tolist() == pytest.approx([18.0 / 8.0] * 6)
    indep = _started(path, transfer=False)
    assert indep.tables()[0][4, 1, 3, 4] == 0.5


def test_tables_stay_in_memory_across_simulations_and_are_saved_only_where_asked(
    tmp_path: Path,
) -> None:
    source = tmp_path / "start.npz"
    first = _started(save=source)
    _with(first, (0, (0, 5, 2), 3.0, 2))
    first.end(0)
    before = source.read_bytes()
    pol = _started(source)  # loads, saves nowhere
    assert pol.tables()[0][3, 0, 5, 2] == 3.0  # merged to every agent at start
    _with(pol, (1, (0, 6, 1), -1.0, 1))
    pol.end(0)
    assert source.read_bytes() == before  # --qtables alone never writes the file
    assert sorted(p.name for p in tmp_path.iterdir()) == ["start.npz"]
    pol.start(_sim(), [f"a{i}" for i in range(6)], np.random.default_rng(1))
    q, _ = pol.tables()
    assert q[0, 0, 6, 1] == -1.0  # the second simulation goes on learning
    assert q[0, 0, 5, 2] == 3.0


def test_tables_for_another_grid_start_empty_and_both_are_kept(tmp_path: Path) -> None:
    path = tmp_path / "q.npz"
    pol = _started(save=path, size=30)
    _with(pol, (0, (0, 1, 1), 1.5, 1))
    pol.end(0)
    pol.start(_sim(100), [f"a{i}" for i in range(6)], np.random.default_rng(0))
    assert not pol.tables()[0].any()  # no tables for a 100x100 grid yet
    assert "no tables for grid side 100" in pol.tables_note
    _with(pol, (0, (0, 2, 2), 2.5, 1))
    pol.end(0)
    both = knowledge.load(path)
    assert sorted(k.grid_side for k in both.entries) == [30, 100]
    small = _started(path, size=30)
    assert small.tables()[0][5, 0, 1, 1] == 1.5
    big = _started(path, size=100)
    assert big.tables()[0][5, 0, 2, 2] == 2.5


def test_a_missing_file_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(QTableFileError, match="no such Q-table file"):
        _started(tmp_path / "nothing.npz")


def test_mismatch_is_a_clear_error(tmp_path: Path) -> None:
    path = tmp_path / "t.npz"
    _started(save=path).end(0)
    with pytest.raises(QTableFileError, match="d is 20 in the file but 10 now"):
        _started(path, d=10)


def test_version_one_files_still_load(tmp_path: Path) -> None:
    pol = _started()
    shape = (6, *pol.tables()[0].shape[1:])
    q = np.zeros(shape)
    m = np.zeros(shape, dtype=np.int64)
    q[:, 2, 7, 3] = 4.0
    m[1, 2, 7, 3] = 3
    path = tmp_path / "old.npz"
    qtable_io.save(path, qtable_io.QTableFile(replace(pol._meta(), trained_steps=99), q, m))
    old = _started(path)
    assert old.trained_steps == 99 and old.tables()[0][4, 2, 7, 3] == 4.0


def test_garbage_and_wrong_version(tmp_path: Path) -> None:
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a table")
    with pytest.raises(QTableFileError):
        qtable_io.load(bad)
    path = tmp_path / "t.npz"
    pol = _started()
    meta = pol._meta()
    shape = (6, *pol.tables()[0].shape[1:])
    data = qtable_io.QTableFile(
        replace(meta, version=99), np.zeros(shape), np.zeros(shape, dtype=np.int64)
    )
    qtable_io.save(path, data)
    with pytest.raises(QTableFileError, match="version 99"):
        qtable_io.load(path)


def test_without_a_file_the_epsilon_clock_is_left_alone() -> None:
    pol = LearningTeamPolicy(LearningConfig())
    pol.trained_steps = 2400  # the frozen control of test_learning_selfplay sets it
    pol.start(_sim(), [f"a{i}" for i in range(6)], np.random.default_rng(0))
    assert pol.trained_steps == 2400


def test_a_team_of_another_size_starts_empty(tmp_path: Path) -> None:
    path = tmp_path / "q.npz"
    six = _started(save=path)
    _with(six, (0, (0, 1, 1), 1.5, 1))
    six.end(0)
    three = LearningTeamPolicy(LearningConfig(qtables=path))
    three.start(_sim(), ["a0", "a1", "a2"], np.random.default_rng(0))
    assert len(three.tables()[0]) == 3 and not three.tables()[0].any()
    assert "no tables for grid side 30" in three.tables_note and "3 agents" in three.tables_note
