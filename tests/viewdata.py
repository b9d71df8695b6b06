"""Games for the viewer's tests, played in-process and recorded as the real code records:
the server's world log (``WorldLogWriter``) and our team's session recordings
(``SessionWriter``: the frames the agents would receive and send, plus annotation lines;
optionally the same annotations in the world log), with the ground truth kept beside them
to check what the viewer shows."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fake_massim.config import Account, Rect, TeamConfig, WorldConfig
from fake_massim.core import World, simulation_rng
from fake_massim.worldlog import WorldLogWriter
from herdteam.protocol.codec import encode
from herdteam.protocol.messages import ALL_DIRECTIONS, Action, Content, RequestAction
from herdteam.recording import BEHAVIOUR_NAMES, SessionWriter, Way

Cell = tuple[int, int]
ROLES = ("herding", "walking", "exploring", "guarding", "scouting")


def view_config(steps: int = 80, seed: int = 5) -> WorldConfig:
    """24x20, a wall, two corrals with cows already in them (so scores move from step 0)."""
    teams = tuple(
        TeamConfig(name, tuple(Account(f"{name}{i}", str(i)) for i in (1, 2, 3)), starts)
        for name, starts in (
            ("red", ((4, 10), (5, 10), (6, 10))),
            ("blue", ((19, 9), (18, 9), (17, 9))),
        )
    )
    return WorldConfig(
        width=24,
        height=20,
        obstacles=tuple((12, y) for y in range(4, 16)),
        corrals=(Rect(0, 15, 4, 19), Rect(19, 0, 23, 4)),
        teams=teams,
        cows=((1, 16), (2, 17), (3, 15), (20, 1), (21, 3), (8, 8), (9, 12), (15, 7), (16, 13)),
        steps=steps,
        seed=seed,
        p_distort=0.0,
    )


@dataclass
class Note:
    step: int
    behaviour: str
    target: Cell
    herd: tuple[str, ...]
    role: str


@dataclass
class RecordedGame:
    world_log: Path
    sessions: Path  # folder of team 0's <account>.session.jsonl
    accounts: tuple[str, ...]  # team 0's
    agents: list[list[Cell]] = field(default_factory=list)  # per step, every agent
    cows: list[dict[str, Cell]] = field(default_factory=list)  # per step, every cow
    # what team 0 perceived, per step (one step fewer: the final state is not perceived)
    seen_cows: list[dict[str, Cell]] = field(default_factory=list)
    seen: list[set[Cell]] = field(default_factory=list)  # cells seen up to the step
    in_view: list[set[Cell]] = field(default_factory=list)  # cells seen at the step
    scores: list[tuple[int, int]] = field(default_factory=list)
    notes: dict[str, list[Note]] = field(default_factory=dict)  # per account

    def seen_now(self, step: int) -> set[Cell]:
        return self.in_view[step]


def note_for(step: int, agent: int, config: WorldConfig, visible: list[str]) -> Note:
    corral = config.corrals[0]
    return Note(
        step,
        BEHAVIOUR_NAMES[(step // 5 + agent) % len(BEHAVIOUR_NAMES)],
        (corral.x1, corral.y0 - agent),  # a cell beside the corral, one per agent
        tuple(visible[:3]),
        ROLES[(step // 5 + 2 * agent) % len(ROLES)],
    )


def play_and_record(
    folder: Path,
    config: WorldConfig | None = None,
    *,
    annotate_every: int = 5,
    seed: int = 1,
    world_notes: bool = False,
) -> RecordedGame:
    """Random moves for both teams; team 0 recorded, annotated every ``annotate_every``
    steps (0: never), in its recordings and, with ``world_notes``, in the world log."""
    config = config or view_config()
    world = World(config, simulation_rng(config))
    ours = [a for a in world.agents if a.team == 0]
    accounts = tuple(a.username for a in ours)
    game = RecordedGame(folder / "world.jsonl", folder / "team", accounts)
    writers = {
        a.username: SessionWriter(game.sessions / f"{a.username}.session.jsonl", a.username)
        for a in ours
    }
    rng = np.random.default_rng(seed)
    seen: set[Cell] = set()
    clock = 1_000_000.0
    with WorldLogWriter.open(game.world_log, world) as log:
        for a in ours:
            msg = world.sim_start_for(a.index, sim_id="0")
            writers[a.username].frame(Way.RECV, 1, encode(msg), clock)
        log.record(world)
        while True:
            step = world.step_index
            clock += 10.0
            game.agents.append([(int(x), int(y)) for x, y in world.agent_pos.tolist()])
            game.cows.append(_cows(world))
            game.scores.append(world.scores)
            if world.finished:  # the final state: the server sends sim-end, no perception
                break
            visible: dict[str, Cell] = {}
            now: set[Cell] = set()
            perceptions = world.perceptions()
            for a in ours:
                p = perceptions[a.index]
                w = writers[a.username]
                w.frame(Way.RECV, 1, encode(RequestAction(p)), clock)
                known = ~p.mask(Content.UNKNOWN)
                now.update(zip(p.xs[known].tolist(), p.ys[known].tolist(), strict=True))
                mine = [cow_id for cow_id, _, _ in p.cows]
                visible.update({cow_id: (x, y) for cow_id, x, y in p.cows})
                if annotate_every and step % annotate_every == 0:
                    note = note_for(step, a.number, config, mine)
                    w.annotation(
                        step, note.behaviour, note.target, note.herd, clock, role=note.role
                    )
                    game.notes.setdefault(a.username, []).append(note)
                    if world_notes:
                        log.annotate(
                            a.username, step, note.behaviour, note.role, note.target, note.herd
                        )
            seen |= now
            game.seen_cows.append(visible)
            game.seen.append(set(seen))
            game.in_view.append(now)
            moves = [ALL_DIRECTIONS[int(i)] for i in rng.integers(0, 9, len(world.agents))]
            for a in ours:
                action = Action(perceptions[a.index].request_id, moves[a.index])
                writers[a.username].frame(Way.SENT, 1, encode(action), clock + 1)
            world.step(moves)
            log.record(world)
    for w in writers.values():
        w.close()
    return game


def _cows(world: World) -> dict[str, Cell]:
    alive = world.cow_alive.tolist()
    return {
        cow_id: (int(p[0]), int(p[1]))
        for cow_id, p, live in zip(world.cow_ids, world.cow_pos.tolist(), alive, strict=True)
        if live
    }
