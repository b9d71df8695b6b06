"""One step of the paper's learning team (Section 3, Algorithms 1-2) over a TeamState.

The step reads a :class:`~herdteam.learning.teamobs.TeamObservation` and returns a move
per agent, for G games at once; docs/paper-map.md maps every line of Algorithms 1-2 to its
place here. In order:

1. the pooled map and the step's cow board (:mod:`herdteam.learning.teammap`); the team's
   reward; one draw per agent from each game's generator;
2. step 1: every agent's coordinate to the coordinator, which picks the agent closest to
   the corral's middle to scout (Algorithm 1 lines 3-9);
3. herds and cooperation groups (:mod:`herdteam.learning.herds`);
4. per agent: at step 1 a random action, at the last step skip; the scout walks its lap
   and reports the entrances (lines 12-18); an agent without a herd explores; an agent
   with a herd takes the nearest entrance as its target, its zone, behaviour and state
   (Eq. 3/4), and its relative action (epsilon-greedy with the heuristics, lines 21-28);
5. the Q-learning step of every agent's previous (behaviour, state, action) with its
   reward (line 23), then the count-weighted merge of Eq. 5 (Algorithm 1 lines 15-20)
   inside :class:`~herdteam.learning.qstore.QStore`;
6. the relative actions mapped to compass moves in one batch (:mod:`~.mapper`).

An agent's greedy choice sees its own update of this step but not its allies' (they
arrive with the coordinator's merge at the end of the step), as in the reference
(:mod:`herdteam.learning.player`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from herdteam import kernels, numerics
from herdteam.learning import decide
from herdteam.learning.config import CreditKind, RewardKind
from herdteam.learning.decide import FOLLOWING, TRANSFERRING
from herdteam.learning.herds import Herds, team_herds
from herdteam.learning.heuristics import STANDOFF
from herdteam.learning.mapper import N_MOVES, map_moves
from herdteam.learning.player import PUSH_GAP
from herdteam.learning.qstore import Cells
from herdteam.learning.roam import blocked_in
from herdteam.learning.teamobs import TeamObservation
from herdteam.learning.teamstate import TeamState, draws
from herdteam.protocol.messages import ALL_DIRECTIONS
from herdteam.tactics.corral import EntranceScout

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

SKIP = 0
ALL_INDEX = {d: i for i, d in enumerate(ALL_DIRECTIONS)}


@dataclass(frozen=True, slots=True, eq=False)
class StepFacts:
    """What the decisions of one step read (shared by the paper's step and the contest
    layer's): the observation flattened to agent rows, the herds, the rewards."""

    obs: TeamObservation
    game: IntArray  # (K,) each row's game
    pos: IntArray  # (K, 2)
    present: BoolArray  # (K,)
    visible: BoolArray  # (G, N, C) cows each agent sees outside its corral
    outside: BoolArray  # (G, C) the team sees the cow outside its corral now
    reward: FloatArray  # (G,) the team's reward (RewardKind)
    unit: FloatArray  # (G,) 100 / total cows: one captured cow's reward
    epsilon: FloatArray  # (G,)
    draw: FloatArray  # (K, DRAWS)


def facts(state: TeamState, obs: TeamObservation) -> StepFacts:
    """Fold the observation into the state's maps and board; the step's facts."""
    s = state.settings
    state.ensure_cows(obs.cows)
    state.maps.update(obs)
    g_n, n_n = obs.pos.shape[:2]
    team = obs.team_cows()
    sg, sc = np.nonzero(team)
    cows = (sg, obs.cow_xy[sg, sc, 0], obs.cow_xy[sg, sc, 1])
    ag, an = np.nonzero(obs.present)
    eg, ee = np.nonzero(obs.enemy_seen)
    agents = (
        np.concatenate([ag, eg]),
        np.concatenate([obs.pos[ag, an, 0], obs.enemy_xy[eg, ee, 0]]),
        np.concatenate([obs.pos[ag, an, 1], obs.enemy_xy[eg, ee, 1]]),
    )
    state.board.update(state.maps.obstacles, cows, agents)
    c = s.corral_array()
    xy = obs.cow_xy
    inside = (
        (xy[:, :, 0] >= c[:, None, 0])
        & (xy[:, :, 0] <= c[:, None, 2])
        & (xy[:, :, 1] >= c[:, None, 1])
        & (xy[:, :, 1] <= c[:, None, 3])
    )
    visible = obs.cow_seen & ~inside[:, None, :] & obs.present[:, :, None]
    # the team's cows: the runner's count, else every distinct cow ever seen
    seen_ever = np.maximum(1, np.maximum(state.maps.ever.sum(axis=1), obs.score))
    total = np.where(s.total_cows > 0, s.total_cows, seen_ever)
    unit = 100.0 / total
    if s.config.reward is RewardKind.GAIN:
        reward = unit * (obs.score - state.score)
    else:
        reward = unit * obs.score
    state.score = obs.score.copy()
    eps = np.array([s.config.epsilon.at(int(t)) for t in state.trained])
    return StepFacts(
        obs,
        np.repeat(np.arange(g_n), n_n),
        obs.pos.reshape(-1, 2),
        obs.present.reshape(-1),
        visible,
        team & ~inside,
        reward,
        unit,
        eps,
        draws(state),
    )


def choose_scouts(state: TeamState, f: StepFacts) -> None:
    """Algorithm 1 lines 3-9 at step 1: the agent closest to the corral's middle scouts
    (the first of equally close ones)."""
    n = state.agents
    for g, corral in enumerate(state.settings.corrals):
        rows = np.flatnonzero(f.present[g * n : (g + 1) * n])
        if not len(rows):
            continue
        d = [numerics.fixed_dist(tuple(f.pos[g * n + i]), corral.center) for i in rows.tolist()]
        state.scouting[g * n + int(rows[int(np.argmin(d))])] = True


def paper_step(state: TeamState, obs: TeamObservation) -> IntArray:
    """One decision of the paper's team: a move (index into ``ALL_DIRECTIONS``) per agent
    row (K,); rows without a perception get skip and change nothing."""
    s = state.settings
    cfg = s.config
    state.step += 1
    step = state.step
    f = facts(state, obs)
    if step == 1:
        choose_scouts(state, f)
    moves = np.zeros(len(f.pos), dtype=np.int64)
    if step <= 1:  # line 5: the first step only reports coordinates
        moves[f.present] = decide.random_index(f.draw[f.present, 2], N_MOVES)
        _end_step(state, f)
        return moves
    if step >= s.total_steps:  # line 11
        _end_step(state, f)
        return moves
    able = f.present & ~state.scouting
    herds = team_herds(
        f.visible,
        obs.cow_xy,
        obs.pos,
        able.reshape(obs.pos.shape[:2]),
        cfg.cluster_threshold,
        s.width,
        True,
        s.sight_radius,
    )
    work = able & herds.has
    roam = able & ~herds.has
    scout = f.present & state.scouting
    target, zone_b = targets(state, f.game, herds.gcm)
    agent = f.pos.astype(np.float64)
    potential = (
        push_potentials(agent, herds.gcm, herds.radius, target)
        if cfg.shaping
        else np.zeros(len(agent))
    )
    plan = classify(state, f, herds, work, target, zone_b, potential)
    update = learning_update(state, f, plan, work, f.present & (work | roam | scout))
    rows = plan_rows(state, f, plan, update)
    plan.action[:] = np.where(work, select(state, f, rows, plan, herds), 0)
    apply_update(state, update)
    remember(state, plan, herds, work, target)
    moves[work] = mapped_moves(state, f, herds, plan, work, target)
    holders = herds.has & f.present
    rows_r = np.flatnonzero(roam)
    moves[rows_r] = state.explorers.actions(
        rows_r,
        state.agents,
        f.pos[rows_r],
        state.maps,
        state.board,
        s.corral_array(),
        (f.game[holders], f.pos[holders]),
        f.draw[rows_r, 2],
    )
    for row in np.flatnonzero(scout).tolist():
        moves[row] = scout_move(state, f, row)
    _end_step(state, f)
    return moves


def _end_step(state: TeamState, f: StepFacts) -> None:
    """The epsilon clock runs whether or not the tables learn (a frozen team explores as
    much as a learning one), and the cows' cells are kept for the next step's progress."""
    state.trained += 1
    sg, sc = np.nonzero(f.outside)
    state.prev_cow_xy[sg, sc] = f.obs.cow_xy[sg, sc]


def targets(state: TeamState, game: IntArray, gcm: FloatArray) -> tuple[FloatArray, BoolArray]:
    """The entrance nearest each herd's centre (squared distance in fixed point, the
    first of equals) and whether the centre lies in zone B of it (not in front of any of
    its sides)."""
    ent = state.entrances
    xy = ent.xy[game]  # (K, E, 2)
    d = xy - gcm[:, None, :]
    d2 = numerics.fixed_np(d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1])
    d2 = np.where(ent.valid[game], d2, np.iinfo(np.int64).max)
    best = d2.argmin(axis=1)
    rows = np.arange(len(game))
    target = xy[rows, best]
    sides = ent.sides[game, best]  # north, east, south, west
    c = state.settings.corral_array()[game]
    x, y = gcm[:, 0], gcm[:, 1]
    front = (
        (sides[:, 0] & (y < c[:, 1]))
        | (sides[:, 1] & (x > c[:, 2]))
        | (sides[:, 2] & (y > c[:, 3]))
        | (sides[:, 3] & (x < c[:, 0]))
    )
    return target, ~front


