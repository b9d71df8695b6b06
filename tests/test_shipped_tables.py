"""The shipped knowledge: the file format, the contest defaults, --qtables / --fresh /
--save-qtables on the command line."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from herdteam.cli import main
from herdteam.errors import ConfigError
from herdteam.learning import knowledge, shipped
from herdteam.learning.config import LearningConfig
from herdteam.learning.knowledge import Knowledge, TableKey, TableSet
from herdteam.learning.team import LearningTeamPolicy
from herdteam.policies import make_policy
from herdteam.protocol.messages import SimStart

MAP2008 = SimStart("0", "", 700, 70, 70, 0, 55, 14, 69, 17)


def _key(side: int = 70, n_states: int = 288) -> TableKey:
    from herdteam.learning.behaviours import BEHAVIOURS

    names = tuple(b.name for b in BEHAVIOURS)
    return TableKey(20, 10, side, n_states, names, 9, "herd-relative-9", 6)


def _knowledge(contest: float | None = 0.02) -> Knowledge:
    key = _key()
    tables = TableSet.empty(key)
    rng = np.random.default_rng(4)
    cells = rng.integers(0, tables.q[0].size, size=50)
    for agent in range(6):
        tables.q[agent].reshape(-1)[cells] = np.linspace(-1.0, 3.0, 50)  # shared (transfer)
        tables.m[agent].reshape(-1)[cells[agent::6]] = agent + 1
    return Knowledge({key: tables}, 7000, contest, {"command": "herdteam train --plan p"})


def test_the_file_is_reproducible_small_and_stores_shared_tables_once(tmp_path: Path) -> None:
    k = _knowledge()
    a, b, wide = tmp_path / "a.npz", tmp_path / "b.npz", tmp_path / "wide.npz"
    knowledge.save(a, k, precision="float32")
    knowledge.save(b, k.copy(), precision="float32")
    knowledge.save(wide, k)
    assert a.read_bytes() == b.read_bytes()  # no timestamps, no ordering noise
    header = knowledge.read_header(a)
    assert header["entries"][0]["distinct"] == 1  # six equal tables stored once
    assert header["provenance"]["command"] == "herdteam train --plan p"
    back = knowledge.load(a)
    t, orig = back.get(_key()), k.get(_key())
    assert t is not None and orig is not None
    assert np.array_equal(t.m, orig.m)  # counts exact (sparse)
    assert np.allclose(t.q, orig.q, rtol=1e-7) and t.q.dtype == np.float64
    assert np.array_equal(knowledge.load(wide).entries[_key()].q, orig.q)  # float64: exact
    assert back.trained_steps == 7000 and back.contest_epsilon == 0.02
    assert a.stat().st_size < 10_000


def test_a_damaged_file_is_one_clear_error(tmp_path: Path) -> None:
    from herdteam.errors import QTableFileError

    path = tmp_path / "q.npz"
    knowledge.save(path, _knowledge())
    path.write_bytes(path.read_bytes()[:200])
    with pytest.raises(QTableFileError, match=r"q\.npz"):
        knowledge.load(path)


@pytest.fixture
def fake_shipped(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    path = tmp_path / "shipped.npz"
    knowledge.save(path, _knowledge(contest=0.02), precision="float32")
    monkeypatch.setattr(shipped, "shipped_path", lambda: path)
    return path


def _started(policy: object) -> LearningTeamPolicy:
    assert isinstance(policy, LearningTeamPolicy)
    policy.start(MAP2008, [f"participant{i}" for i in range(1, 7)], np.random.default_rng(0))
    return policy


def test_learning_starts_from_the_shipped_tables_at_the_contest_rate(fake_shipped: Path) -> None:
    pol = _started(make_policy("learning"))
    assert pol.config.qtables == fake_shipped
    assert pol.config.epsilon.at(0) == pol.config.epsilon.at(10**6) == 0.02
    assert pol.tables()[0][3].any() and pol.trained_steps == 7000
    assert "grid side 70" in pol.tables_note and str(fake_shipped) in pol.tables_note
    given = make_policy("learning", {"epsilon_start": 0.4, "epsilon_end": 0.1})
    assert isinstance(given, LearningTeamPolicy)
    assert given.config.epsilon.start == 0.4  # a schedule given wins over the file's rate


def test_fresh_really_starts_empty(fake_shipped: Path) -> None:
    pol = _started(make_policy("learning", {"fresh": True}))
    assert pol.config.qtables is None
    assert not pol.tables()[0].any() and not pol.tables()[1].any()
    assert pol.trained_steps == 0
    assert pol.config.epsilon == LearningConfig().epsilon  # the learning schedule
    with pytest.raises(ConfigError, match=r"policy\.fresh: starts from empty tables"):
        make_policy("learning", {"fresh": True, "qtables": str(fake_shipped)})
    with pytest.raises(ConfigError, match=r"policy\.fresh: must be true or false"):
        make_policy("learning", {"fresh": "yes"})


def test_learning_is_the_contest_mode_and_learning_paper_the_paper_s_from_empty_tables(
    fake_shipped: Path,
) -> None:
    from herdteam.learning.config import PlayMode

    contest = _started(make_policy("learning"))
    assert contest.config.mode is PlayMode.CONTEST and contest.config.qtables == fake_shipped
    paper = _started(make_policy("learning-paper"))
    assert paper.config.mode is PlayMode.PAPER and paper.config.qtables is None
    assert not paper.tables()[0].any()  # the shipped tables are the contest's
    given = _started(make_policy("learning-paper", {"qtables": str(fake_shipped)}))
    assert given.config.qtables == fake_shipped and given.tables()[0][0].any()
    with pytest.raises(ConfigError, match="'learning-paper' plays the paper's mode"):
        make_policy("learning-paper", {"mode": "contest"})


def test_match_fresh_and_qtables_and_save_qtables(
    fake_shipped: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    base = ["match", "--steps", "3", "--json", "--no-record"]
    assert main(base) == 0
    tables = json.loads(capsys.readouterr().out)["tables"]
    assert tables["shipped"] and tables["visited_cells"] > 0
    assert main([*base, "--fresh"]) == 0
    tables = json.loads(capsys.readouterr().out)["tables"]
    assert not tables["shipped"] and tables["file"] is None
    assert "starting empty" in tables["note"]
    own = tmp_path / "own.npz"
    knowledge.save(own, _knowledge(contest=None))
    before = own.read_bytes()
    saved = tmp_path / "saved.npz"
    assert main([*base, "--qtables", str(own), "--save-qtables", str(saved)]) == 0
    tables = json.loads(capsys.readouterr().out)["tables"]
    assert tables["file"] == str(own) and not tables["shipped"]
    assert own.read_bytes() == before  # loaded, never written back
    again = knowledge.load(saved)
    assert again.trained_steps == 7000 + 3  # learning went on in the match
    assert again.provenance["command"] == "herdteam train --plan p"
    assert again.provenance[knowledge.PLAYED_TO] == 7000 + 3  # and says it played on
    assert main([*base, "--qtables", str(tmp_path / "none.npz")]) == 1
    assert "none.npz: no such Q-table file" in capsys.readouterr().err
