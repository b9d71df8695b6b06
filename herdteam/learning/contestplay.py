"""The contest team's step: the paper's core (:mod:`herdteam.learning.core`) inside the
contest layer (:class:`~herdteam.learning.contest.ContestLayer`), by composition.

Per step the layer plans (herds ranked, agents assigned, each herd's local goal, the
agents' slots, guards against intruders); the agents it engages on a herd in sight play
the paper's part on it through the core's own functions: behaviour, state, Q-table
action, learning and Eq. 5, with the herd's local goal as the target and the distance to
the agent's slot as the shaping potential; every agent's move then comes from the
model-predictive mapper (:func:`~herdteam.learning.contestmap.contest_moves`), where an
engaged agent's Q-table action gives its intent and the others walk to their targets.
The layer needs the team's map as a :class:`~herdteam.teamview.TeamView`, so a contest
team plays one game per state (G = 1): live play and training.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import numpy.typing as npt

from herdteam import numerics
from herdteam.cowmodel import BoardSight, SightKernel
from herdteam.learning import core, decide
from herdteam.learning.contest import Assignment, ContestLayer, CrewPicker
from herdteam.learning.contestmap import Intent, contest_moves
from herdteam.learning.crews import (
    EXPLORE_PERIOD,
    CrewChoice,
    CrewTable,
    HerdScene,
    crew_state,
)
from herdteam.learning.herds import Herds
from herdteam.learning.mapper import N_MOVES
from herdteam.learning.teammap import StepBoard
from herdteam.learning.teamobs import TeamObservation
from herdteam.learning.teamstate import TeamState
from herdteam.protocol.messages import ALL_DIRECTIONS
from herdteam.tactics.herd import Herd, cluster_labels
from herdteam.tactics.push import CodeBoard
from herdteam.teamview import TeamView

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
_INDEX = {d: i for i, d in enumerate(ALL_DIRECTIONS)}
PLAN_MEMORY = 60  # steps a cow seen outside the corral stays in the team's plan


class GameBoard:
    """One game's block of the step board, as the push predictor reads a board."""

    def __init__(self, board: StepBoard, game: int) -> None:
        self._board, self._game = board, game
        self.codes = board.game_codes(game)
        self.pad = board.pad

    @property
    def kernel(self) -> SightKernel:
        return self._board.kernel

    @property
    def sight(self) -> BoardSight:
        return self._board.sight

    def coefficients(self, positions: IntArray) -> FloatArray:
        games = np.full(len(positions), self._game, dtype=np.int64)
        return self._board.coefficients(games, np.asarray(positions, dtype=np.int64))


