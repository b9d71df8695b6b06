"""A PettingZoo ``ParallelEnv`` over the simulator (optional extra ``rl``).

One agent per herder of the learning side; the other side is a policy played through the
team core of the in-process driver (:class:`~herdteam.drivers.inprocess.InProcessGame`,
the same machinery as ``herdteam match`` and the league), or absent::

    from herdteam.env import parallel_env

    env = parallel_env("map2008", opponent="baseline", side=1)
    observations, infos = env.reset(seed=0)
    while env.agents:
        actions = {a: env.action_space(a).sample() for a in env.agents}
        observations, rewards, terminations, truncations, infos = env.step(actions)

- observation: ``{"view": uint8 (7, L, L), "position": int64 (2,)}``; the view is the
  agent's line-of-sight square (L = 17 on the 2008 map) around it, indexed
  ``[channel, x, y]`` with x east and y south as the grid, one 0/1 plane per
  :data:`CHANNELS`; cells off the grid are obstacles; ``position`` is the agent's x, y.
- action: ``Discrete(9)``, an index into :data:`ACTIONS` (skip, then the eight moves
  counter-clockwise from east, as ``herdteam.protocol.messages.ALL_DIRECTIONS``).
- reward: the change of the learning side's score in the step, the same for each of its
  agents, under the world's scoring profile (``massim2011``: cows in the corral now, so
  it can be negative; ``protocol2008``: cows removed into it; option ``scoring``).
- the game lasts its config's steps (option ``steps``): at its last step every agent is
  truncated (a time limit; no state of the game is terminal) and ``agents`` empties.
- ``reset(seed=s)`` seeds the env's generator as Gymnasium does (``reset()`` without a
  seed continues it); each episode draws the world's seed and the opponent's from it.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt

try:
    from gymnasium import spaces
    from gymnasium.utils import seeding
    from pettingzoo import ParallelEnv
except ImportError as exc:  # pragma: no cover - the message is the point
    raise ImportError(
        f"herdteam.env needs the optional extra 'rl' (pip install 'herdteam[rl]'): {exc}"
    ) from exc

from fake_massim.config import ScoringProfile, WorldConfig
from herdteam.drivers.inprocess import InProcessGame
from herdteam.errors import ConfigError, HerdteamError
from herdteam.policies import policy_spec
from herdteam.policy import TeamPolicy
from herdteam.protocol.messages import ALL_DIRECTIONS, Content, Direction, Perception

#: The observation's planes, in order, and the perceived cell bit each one shows.
CHANNELS: tuple[tuple[str, Content], ...] = (
    ("obstacle", Content.OBSTACLE),
    ("cow", Content.COW),
    ("ally", Content.ALLY),
    ("enemy", Content.ENEMY),
    ("own_corral", Content.CORRAL_ALLY),
    ("enemy_corral", Content.CORRAL_ENEMY),
    ("unknown", Content.UNKNOWN),
)
#: Action index -> move.
ACTIONS: tuple[Direction, ...] = ALL_DIRECTIONS
DEFAULT_CONFIG = "map2008"
DEFAULT_OPPONENT = "random"

# plane k, contents byte -> 0/1 (one table look-up per cell gives all the planes)
_PLANES = np.array(
    [[1 if code & bit else 0 for code in range(256)] for _, bit in CHANNELS], dtype=np.uint8
)
_OBSTACLE = 0


class EnvError(HerdteamError, ValueError):
    """A bad action or a step after the episode's end."""


def parallel_env(config: WorldConfig | str | Path | None = None, **options: Any) -> HerdingEnv:
    """The environment: ``config`` is a world config, a bundled name (``map2008``, the
    default) or a config file; ``options`` are :class:`HerdingEnv`'s keywords."""
    return HerdingEnv(config, **options)