@dataclass(frozen=True, slots=True, eq=False)
class HerdPlan:
    """Every herd-holding agent's behaviour, state, relative action and potential (rows
    of all agents; meaningful where the agent works a herd)."""

    behaviour: IntArray
    state: IntArray
    action: IntArray
    potential: FloatArray
    values: FloatArray  # V(s) of the new (behaviour, state), before this step's updates
    forward: FloatArray  # the herd frame
    inward: FloatArray


def classify(
    state: TeamState,
    f: StepFacts,
    herds: Herds,
    work: BoolArray,
    target: FloatArray,
    zone_b: BoolArray,
    potential: FloatArray,
) -> HerdPlan:
    """Line 21-22 for every agent in ``work``: behaviour (with its hysteresis) and state
    (Eq. 3 alone, Eq. 4 in a group), and the frame of its relative actions."""
    parts = _compiled_plan(state, f, herds, work, target, zone_b)
    if parts is None:
        parts = _numpy_plan(state, f, herds, work, target, zone_b)
    b, st, forward, inward = parts
    values = state.q.values(f.game, _agent_index(state, f), b, st)
    return HerdPlan(b, st, np.zeros(len(b), np.int64), potential, values, forward, inward)


def _numpy_plan(
    state: TeamState,
    f: StepFacts,
    herds: Herds,
    work: BoolArray,
    target: FloatArray,
    zone_b: BoolArray,
) -> tuple[IntArray, IntArray, FloatArray, FloatArray]:
    """:func:`classify`'s behaviours and states (0 where not ``work``) and frames."""
    s = state.settings
    cfg = s.config
    agent = f.pos.astype(np.float64)
    feats = decide.features(agent, herds.gcm, target)
    group = herds.group & work
    sums, members = group_sums(state, feats, herds, work)
    angle = sums[:, 2] / members
    b = decide.behaviours(
        zone_b, angle, group, state.behaviour, cfg.angle_threshold, cfg.angle_hysteresis
    )
    space = s.space
    st = decide.state_index(sums, members, space.d, space.a, space.n_dist, space.n_angle)
    forward, inward = decide.frames(agent, herds.gcm, target)
    return np.where(work, b, 0), np.where(work, st, 0), forward, inward


