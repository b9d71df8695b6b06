"""The learning team: six player agents and a coordinator behind the TeamPolicy interface.

Construct with a :class:`~herdteam.learning.config.LearningConfig`::

    policy = ReferenceTeamPolicy(LearningConfig(qtables=Path("q.npz"), save_qtables=Path("q.npz")))
    policy.start(sim_start, agent_names, rng)      # reads q.npz (at the first start)
    actions = policy.act(view, perceptions)         # every step
    policy.end(score)                               # keeps the tables, saves q.npz

One step of :meth:`ReferenceTeamPolicy.act`, message by message:

1. every player analyses its perception (step 1: sends its coordinate, Algorithm 2 l. 9);
   the bus delivers (Algorithm 1: closer chosen, the closer agent told);
2. herd detection; cooperation between allies in sight that push the same herd: each
   joiner sends one JOIN to its group's leader (the flag stops duplicates), the leader
   aggregates and answers each member once: O(M) messages for M cooperating agents;
3. every player decides (behaviour, state, Q update of the previous step, action);
4. every player reports its changed Q-table cells; when all have, the coordinator merges
   them with Eq. 5 and sends the merged cells back (transfer on only).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt

from herdteam.cowmodel import CowWeights
from herdteam.errors import ConfigError, QTableFileError
from herdteam.learning import knowledge as knowledge_io
from herdteam.learning import qtable_io
from herdteam.learning.actionmap import N_ACTIONS, CowBoard, MapRequest, map_actions
from herdteam.learning.behaviours import BEHAVIOURS
from herdteam.learning.config import LearningConfig, PlayMode, RewardKind
from herdteam.learning.context import Settings, StepContext
from herdteam.learning.coordinator import ConflictManager, Coordinator, KnowledgeTransferUnit
from herdteam.learning.knowledge import Knowledge, TableKey, TableSet, key_of
from herdteam.learning.messages import COORDINATOR, AnyMessage, MessageBus
from herdteam.learning.player import PlayerAgent
from herdteam.learning.qlearning import QTables
from herdteam.learning.state import state_space_for
from herdteam.protocol.messages import Direction, Perception, SimStart
from herdteam.tactics.corral import Corral, provisional_entrances
from herdteam.tactics.herd import herds_overlap
from herdteam.teamview import TeamView


class ReferenceTeamPolicy:
    """The paper's framework (Section 3) as six PlayerAgent objects and a coordinator on a
    message bus: the readable reference of Algorithms 1-2 (docs/paper-map.md). Play and
    the experiments run :class:`herdteam.learning.team.LearningTeamPolicy`, the same
    framework as arrays; tests/test_learning_arrays.py holds the two to the same results."""

    name = "learning"

    # Set by start() for each simulation (they need its SimStart).
    sim: SimStart
    settings: Settings
    coordinator: Coordinator
    _board: CowBoard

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
        self._started = False
        # the state of the running simulation, made afresh by start()
        self.agent_names: tuple[str, ...] = ()
        self.rng = np.random.default_rng(0)
        self.bus = MessageBus()
        self.players: list[PlayerAgent] = []
        self.transfer_unit: KnowledgeTransferUnit | None = None
        self._handlers: dict[str, Callable[[AnyMessage], None]] = {}
        self._by_name: dict[str, PlayerAgent] = {}
        self.step = 0
        self._score = 0
        self._cow_key: dict[str, int] = {}  # every cow id seen -> a stable integer key

    # --- lifecycle ------------------------------------------------------------------------

    def start(self, sim: SimStart, agents: Sequence[str], rng: np.random.Generator) -> None:
        cfg = self.config
        self.sim = sim
        self.agent_names = tuple(agents)
        self.rng = rng
        space = state_space_for(cfg.d, cfg.a, sim.gsizex, sim.gsizey)
        corral = Corral.of(sim)
        los = sim.line_of_sight or 17
        self.settings = Settings(
            cfg, space, corral, sim.gsizex, sim.gsizey, los // 2, sim.steps, self.weights
        )
        shape = (len(BEHAVIOURS), space.size, N_ACTIONS)
        self.bus = MessageBus()
        tables = [QTables(*shape) for _ in self.agent_names]
        loaded = self._load(tables)
        provisional = provisional_entrances(corral)
        self.players = [
            PlayerAgent(name, i, self.bus, tables[i], provisional)
            for i, name in enumerate(self.agent_names)
        ]
        self.transfer_unit = None
        if cfg.transfer:
            cm = ConflictManager(len(self.players), shape, cfg.transfer_gate)
            self.transfer_unit = KnowledgeTransferUnit(cm, self.bus, self.agent_names)
            if loaded:
                merged = cm.load(np.stack([t.q for t in tables]), np.stack([t.m for t in tables]))
                for t in tables:
                    t.assign(
                        merged.behaviours,
                        merged.states,
                        merged.actions,
                        merged.values,
                        gate=merged.gate,
                    )
        self.coordinator = Coordinator(
            self.agent_names, corral.center, self.bus, self.transfer_unit
        )
        self._handlers = {p.name: p.get_message for p in self.players}
        self._handlers[COORDINATOR] = self.coordinator.receive
        self._by_name = {p.name: p for p in self.players}
        self.step = 0
        self._score = 0
        self._cow_key = {}
        self._board = CowBoard(self.weights, sim.gsizex, sim.gsizey)
        if cfg.mode is PlayMode.CONTEST:
            raise ConfigError(
                "the reference team plays the paper's system only (mode paper); the contest "
                "team is herdteam.learning.team.LearningTeamPolicy"
            )
        self._started = True

    def end(self, score: int | None) -> None:
        """Keep the tables for the next simulation; save them where the config says."""
        if not self._started:
            return
        self._keep()
        if self.config.save_qtables is not None:
            self.save(self.config.save_qtables)

    # --- Q-table files -------------------------------------------------------------------

    def _meta(self) -> qtable_io.QTableMeta:
        s = self.settings
        return qtable_io.QTableMeta(
            qtable_io.FORMAT_VERSION,
            s.space.d,
            s.space.a,
            s.space.grid_side,
            s.width,
            s.height,
            tuple(b.name for b in BEHAVIOURS),
            N_ACTIONS,
            qtable_io.ACTION_FRAME,
            len(self.agent_names),
            self.trained_steps,
        )

    def _key(self) -> TableKey:
        return key_of(self._meta(), self.settings.space.size)

    def _load(self, tables: list[QTables]) -> bool:
        """Fill ``tables`` from the knowledge (read from ``config.qtables`` at the first
        start); False if it has none for this simulation's state space."""
        if self.knowledge is None:
            path = self.config.qtables
            # a file that fails to load leaves no knowledge: the next start fails too,
            # never playing on empty tables as if the file had been read
            self.knowledge = Knowledge() if path is None else knowledge_io.load(path)
            if path is not None:
                self.trained_steps = self.knowledge.trained_steps
        source = self.config.qtables or "in memory"
        found = self.knowledge.lookup(self._key(), source)
        if found is None:
            self.tables_note = f"no tables for {self._key().describe()}: starting empty"
            return False
        if found.q.shape[1:] != tables[0].q.shape or found.q.shape[0] != len(tables):
            raise QTableFileError(
                f"Q-table file {source}: tables of shape {found.q.shape[1:]}, "
                f"expected {tables[0].q.shape}"
            )
        for i, t in enumerate(tables):
            t.q[...] = found.q[i]
            t.m[...] = found.m[i]
        self.tables_note = f"tables for {self._key().describe()} from {source}"
        return True

    def _keep(self) -> None:
        """The current tables into the knowledge, for the next simulation and for saving."""
        if self.knowledge is None:
            self.knowledge = Knowledge()
        q = np.stack([p.q.q for p in self.players])
        m = np.stack([p.q.m for p in self.players])
        self.knowledge.put(self._key(), TableSet(q, m))
        self.knowledge.trained_steps = self.trained_steps

    def save(self, path: Path) -> None:
        """Write the knowledge, with the current simulation's tables, to ``path``; a
        trained file's provenance says it learned on in play since."""
        self._keep()
        assert self.knowledge is not None
        if self.knowledge.provenance:
            self.knowledge.provenance[knowledge_io.PLAYED_TO] = self.trained_steps
        knowledge_io.save(Path(path), self.knowledge)  # the CLI checked the path before the game

    # --- one step ---------------------------------------------------------------------------

    def act(self, view: TeamView, perceptions: Mapping[str, Perception]) -> dict[str, Direction]:
        t0 = time.perf_counter()
        self.step += 1
        ctx = self._context(view, perceptions)
        present = [p for p in self.players if p.name in perceptions]
        for p in present:
            p.perceive(ctx, perceptions[p.name])
        self.bus.deliver(self._handlers)
        for p in present:
            p.detect(ctx)
        self._cooperate(present, ctx)
        ctx.herd_holders = [p.pos for p in present if p.herd is not None]
        decisions = {p.name: p.decide(ctx) for p in present}
        actions = self._map(decisions, ctx)  # type: ignore[arg-type]
        self.bus.deliver(self._handlers)  # entrances found this step
        if self.config.transfer:
            for p in self.players:
                p.report()
            self.bus.deliver(self._handlers)
        else:
            for p in self.players:
                p.changed = []
        # The epsilon clock runs whether or not the tables learn, so a frozen team explores
        # exactly as much as a learning one (the "learning off" control of the tests).
        self.trained_steps += 1
        if self.record_timing:
            self.decision_seconds.append(time.perf_counter() - t0)
        return actions

    def _map(
        self, decisions: Mapping[str, Direction | MapRequest], ctx: StepContext
    ) -> dict[str, Direction]:
        """Algorithm 2 line 28 for every agent with a Q-table action, in one batch."""
        requests = [(n, d) for n, d in decisions.items() if isinstance(d, MapRequest)]
        actions = {n: d for n, d in decisions.items() if isinstance(d, Direction)}
        if requests:
            mapped = map_actions([r for _, r in requests], ctx.cow_board(), self.weights)
            actions.update({n: m for (n, _), m in zip(requests, mapped, strict=True)})
        return actions

    def _context(self, view: TeamView, perceptions: Mapping[str, Perception]) -> StepContext:
        cfg = self.config
        score = max((p.score for p in perceptions.values()), default=self._score)
        c = self.settings.corral
        x0, y0, x1, y1 = c.x0, c.y0, c.x1, c.y1
        cows: dict[str, tuple[int, int]] = {}  # outside the corral, first sighting's order
        row_of: dict[str, int] = {}  # cow id -> its index in ``cows``
        # every sighting's cell, and the cells of ``cows``, as flat coordinate lists
        # (numpy makes arrays from flat lists fast, from lists of pairs slowly)
        seen_x: list[int] = []
        seen_y: list[int] = []
        out_x: list[int] = []
        out_y: list[int] = []
        keymap = self._cow_key
        out_keys: list[int] = []
        # Per agent, the rows of ``cows`` it sees (its herd detector's input, in its
        # perception's order); ``inside``: the cows each agent saw inside the corral.
        visible: dict[str, list[int]] = {}
        inside: dict[str, list[str]] = {}
        for name, p in perceptions.items():
            rows = visible[name] = []
            seen = p.cows
            if not seen:
                continue
            _, xs, ys = zip(*seen, strict=True)  # one pass for both columns
            seen_x.extend(xs)
            seen_y.extend(ys)
            for cow_id, x, y in seen:
                row = row_of.get(cow_id)
                if row is None:  # the cow's first sighting outside this step, or inside
                    k = keymap.get(cow_id)
                    if k is None:
                        k = keymap[cow_id] = len(keymap)
                    if x0 <= x <= x1 and y0 <= y <= y1:
                        inside.setdefault(name, []).append(cow_id)
                        continue
                    row = row_of[cow_id] = len(cows)
                    cows[cow_id] = (x, y)
                    out_keys.append(k)
                    out_x.append(x)
                    out_y.append(y)
                rows.append(row)
        for name, ids in inside.items():
            # A cow one agent sees in the corral may be outside in another's later view
            # (not on a consistent server): the detector takes every id seen outside.
            if any(i in row_of for i in ids):
                visible[name] = [row_of[c[0]] for c in perceptions[name].cows if c[0] in row_of]
        keys = np.array(out_keys, dtype=np.int64)
        out_cells = _cells(out_x, out_y)
        now = np.full((len(keymap), 2), np.nan)
        if len(keys):
            now[keys] = out_cells
        # Estimate of the team's cows: every distinct id ever seen (corral ones included).
        total = cfg.total_cows or max(1, len(keymap), score)
        if cfg.reward is RewardKind.GAIN:
            reward = 100.0 * (score - self._score) / total
        else:
            reward = 100.0 * score / total
        self._score = score
        agent_x = [p.position[0] for p in perceptions.values()]
        agent_y = [p.position[1] for p in perceptions.values()]
        agent_x.extend([e[0] for e in view.enemies])
        agent_y.extend([e[1] for e in view.enemies])
        epsilon = cfg.epsilon.at(self.trained_steps)
        return StepContext(
            settings=self.settings,
            step=self.step,
            view=view,
            rng=self.rng,
            cow_cells=_cells(seen_x, seen_y),
            agent_cells=_cells(agent_x, agent_y),
            reward=reward,
            epsilon=epsilon,
            cows=cows,
            board=self._board,
            reward_unit=100.0 / total,
            cow_keys=keys,
            cow_now=now,
            visible=visible,
            cow_positions=out_cells,
            positions={name: p.position for name, p in perceptions.items()},
        )

    def _cooperate(self, present: list[PlayerAgent], ctx: StepContext) -> None:
        """Form groups of allies in sight that push the same herd; one JOIN per joiner."""
        holders = [p for p in present if p.herd is not None]
        if len(holders) < 2:
            return
        leader = {p.name: p for p in holders}
        r = ctx.settings.sight_radius
        thr = ctx.settings.config.cluster_threshold

        def find(p: PlayerAgent) -> PlayerAgent:
            while leader[p.name] is not p:
                p = leader[p.name]
            return p

        for i, a in enumerate(holders):
            for b in holders[i + 1 :]:
                if max(abs(a.pos[0] - b.pos[0]), abs(a.pos[1] - b.pos[1])) > r:
                    continue
                assert a.herd is not None and b.herd is not None
                if not herds_overlap(a.herd, b.herd, thr):
                    continue
                ra, rb = find(a), find(b)
                if ra is not rb:
                    lo, hi = (ra, rb) if ra.index < rb.index else (rb, ra)
                    leader[hi.name] = lo
        roots = set()
        for p in holders:
            root = find(p)
            if root is not p:
                p.join(root.name)
                roots.add(root.name)
        if not roots:
            return
        self.bus.deliver(self._handlers)
        for name in sorted(roots):
            self._by_name[name].publish_group()
        self.bus.deliver(self._handlers)


def _cells(xs: list[int], ys: list[int]) -> npt.NDArray[np.int64]:
    """(n, 2) int64 cells from two coordinate lists."""
    out = np.empty((len(xs), 2), dtype=np.int64)
    out[:, 0] = xs
    out[:, 1] = ys
    return out
