"""The learning team behind the TeamPolicy interface: the paper's framework as arrays.

Construct with a :class:`~herdteam.learning.config.LearningConfig`::

    policy = LearningTeamPolicy(LearningConfig(qtables=Path("q.npz"), save_qtables=Path("q.npz")))
    policy.start(sim_start, agent_names, rng)      # reads q.npz (at the first start)
    actions = policy.act(view, perceptions)         # every step
    policy.end(score)                               # keeps the tables, saves q.npz

Every step turns the perceptions into a :class:`~herdteam.learning.teamobs.TeamObservation`
(G = 1) and runs the team's step over its :class:`~herdteam.learning.teamstate.TeamState`
(:func:`herdteam.learning.core.paper_step`; the contest mode wraps it,
:mod:`herdteam.learning.contest`). The batched experiment runner runs the same step over
many games at once. The six PlayerAgent objects of :mod:`herdteam.learning.reference` are
the readable version of Algorithms 1-2, held to the same results by tests.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from herdteam import numerics
from herdteam.cowmodel import CowWeights
from herdteam.errors import QTableFileError
from herdteam.learning import knowledge as knowledge_io
from herdteam.learning import qtable_io
from herdteam.learning.behaviours import BEHAVIOURS
from herdteam.learning.config import LearningConfig, PlayMode
from herdteam.learning.contestplay import ContestPlay
from herdteam.learning.core import paper_step
from herdteam.learning.crews import crew_key
from herdteam.learning.knowledge import Knowledge, TableKey, TableSet, key_of
from herdteam.learning.mapper import N_MOVES
from herdteam.learning.teamobs import CowKeys, from_perceptions
from herdteam.learning.teamstate import TeamState, new_team, team_settings
from herdteam.policy import AgentNote
from herdteam.protocol.messages import ALL_DIRECTIONS, Direction, Perception, SimStart
from herdteam.tactics.corral import Corral
from herdteam.teamview import TeamView


class LearningTeamPolicy:
    """The paper's framework (Section 3) as a :class:`~herdteam.policy.TeamPolicy`."""

    name = "learning"

    def __init__(
        self,
        config: LearningConfig | None = None,
        weights: CowWeights | None = None,
        knowledge: Knowledge | None = None,
    ) -> None:
        self.config = config or LearningConfig()
        self.weights = weights or CowWeights()
        # The tables across simulations (in memory; config.qtables is read into it at the
        # first start). A trainer hands one in and reads it back after the game.
        self.knowledge = knowledge
        self.trained_steps = knowledge.trained_steps if knowledge else 0  # epsilon clock
        self.tables_note = ""  # what start() loaded, in words
        self.decision_seconds: list[float] = []
        self.record_timing = False
        self.agent_names: tuple[str, ...] = ()
        self.sim: SimStart | None = None
        self.team: TeamState | None = None
        self._keys = CowKeys()
        self._sight = 17
        self._contest: ContestPlay | None = None
        self._kept: set[TableKey] = set()  # state spaces played (and learnt on) here

    # --- lifecycle ------------------------------------------------------------------------

    def start(self, sim: SimStart, agents: Sequence[str], rng: np.random.Generator) -> None:
        cfg = self.config
        self.sim = sim
        self.agent_names = tuple(agents)
        self._sight = sim.line_of_sight or 17
        settings = team_settings(
            cfg,
            [Corral.of(sim)],
            sim.gsizex,
            sim.gsizey,
            sim.steps,
            self.weights,
            self._sight,
        )
        self.team = team = new_team(settings, len(agents), [rng])
        self._keys = CowKeys()
        self._load()
        team.trained[0] = self.trained_steps
        self._contest = None
        if cfg.mode is PlayMode.CONTEST:
            self._contest = ContestPlay(team, self.agent_names)
            assert self.knowledge is not None  # _load made it
            crews = self.knowledge.lookup(self._crew_key())
            if crews is not None:
                self._contest.load_crews(crews.q[0, 0], crews.m[0, 0])

    def end(self, score: int | None) -> None:
        """Keep the tables for the next simulation; save them where the config says."""
        if self.team is None:
            return
        self._keep()
        if self.config.save_qtables is not None:
            self.save(self.config.save_qtables)

    # --- one step -------------------------------------------------------------------------

    def act(self, view: TeamView, perceptions: Mapping[str, Perception]) -> dict[str, Direction]:
        t0 = time.perf_counter()
        team = self.team
        assert team is not None, "act() before start()"
        obs = from_perceptions(perceptions, self.agent_names, self._keys, self._sight)
        if self._contest is not None:
            moves = self._contest.step(view, obs)
        else:
            moves = paper_step(team, obs)
        self.trained_steps = int(team.trained[0])
        out = {
            name: ALL_DIRECTIONS[int(m)]
            for name, m, here in zip(self.agent_names, moves.tolist(), obs.present[0], strict=True)
            if here
        }
        if self.record_timing:
            self.decision_seconds.append(time.perf_counter() - t0)
        return out

    def notes(self) -> dict[str, AgentNote]:
        """What every agent was doing at the last step (for viewers and logs): its
        behaviour, its role, its target cell and its herd's cows."""
        team = self.team
        if team is None:
            return {}
        out: dict[str, AgentNote] = {}
        for i, name in enumerate(self.agent_names):
            b = int(team.behaviour[i])
            behaviour = BEHAVIOURS[b].name.lower() if b >= 0 else None
            herd: tuple[str, ...] = ()
            target: tuple[int, int] | None = None
            if b >= 0:
                keys = np.flatnonzero(team.pend_member[i]).tolist()
                herd = tuple(self._keys.ids[k] for k in keys if k < len(self._keys.ids))
                tx, ty = team.pend_target[i].tolist()
                target = (numerics.nearest_int(tx), numerics.nearest_int(ty))
            if self._contest is not None:
                role, walk_to = self._contest.role(name)
                target = target if b >= 0 else walk_to
            elif team.scouting[i]:
                role = "scouting"
            elif b >= 0:
                role = "herding"
            else:
                role = "exploring"
                tx, ty = team.explorers.target[i].tolist()
                target = (numerics.nearest_int(tx), numerics.nearest_int(ty))
            out[name] = AgentNote(behaviour, role, target, herd)
        return out

    # --- the tables -----------------------------------------------------------------------

    def tables(self) -> tuple[np.ndarray, np.ndarray]:
        """Every agent's Q-table and own-visit counts now: (N, B, S, A) each."""
        assert self.team is not None
        return self.team.q.agent_tables(0)

    def load_tables(self, q: np.ndarray, m: np.ndarray) -> None:
        """Start the running simulation from per-agent stacks (N, B, S, A) of Q and M (with
        transfer on, merged with Eq. 5 at once, as at a start from a file)."""
        assert self.team is not None
        self.team.q.load(
            0, np.asarray(q, np.float64), np.asarray(m, np.int64), self.config.transfer
        )

    def _meta(self) -> qtable_io.QTableMeta:
        assert self.team is not None
        s = self.team.settings
        return qtable_io.QTableMeta(
            qtable_io.FORMAT_VERSION,
            s.space.d,
            s.space.a,
            s.space.grid_side,
            s.width,
            s.height,
            tuple(b.name for b in BEHAVIOURS),
            N_MOVES,
            qtable_io.ACTION_FRAME,
            len(self.agent_names),
            self.trained_steps,
        )

    def _key(self) -> TableKey:
        assert self.team is not None
        return key_of(self._meta(), self.team.settings.space.size)

    def _crew_key(self) -> TableKey:
        return crew_key(self.config.d, self.config.a)

    def _load(self) -> bool:
        """Fill the tables from the knowledge (read from ``config.qtables`` at the first
        start); False if it has none for this simulation's state space."""
        team = self.team
        assert team is not None
        if self.knowledge is None:
            path = self.config.qtables
            # a file that fails to load leaves no knowledge: the next start fails too,
            # never playing on empty tables as if the file had been read
            self.knowledge = Knowledge() if path is None else knowledge_io.load(path)
            if path is not None:
                self.trained_steps = self.knowledge.trained_steps
        source = self.config.qtables or "in memory"
        found = self.knowledge.lookup(self._key(), source)
        if self._key() in self._kept:
            source = "the earlier simulations (in memory)"  # learnt on since the file
        if found is None:
            self.tables_note = f"no tables for {self._key().describe()}: starting empty"
            return False
        want = (len(self.agent_names), *team.q.shape)
        if found.q.shape != want:
            raise QTableFileError(
                f"Q-table file {source}: tables of shape {found.q.shape[1:]}, "
                f"expected {team.q.shape}"
            )
        team.q.load(0, found.q, found.m, self.config.transfer)
        self.tables_note = f"tables for {self._key().describe()} from {source}"
        return True

    def _keep(self) -> None:
        """The current tables into the knowledge, for the next simulation and for saving."""
        if self.knowledge is None:
            self.knowledge = Knowledge()
        q, m = self.tables()
        self.knowledge.put(self._key(), TableSet(q, m))
        self._kept.add(self._key())
        kept = self.knowledge.get(self._crew_key()) is not None
        if self._contest is not None and (self.config.contest.crews or kept):
            # a team without learnt crews writes no crew table (it would stay empty)
            crews = self._contest.crews
            self.knowledge.put(self._crew_key(), TableSet(crews.q[None, None], crews.m[None, None]))
        self.knowledge.trained_steps = self.trained_steps

    def save(self, path: Path) -> None:
        """Write the knowledge, with the current simulation's tables, to ``path``; a
        trained file's provenance says it learned on in play since."""
        self._keep()
        assert self.knowledge is not None
        if self.knowledge.provenance:
            self.knowledge.provenance[knowledge_io.PLAYED_TO] = self.trained_steps
        knowledge_io.save(Path(path), self.knowledge)  # the CLI checked the path before the game