def _compiled_plan(
    state: TeamState,
    f: StepFacts,
    herds: Herds,
    work: BoolArray,
    target: FloatArray,
    zone_b: BoolArray,
) -> tuple[IntArray, IntArray, FloatArray, FloatArray] | None:
    """:func:`classify`'s behaviours, states and frames by the compiled kernel of the
    ``fast`` extra (the same values, tests/test_kernels.py), or None for the numpy path
    (no kernel, or the determinism tests' other rounding)."""
    kernel = kernels.classify
    if kernel is None or numerics.perturbed():
        return None
    cfg, space = state.settings.config, state.settings.space
    threshold, hysteresis = cfg.angle_threshold, cfg.angle_hysteresis
    arg = kernels.argument
    b, st, forward, inward = kernel(
        arg(f.pos, np.float64), arg(herds.gcm, np.float64), arg(target, np.float64),
        arg(herds.leader, np.int64), arg(herds.group, np.bool_), arg(work, np.bool_),
        arg(zone_b, np.bool_), arg(state.behaviour, np.int64), state.agents,
        np.array([threshold, threshold - hysteresis, threshold + hysteresis]),
        np.array([space.d, space.a, space.n_dist, space.n_angle], dtype=np.int64),
        numerics.ATAN_CONSTANTS, numerics.DEGREES_PER_RADIAN,
    )  # fmt: skip
    return b, st, forward, inward