class ContestPlay:
    """The contest mode's step over a one-game TeamState (see the module text)."""

    def __init__(self, state: TeamState, names: Sequence[str]) -> None:
        if state.games != 1:
            raise ValueError("the contest layer plays one game per team state")
        s = state.settings
        self.state = state
        self.names = tuple(names)
        self.layer = ContestLayer(
            s.config, s.corrals[0], s.width, s.height, s.weights, names, s.total_steps
        )
        cfg = s.config
        # the crews' own generator (the tie order and the exploring crews): the step's
        # draws from the game's generator stay as they were
        self._crew_rng = state.rngs[0].spawn(1)[0]
        self.crews = CrewTable(None, None, self._crew_rng, cfg.contest.crew_cost, cfg.learn)

    def load_crews(self, q: FloatArray, m: IntArray) -> None:
        """Start from a crew table (``N_STATES`` x ``N_CREWS`` values and visits)."""
        self.crews = CrewTable(q, m, self._crew_rng, self.crews.cost, self.crews.learn)

    def role(self, name: str) -> tuple[str, tuple[int, int] | None]:
        """An agent's role in the last step's plan and the cell it was sent to."""
        a = self.layer.assignments.get(name)
        if a is None:
            return "idle", None
        target = (numerics.nearest_int(a.target[0]), numerics.nearest_int(a.target[1]))
        if a.guard:
            return "guarding", target
        if a.herd is None:
            return "exploring", target
        return ("herding" if a.engaged else "walking"), target

    def step(self, view: TeamView, obs: TeamObservation) -> IntArray:
        """One decision: a move (index into ``ALL_DIRECTIONS``) per agent."""
        state = self.state
        s = state.settings
        state.step += 1
        f = core.facts(state, obs)
        moves = np.zeros(len(f.pos), dtype=np.int64)
        if state.step <= 1:
            moves[f.present] = decide.random_index(f.draw[f.present, 2], N_MOVES)
        elif state.step < s.total_steps:
            moves = self._decide(view, f)
        core._end_step(state, f)
        return moves

    def _decide(self, view: TeamView, f: core.StepFacts) -> IntArray:
        state, layer = self.state, self.layer
        cfg = state.settings.config
        obs = f.obs
        seen = obs.team_cows()[0]
        keys = np.flatnonzero(seen)
        layer.begin(view, keys, obs.cow_xy[0, keys], _enemy_corral_cells(obs))
        found = layer.entrances(view)
        if found is not None:
            state.entrances.set(0, found)  # the coordinator tells every agent
        out_keys, out_cells = self._known_cows(f)
        labels = cluster_labels(out_cells, cfg.cluster_threshold)
        ranked = layer.rank_herds(out_keys, out_cells, labels, view.enemies)
        present = np.flatnonzero(f.present)
        positions = {self.names[i]: (int(f.pos[i, 0]), int(f.pos[i, 1])) for i in present}
        cells = state.maps.cow_xy[0]  # every cow's last known cell
        self.crews.settle(state.step, cells, layer.potential.values)
        choices: list[CrewChoice] = []
        picker = self._crew_picker(f, choices) if cfg.contest.crews else None
        plan = layer.assign(view, ranked, positions, self._held_cows(), picker)
        self.crews.record(state.step, choices, cells)
        herds, goal, slot = self._herds(plan, f)
        work = herds.has & f.present
        _, zone_b = core.targets(state, f.game, herds.gcm)
        agent = f.pos.astype(np.float64)
        if cfg.shaping:
            d = agent - slot
            potential = -numerics.hypot_np(d[:, 0], d[:, 1])
        else:
            potential = np.zeros(len(agent))
        decided = core.classify(state, f, herds, work, goal, zone_b, potential)
        progress = self._progress(f) if cfg.learn else None
        update = core.learning_update(state, f, decided, work, f.present, progress)
        rows = core.plan_rows(state, f, decided, update)
        decided.action[:] = np.where(work, core.select(state, f, rows, decided, herds), 0)
        core.apply_update(state, update)
        core.remember(state, decided, herds, work, goal)
        return self._moves(view, f, plan, decided, work)

    def _crew_picker(self, f: core.StepFacts, choices: list[CrewChoice]) -> CrewPicker:
        """The layer's crew choice from the table, each choice kept in ``choices``."""
        crews, leaks = self.crews, self.layer.leaks
        if (self.state.step - 2) % EXPLORE_PERIOD == 0:  # the layer's first step is 2
            crews.explore(self._crew_rng, float(f.epsilon[0]))

        def pick(herd: Herd, scene: HerdScene) -> int:
            s = crew_state(herd.size, scene, leaks)
            crew = crews.choose(s, scene.free)
            assert herd.keys is not None
            choices.append(CrewChoice(s, crew, herd.keys))
            return crew

        return pick

    def _known_cows(self, f: core.StepFacts) -> tuple[IntArray, IntArray]:
        """The cows the plan works with: those the team sees outside its corral now, and
        those it saw there in the last ``PLAN_MEMORY`` steps (at their last cells) and
        has not seen leave: a herd out of sight is still a herd to walk to. Where the
        corral leaks (the layer's ``settle_depth``), its shallow cows too, seen now or
        remembered there: left alone they walk out."""
        maps = self.state.maps
        seen_now = f.obs.team_cows()[0]
        known = maps.remembered(PLAN_MEMORY)[0] & ~seen_now
        xy = maps.cow_xy[0]
        inside = self.state.settings.corrals[0].holds(xy)
        shallow_now = self._shallow(f.obs.cow_xy[0], seen_now & ~f.outside[0])
        shallow_then = self._shallow(xy, known & inside)
        keys = np.flatnonzero(f.outside[0] | (known & ~inside) | shallow_now | shallow_then)
        now = f.outside[0] | shallow_now
        cells = np.where(now[keys, None], f.obs.cow_xy[0, keys], xy[keys])
        return keys, cells

    def _held_cows(self) -> IntArray:
        """The cells of the cows the team sees in its corral now or last saw there (and
        has not seen leave), however long ago."""
        maps = self.state.maps
        xy = maps.cow_xy[0]
        return xy[(maps.cow_step[0] >= 0) & self.state.settings.corrals[0].holds(xy)]

    def _shallow(self, xy: IntArray, cows: BoolArray) -> BoolArray:
        """Which of ``cows`` (at cells ``xy``) stand in the own corral less than the
        layer's settle depth deep (``ContestConfig.settle_depth`` where the corral leaks,
        else 0)."""
        settle = self.layer.settle_depth
        if settle <= 0 or not cows.any():
            return np.zeros_like(cows)
        pot = self.layer.potential
        w, h = pot.inside.shape
        x, y = np.clip(xy[:, 0], 0, w - 1), np.clip(xy[:, 1], 0, h - 1)
        return cows & pot.inside[x, y] & (pot.depth[x, y] < settle)

    def _herds(
        self, plan: Mapping[str, Assignment], f: core.StepFacts
    ) -> tuple[Herds, FloatArray, FloatArray]:
        """The engaged agents' herds as the core reads them (agents engaged on one herd
        form its group, led by the lowest-numbered), their local goals and slots."""
        layer, state = self.layer, self.state
        k, c = len(f.pos), state.cows
        member = np.zeros((k, c), dtype=np.bool_)
        label = np.full(k, -1, dtype=np.int64)
        goal = np.zeros((k, 2))
        slot = f.pos.astype(np.float64).copy()
        gcm = np.zeros((k, 2))
        radius = np.zeros(k)
        count = np.zeros(k, dtype=np.int64)
        for i, name in enumerate(self.names):
            a = layer.assignments.get(name)
            if a is None or a.herd is None or not a.engaged:
                continue
            hp = layer.herds[a.herd]
            assert hp.herd.keys is not None
            member[i, hp.herd.keys] = True
            label[i] = a.herd
            goal[i] = hp.goal
            slot[i] = a.target
            # the plan's cells (a remembered cow's last one), not this step's sightings
            gcm[i], radius[i], count[i] = hp.herd.gcm, hp.herd.radius, hp.herd.size
        has = label >= 0
        same = (label[:, None] == label[None, :]) & has[:, None] & has[None, :]
        leader = np.where(has, np.argmax(same, axis=1), np.arange(k))
        size = np.where(has, same.sum(axis=1), 0)
        return Herds(member, has, label, leader, size, gcm, radius, count), goal, slot

    def _progress(self, f: core.StepFacts) -> core.ProgressFn:
        state, layer = self.state, self.layer
        seen = f.obs.team_cows()[0]

        def progress(rows: IntArray) -> tuple[FloatArray, FloatArray]:
            member = state.pend_member[rows]
            return layer.herd_progress(member, state.prev_cow_xy[0], f.obs.cow_xy[0], seen)

        return progress

    def _moves(
        self,
        view: TeamView,
        f: core.StepFacts,
        plan: Mapping[str, Assignment],
        decided: core.HerdPlan,
        work: BoolArray,
    ) -> IntArray:
        """Every agent's move through the model-predictive mapper."""
        layer, state = self.layer, self.state
        weight = state.settings.config.contest.intent
        offset = state.settings.config.contest.offset
        ideal = decide.world_heading(decided.action, decided.forward, decided.inward)
        intents: dict[str, Intent] = {}
        positions: dict[str, tuple[int, int]] = {}
        for i, name in enumerate(self.names):
            if not f.present[i]:
                continue
            pos = (int(f.pos[i, 0]), int(f.pos[i, 1]))
            positions[name] = pos
            if work[i]:
                # the slot in the herd's formation, moved by the Q-table's relative
                # action (skip: the slot itself)
                sx, sy = layer.assignments[name].target
                intents[name] = Intent(
                    (sx + offset * ideal[i, 0], sy + offset * ideal[i, 1]), weight
                )
            else:
                target = layer.assignments[name].target
                intents[name] = layer.walk_intent(name, pos, target, view)
        board: CodeBoard = GameBoard(state.board, 0)
        scene = layer.scene(board, view.enemies)
        roam = frozenset(n for n in intents if layer.roams(n, positions[n]))
        chosen = contest_moves(list(intents), positions, intents, scene, roam)
        moves = np.zeros(len(f.pos), dtype=np.int64)
        for i, name in enumerate(self.names):
            if name in chosen:
                moves[i] = _INDEX[chosen[name]]
        return moves


def _enemy_corral_cells(obs: TeamObservation) -> tuple[IntArray, IntArray]:
    """Absolute cells of the opponent's corral some agent of game 0 sees."""
    if obs.enemy_corral is None:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    r = obs.sight // 2
    n, i, j = np.nonzero(obs.enemy_corral[0] & obs.present[0][:, None, None])
    return obs.pos[0, n, 0] - r + i, obs.pos[0, n, 1] - r + j