class HerdingEnv(ParallelEnv):
    """The learning side's herders as PettingZoo agents (see the module docstring).

    Keywords: ``side`` (0: the config's first team and corral, 1: the second; the two
    corrals of the 2008 map differ, docs/fidelity.md), ``opponent`` (a policy name, import
    path or policy file, made afresh for every episode; a
    :class:`~herdteam.policy.TeamPolicy` object, the same in every episode; or None for no
    other side; default ``random``), ``opponent_options`` (its options), ``steps`` (the game's
    length) and ``scoring`` (``massim2011`` or ``protocol2008``).
    """

    metadata: ClassVar[dict[str, Any]] = {
        "name": "herdteam_v0",
        "render_modes": [],
        "is_parallelizable": True,
    }

    def __init__(
        self,
        config: WorldConfig | str | Path | None = None,
        *,
        side: int = 0,
        opponent: str | TeamPolicy | None = DEFAULT_OPPONENT,
        opponent_options: Mapping[str, Any] | None = None,
        steps: int | None = None,
        scoring: str | ScoringProfile | None = None,
    ) -> None:
        base = _load(config, steps, scoring)
        if side not in (0, 1) or side >= len(base.teams):
            raise ConfigError(f"side: 0 or 1 for a config with two teams, got {side!r}")
        self._opponent = _opponent(opponent, opponent_options)
        if self._opponent is not None and len(base.teams) < 2:
            raise ConfigError("opponent: the config has one team; give opponent=None")
        self.config = _arranged(base, side, keep_other=self._opponent is not None)
        self.side = side
        self._ours = 1 if self._opponent is not None and side == 1 else 0  # our team's slot
        team = self.config.teams[self._ours]
        self.possible_agents = [a.username for a in team.accounts]
        self.agents: list[str] = []
        first = sum(len(t.accounts) for t in self.config.teams[: self._ours])
        self._index = {name: first + k for k, name in enumerate(self.possible_agents)}
        los, w, h = self.config.line_of_sight, self.config.width, self.config.height
        self._radius = los // 2
        # one space object per agent: seeding one agent's space leaves the others alone
        self._obs_spaces: dict[str, spaces.Space[Any]] = {
            a: spaces.Dict(
                {
                    "view": spaces.Box(0, 1, (len(CHANNELS), los, los), np.uint8),
                    "position": spaces.Box(
                        np.zeros(2, np.int64), np.array([w - 1, h - 1], np.int64), (2,), np.int64
                    ),
                }
            )
            for a in self.possible_agents
        }
        self._act_spaces: dict[str, spaces.Space[Any]] = {
            a: spaces.Discrete(len(ACTIONS)) for a in self.possible_agents
        }
        self._np_random, _ = seeding.np_random(None)
        self._seeded = False
        self._game: InProcessGame | None = None
        self._score = 0

    # --- spaces: the same object at every call, as PettingZoo's seeding needs -----------

    def observation_space(self, agent: str) -> spaces.Space[Any]:
        return self._obs_spaces[self._known(agent)]

    def action_space(self, agent: str) -> spaces.Space[Any]:
        return self._act_spaces[self._known(agent)]

    def _known(self, agent: str) -> str:
        if agent not in self._index:
            raise EnvError(f"no agent {agent!r} (agents: {', '.join(self.possible_agents)})")
        return agent

    # --- the episode ----------------------------------------------------------------------

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, dict[str, npt.NDArray[Any]]], dict[str, dict[str, Any]]]:
        if seed is not None or not self._seeded:
            self._np_random, _ = seeding.np_random(seed)
            self._seeded = True
        world_seed, team_seed = (int(s) for s in self._np_random.integers(0, 2**31 - 1, 2))
        config = self.config.with_changes(seed=world_seed)
        policies: list[TeamPolicy | None] = [None] * len(config.teams)
        if self._opponent is not None:
            policies[1 - self._ours] = self._opponent()
        self._game = InProcessGame(config, policies, seeds=[team_seed] * len(policies))
        self._score = 0
        self.agents = list(self.possible_agents)
        return self._observe(), {a: self._info() for a in self.agents}

    def step(self, actions: Mapping[str, Any]) -> tuple[
        dict[str, dict[str, npt.NDArray[Any]]],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:
        game = self._game
        if game is None or not self.agents:
            raise EnvError("the episode is over (or never began): call reset()")
        moves: dict[int, Direction] = {}
        for agent, action in actions.items():
            moves[self._agent_index(agent)] = self._direction(agent, action)
        game.step(moves)
        score = int(game.world.scores[self._ours])
        reward, self._score = float(score - self._score), score
        done = game.finished
        if done:
            game.finish()
        agents = self.agents
        obs = self._observe()
        rewards = dict.fromkeys(agents, reward)
        terminations = dict.fromkeys(agents, False)
        truncations = dict.fromkeys(agents, done)
        infos = {a: self._info() for a in agents}
        if done:
            self.agents = []
        return obs, rewards, terminations, truncations, infos

    def _agent_index(self, agent: str) -> int:
        if agent not in self.agents:
            raise EnvError(f"an action for {agent!r}, which is not playing")
        return self._index[agent]

    def _direction(self, agent: str, action: Any) -> Direction:
        try:
            index = int(action)
        except (TypeError, ValueError):
            index = -1
        if index != action or not 0 <= index < len(ACTIONS):
            raise EnvError(f"{agent}: action {action!r} is not in Discrete({len(ACTIONS)})")
        return ACTIONS[index]

    def _observe(self) -> dict[str, dict[str, npt.NDArray[Any]]]:
        assert self._game is not None
        world = self._game.world
        return {a: self._encode(world.perception(self._index[a])) for a in self.agents}

    def _encode(self, p: Perception) -> dict[str, npt.NDArray[Any]]:
        r = self._radius
        side = 2 * r + 1
        if len(p.contents) == side * side:
            # the whole square is on the grid: the cells come x outer, y inner, which is
            # the C order of [x, y]
            view = _PLANES[:, p.contents].reshape(len(CHANNELS), side, side)
        else:  # near the edge: the cells off the grid are obstacles
            view = np.zeros((len(CHANNELS), side, side), dtype=np.uint8)
            view[_OBSTACLE] = 1
            view[:, p.xs - p.posx + r, p.ys - p.posy + r] = _PLANES[:, p.contents]
        return {"view": view, "position": np.array([p.posx, p.posy], dtype=np.int64)}

    def _info(self) -> dict[str, Any]:
        assert self._game is not None
        world = self._game.world
        scores = world.scores
        theirs = scores[1 - self._ours] if len(self.config.teams) == 2 else 0
        return {"step": world.step_index, "score": scores[self._ours], "opponent_score": theirs}

    def render(self) -> None:
        return None  # see a game with herdteam view (a world log), not here

    def close(self) -> None:
        self._game = None

    def state(self) -> npt.NDArray[np.uint8]:
        """The whole board's code grid ``[x, y]`` (fake_massim.board's bits)."""
        if self._game is None:
            raise EnvError("no state before reset()")
        return np.array(self._game.world.inner_board())


def _load(
    config: WorldConfig | str | Path | None, steps: int | None, scoring: str | ScoringProfile | None
) -> WorldConfig:
    if isinstance(config, WorldConfig):
        base = config
    else:
        from fake_massim.configs import load_any_config

        base = load_any_config(config if config is not None else DEFAULT_CONFIG)
    changes: dict[str, Any] = {"simulations": 1}
    if steps is not None:
        if not isinstance(steps, int) or steps < 1:
            raise ConfigError(f"steps: a positive number of steps, got {steps!r}")
        changes["steps"] = steps
    if scoring is not None:
        try:
            changes["scoring"] = ScoringProfile(scoring)
        except ValueError:
            known = ", ".join(p.value for p in ScoringProfile)
            raise ConfigError(f"scoring: {scoring!r} is not one of {known}") from None
    return base.with_changes(**changes)


def _arranged(config: WorldConfig, side: int, *, keep_other: bool) -> WorldConfig:
    """The world the env plays: with no other side, only our team, at corral ``side``
    (corral 0 is team 0's, so ours moves to slot 0; the other corral stays on the map)."""
    if keep_other or len(config.teams) == 1:
        return config
    corrals = config.corrals if side == 0 else (config.corrals[1], config.corrals[0])
    return config.with_changes(teams=(config.teams[side],), corrals=corrals)


def _opponent(
    opponent: str | TeamPolicy | None, options: Mapping[str, Any] | None
) -> Any:
    """A maker of the other side's policy per episode (a fresh one from a name), or None."""
    if opponent is None:
        if options:
            raise ConfigError("opponent_options: given without an opponent")
        return None
    if isinstance(opponent, str):
        spec = policy_spec(opponent, dict(options or {}))
        return spec.build
    if not isinstance(opponent, TeamPolicy):
        raise ConfigError(f"opponent: a policy name or a TeamPolicy, got {opponent!r}")
    if options:
        raise ConfigError("opponent_options: only for an opponent given by name")
    return lambda: opponent