def _agent_index(state: TeamState, f: StepFacts) -> IntArray:
    out: IntArray = np.arange(len(f.pos)) % state.agents
    return out


def group_sums(
    state: TeamState, feats: FloatArray, herds: Herds, work: BoolArray
) -> tuple[FloatArray, IntArray]:
    """Eq. 4's sums over each agent's group members (its own features alone, M = 1)."""
    n = state.agents
    g_n = len(feats) // n
    lead = herds.leader.reshape(g_n, n)
    in_group = (herds.group & work).reshape(g_n, n)
    same = (lead[:, :, None] == lead[:, None, :]) & in_group[:, None, :] & in_group[:, :, None]
    same |= np.eye(n, dtype=np.bool_)[None] & ~in_group[:, :, None]
    f3 = feats.reshape(g_n, 1, n, 3)
    sums = np.where(same[..., None], f3, 0.0).sum(axis=2).reshape(-1, 3)
    members = same.sum(axis=2).reshape(-1).astype(np.int64)
    return sums, np.maximum(members, 1)


def push_potentials(
    agent: FloatArray, gcm: FloatArray, radius: FloatArray, target: FloatArray
) -> FloatArray:
    """Phi of the positioning shaping: minus the distance to the push point, ``PUSH_GAP``
    cells behind the herd's far edge on the target-GCM line (0 on the target)."""
    fx, fy = target[:, 0] - gcm[:, 0], target[:, 1] - gcm[:, 1]
    n = numerics.hypot_np(fx, fy)
    safe = np.where(n > 0, n, 1.0)
    back = radius + PUSH_GAP
    px, py = gcm[:, 0] - back * fx / safe, gcm[:, 1] - back * fy / safe
    d = numerics.hypot_np(agent[:, 0] - px, agent[:, 1] - py)
    out: FloatArray = np.where(n > 0, -d, 0.0)
    return out


# --- learning (line 23, the reward calculation unit, Eq. 5) --------------------------------


@dataclass(frozen=True, slots=True, eq=False)
class Update:
    """This step's Q-learning steps: one per agent that learns (its previous cell)."""

    rows: IntArray  # agent rows
    cells: Cells
    target: FloatArray  # r + gamma V(s')
    own: FloatArray  # the agent's own updated value (before the merge)


ProgressFn = Callable[[IntArray], tuple[FloatArray, FloatArray]]


def learning_update(
    state: TeamState,
    f: StepFacts,
    plan: HerdPlan,
    work: BoolArray,
    learns: BoolArray,
    progress: ProgressFn | None = None,
) -> Update:
    """The update of every agent in ``learns`` with a pending (behaviour, state, action):
    V(s') is the new state's value where the agent still works a herd, 0 where the herd
    is gone (the end of its episode); the reward per :meth:`rewards`."""
    cfg = state.settings.config
    rows = np.flatnonzero(learns & state.pending & cfg.learn)
    reward = rewards(state, f, rows, progress)
    nxt = np.where(work[rows], plan.values[rows], 0.0)
    if cfg.shaping:
        # potential-based (Ng et al. 1999) on the agent's distance to its push point,
        # only between two herd states
        weight = cfg.contest.slot_shaping if plan_is_contest(state) else cfg.shaping_weight
        scale = weight * f.unit[f.game[rows]] / state.settings.space.grid_side
        term = scale * (cfg.gamma * plan.potential[rows] - state.pend_potential[rows])
        reward = reward + np.where(work[rows], term, 0.0)
    target = reward + cfg.gamma * nxt
    agent = rows % state.agents
    cells = Cells(f.game[rows], agent, state.pend_b[rows], state.pend_s[rows], state.pend_a[rows])
    old = state.q.rows(cells.game, cells.agent, cells.behaviour, cells.state)
    old = old[np.arange(len(rows)), cells.action]
    own = old + cfg.alpha * (target - old)
    state.pending[rows] = False
    return Update(rows, cells, target, own)


def plan_is_contest(state: TeamState) -> bool:
    from herdteam.learning.config import PlayMode

    return state.settings.config.mode is PlayMode.CONTEST


def rewards(
    state: TeamState, f: StepFacts, rows: IntArray, progress: ProgressFn | None = None
) -> FloatArray:
    """The reward of each row's previous action (docs/learning.md, "Reward"): the team's
    (the paper); own-herd credit: 100 / total per cow of the agent's previous herd
    captured since; shaping: plus ``shaping_weight * 100 / total`` times the summed
    progress (cells) of that herd's cows towards the previous target, over the grid side
    (a captured cow counts its whole remaining distance, cows out of sight nothing)."""
    cfg = state.settings.config
    g = f.game[rows]
    own = cfg.credit is CreditKind.OWN and cfg.reward is RewardKind.GAIN
    if not own and not cfg.shaping:
        out: FloatArray = f.reward[g]
        return out
    captured, gain = (progress or (lambda r: herd_progress(state, f, r)))(rows)
    reward = captured * f.unit[g] if own else f.reward[g]
    if cfg.shaping:
        grid = state.settings.space.grid_side
        reward = reward + cfg.shaping_weight * f.unit[g] * gain / grid
    return reward


def herd_progress(state: TeamState, f: StepFacts, rows: IntArray) -> tuple[FloatArray, FloatArray]:
    """(cows captured, summed progress in cells) of each row's previous herd: a cow seen
    outside the corral now moved ``before - after`` towards the previous target; a cow
    missing that stood next to (or in) the corral is taken as captured and counts its
    whole remaining distance; other missing cows count nothing."""
    g = f.game[rows]
    member = state.pend_member[rows]  # (R, C)
    old = state.prev_cow_xy[g].astype(np.float64)  # (R, C, 2)
    now = f.obs.cow_xy[g].astype(np.float64)
    seen = f.outside[g]
    t = state.pend_target[rows][:, None, :]
    before = numerics.hypot_np(old[..., 0] - t[..., 0], old[..., 1] - t[..., 1])
    after = numerics.hypot_np(now[..., 0] - t[..., 0], now[..., 1] - t[..., 1])
    c = state.settings.corral_array()[g][:, None, :]
    near = (
        (old[..., 0] >= c[..., 0] - 1)
        & (old[..., 0] <= c[..., 2] + 1)
        & (old[..., 1] >= c[..., 1] - 1)
        & (old[..., 1] <= c[..., 3] + 1)
    )
    gone = member & ~seen & near
    gain = np.where(member & seen, before - after, np.where(gone, before, 0.0))
    return gone.sum(axis=1).astype(np.float64), gain.sum(axis=1)


def plan_rows(state: TeamState, f: StepFacts, plan: HerdPlan, update: Update) -> FloatArray:
    """Every agent's action values of its new state; an agent whose own update of this
    step falls in that row sees it (its allies' arrive with the merge)."""
    rows = state.q.rows(f.game, _agent_index(state, f), plan.behaviour, plan.state).copy()
    r = update.rows
    same = (update.cells.behaviour == plan.behaviour[r]) & (update.cells.state == plan.state[r])
    hit = np.flatnonzero(same)
    rows[r[hit], update.cells.action[hit]] = update.own[hit]
    return rows


def apply_update(state: TeamState, update: Update) -> None:
    """The Q-learning steps into the store, and with transfer the merge of Eq. 5."""
    cfg = state.settings.config
    state.q.learn(update.cells, update.target, cfg.alpha, cfg.transfer)


# --- acting (lines 24-28) ----------------------------------------------------------------


def select(
    state: TeamState, f: StepFacts, rows: FloatArray, plan: HerdPlan, herds: Herds
) -> IntArray:
    """Lines 24-28: exploring (the epsilon coin), the Section 3.4 heuristic (middle action
    when herding, rotational motion when following; transferring explores uniformly) or a
    uniform action; else greedy (HAQL: plus xi on the heuristic's action)."""
    cfg = state.settings.config
    kernel = kernels.select
    if kernel is not None and not numerics.perturbed() and rows.shape[1] == N_MOVES:
        arg = kernels.argument  # the compiled choice of the fast extra: the same actions
        chosen: IntArray = kernel(
            arg(rows, np.float64), arg(plan.behaviour, np.int64), arg(f.draw[:, 0], np.float64),
            arg(f.draw[:, 1], np.float64), arg(f.epsilon[f.game], np.float64),
            arg(f.pos, np.float64), arg(herds.gcm, np.float64), arg(herds.radius, np.float64),
            arg(plan.forward, np.float64), arg(plan.inward, np.float64), bool(cfg.heuristics),
            float(cfg.haql), STANDOFF, numerics.ATAN_CONSTANTS, numerics.DEGREES_PER_RADIAN,
        )  # fmt: skip
        return chosen
    kind = plan.behaviour // 2
    coin = f.draw[:, 0] < f.epsilon[f.game]
    random_rel = decide.random_index(f.draw[:, 1], N_MOVES)
    hint = np.full(len(kind), decide.REL_FORWARD, dtype=np.int64)
    following = np.flatnonzero(kind == FOLLOWING)
    if len(following):
        agent = f.pos[following].astype(np.float64)
        hint[following] = decide.rotational(
            agent,
            herds.gcm[following],
            herds.radius[following],
            plan.forward[following],
            plan.inward[following],
        )
    explore = np.where(kind == TRANSFERRING, random_rel, hint) if cfg.heuristics else random_rel
    if cfg.haql > 0.0:
        helped = np.flatnonzero(kind != TRANSFERRING)
        rows = rows.copy()
        rows[helped, hint[helped]] += cfg.haql
    best = decide.greedy(rows, f.draw[:, 1])
    out: IntArray = np.where(coin, explore, best)
    return out


def remember(
    state: TeamState, plan: HerdPlan, herds: Herds, work: BoolArray, target: FloatArray
) -> None:
    """The agents working a herd keep (behaviour, state, action, herd, target, potential)
    for next step's update; the others have no behaviour now."""
    w = np.flatnonzero(work)
    state.behaviour[~work] = -1
    state.behaviour[w] = plan.behaviour[w]
    state.pending[w] = True
    state.pend_b[w] = plan.behaviour[w]
    state.pend_s[w] = plan.state[w]
    state.pend_a[w] = plan.action[w]
    state.pend_potential[w] = plan.potential[w]
    state.pend_target[w] = target[w]
    state.pend_member[w] = herds.member[w]


def mapped_moves(
    state: TeamState,
    f: StepFacts,
    herds: Herds,
    plan: HerdPlan,
    work: BoolArray,
    target: FloatArray,
) -> IntArray:
    """Line 28's MapAction() for the working agents, in one batch (skip stays skip)."""
    w = np.flatnonzero(work)
    out = np.zeros(len(w), dtype=np.int64)
    go = plan.action[w] != 0
    r = w[go]
    if len(r):
        ideal = decide.world_heading(plan.action[r], plan.forward[r], plan.inward[r])
        out[go] = map_moves(
            state.board,
            state.settings.weights,
            f.game[r],
            f.pos[r],
            herds.gcm[r],
            target[r],
            herds.member[r],
            f.obs.cow_xy,
            ideal,
        )
    return out


def scout_move(state: TeamState, f: StepFacts, row: int) -> int:
    """Lines 12-18 for the scout of one game: the next move of its lap; once the lap is
    done, the entrances it found go to the coordinator, which tells every agent, and it
    takes a random action (line 5's) and becomes a detector again."""
    s = state.settings
    g = row // state.agents
    pos = (int(f.pos[row, 0]), int(f.pos[row, 1]))
    scout = state.scouts[g]
    if scout is None:
        scout = state.scouts[g] = EntranceScout(
            s.corrals[g], s.width, s.height, pos, s.sight_radius
        )
    obstacles = state.maps.obstacles[g]
    if not scout.full_round():  # line 13
        move = scout.action(pos, obstacles, blocked_in(state.board, g), state.aux[g])
        return ALL_INDEX[move]
    state.scouting[row] = False  # line 17
    found = scout.entrances(obstacles, state.maps.last_seen[g] >= 0, pos)
    state.entrances.set(g, found)
    return int(decide.random_index(f.draw[row, 2], N_MOVES))
