"""Settings of the cooperative goal-search experiment (paper Section 4, Fig. 15).

Everything the paper or reference [2] leaves open is a field here with a documented
default; the defaults *are* the Fig. 15-like layout and the baseline assumptions, and
``configs/goalsearch-fig15.toml`` / ``configs/goalsearch-ref2.toml`` are copies of them
(a test keeps the files and the defaults equal). Coordinates are continuous units with
(0, 0) at the south-west corner, x east, y north; rectangles are (x0, y0, x1, y1).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass, field
from enum import Enum
from typing import Any


@dataclass(frozen=True)
class Rect:
    """Closed axis-aligned rectangle [x0, x1] x [y0, y1]."""

    x0: float
    y0: float
    x1: float
    y1: float

    def contains(self, x: float, y: float) -> bool:
        return self.x0 <= x <= self.x1 and self.y0 <= y <= self.y1

    @property
    def centre(self) -> tuple[float, float]:
        return (0.5 * (self.x0 + self.x1), 0.5 * (self.y0 + self.y1))

    @property
    def width(self) -> float:
        return self.x1 - self.x0

    @property
    def height(self) -> float:
        return self.y1 - self.y0


class EpisodeMode(Enum):
    """What an agent does after reaching the goal before its teammates."""

    WAIT = "wait"  # idles until every agent ended the episode; episodes stay in lockstep
    RESTART = "restart"  # starts its next episode at once (own episode counter)


@dataclass(frozen=True)
class EnvConfig:
    """World, layout and dynamics. Defaults: the Fig. 15-like layout (see docs)."""

    size: float = 300.0
    step: float = 5.0  # nominal move length per action, units (half a [2] grid cell)
    slip_prob: float = 0.05  # the move goes perpendicular (either side, equally likely)
    noise_sigma: float = 0.5  # Gaussian noise per axis added to every move, units
    max_steps: int = 2000
    episode_mode: EpisodeMode = EpisodeMode.WAIT
    reward_step: float = -1.0
    reward_goal: float = 100.0  # the step that enters the goal region (terminal)
    reward_bump: float = 0.0  # added to reward_step when a move is blocked
    goal: Rect = Rect(140.0, 250.0, 160.0, 270.0)
    areas: tuple[Rect, ...] = (
        Rect(0.0, 0.0, 100.0, 300.0),
        Rect(100.0, 0.0, 200.0, 300.0),
        Rect(200.0, 0.0, 300.0, 300.0),
    )
    starts: tuple[Rect, ...] = (
        Rect(20.0, 160.0, 30.0, 170.0),
        Rect(145.0, 20.0, 155.0, 30.0),
        Rect(270.0, 160.0, 280.0, 170.0),
    )
    obstacles: tuple[Rect, ...] = (
        Rect(84.0, 100.0, 100.0, 300.0),  # agent 1 must pass below y = 100
        Rect(200.0, 80.0, 216.0, 300.0),  # agent 3 must pass below y = 80
    )


@dataclass(frozen=True)
class QLearningConfig:
    """Q-learning settings shared by all three methods (so they differ only in method)."""

    alpha: float = 0.5
    gamma: float = 0.99
    q_init: float = 0.0  # above the value of far states: untried actions look good there
    epsilon_start: float = 0.1
    epsilon_end: float = 0.01
    epsilon_decay: float = 0.99  # epsilon(e) = max(end, start * decay**e), e = 0-based episode

    def epsilon(self, episode: int) -> float:
        return max(self.epsilon_end, self.epsilon_start * self.epsilon_decay**episode)


@dataclass(frozen=True)
class ProposedConfig:
    """State abstraction of the proposed method: (dist / d, angle / a), and its options."""

    d: float = 10.0  # distance bin, units (half of the paper's herding "state space 2")
    a: float = 10.0  # angle bin, degrees (as in "state space 2")
    # Options beyond the paper (0 = off; Method.PROPOSED_FAITHFUL forces both off).
    # goal_bias: initial Q(s, a) = q_init + goal_bias * cos(angle between action a and
    # the direction to the goal at the centre of s's angle bin), a heading prior.
    goal_bias: float = 1.0
    # trace_lambda: Q(lambda) with replacing eligibility traces (cut at episode end and
    # after exploratory actions, Watkins); 0 = one-step Q-learning.
    trace_lambda: float = 0.9
    # trace_episodes: use the traces only in an agent's first trace_episodes episodes
    # (0 = in all), then one-step Q-learning (less noisy once the paths are known).
    trace_episodes: int = 0

    def faithful(self) -> ProposedConfig:
        """The same state abstraction with every option beyond the paper off."""
        return dataclasses.replace(self, goal_bias=0.0, trace_lambda=0.0, trace_episodes=0)


class ReplayStart(Enum):
    CURRENT = "current"  # rollouts from the agent's real position (notes' recommendation)
    RANDOM = "random"  # Dyna-Q style: one step from a random known cell (cell centre)


@dataclass(frozen=True)
class Ref2Config:
    """Every value reference [2] does not give us (see ref2-incremental-model-learning-notes)."""

    cell: float = 10.0  # phi(x): uniform grid of cell x cell units (30 x 30 = 900 cells)
    dist_threshold: float = 0.3  # D_th, one for all actions, in normalised (dx/L, dy/L, r/rs)
    reward_scale: float = 1.0  # rs: reward normalisation (range of rewards)
    replay_steps: int = 10  # K virtual updates per real step
    rollout_depth: int = 5  # H; K // H rollouts per real step
    replay_start: ReplayStart = ReplayStart.CURRENT
    replay_epsilon: float = 0.1  # epsilon-greedy virtual actions (exploration in planning)
    outcome_sample_prob: float = 0.2  # sample a cluster by N_l / sum N, else the arg-max
    terminal_threshold: float = 0.5  # a cluster is terminal if its terminal share exceeds it
    share: bool = True  # knowledge sharing and fusing between agents
    share_min_count: int = 1  # N_min: ask teammates when own count for (s, a) is below it
    share_weight: float = 1.0  # w: teammates' counts are scaled by w when fused

    def without_replay(self) -> Ref2Config:
        """The ablation without model-based replay: only direct Q-learning (and sharing)."""
        return dataclasses.replace(self, replay_steps=0)

    def without_sharing(self) -> Ref2Config:
        """The ablation without knowledge sharing and fusing: each agent's own model only."""
        return dataclasses.replace(self, share=False)


@dataclass(frozen=True)
class GoalSearchConfig:
    env: EnvConfig = field(default_factory=EnvConfig)
    learning: QLearningConfig = field(default_factory=QLearningConfig)
    proposed: ProposedConfig = field(default_factory=ProposedConfig)
    ref2: Ref2Config = field(default_factory=Ref2Config)

    def to_dict(self) -> dict[str, Any]:
        return _plain(dataclasses.asdict(self))

    def digest(self, sections: tuple[str, ...] | None = None) -> str:
        """Stable hash of the settings (of the named sections only, if given)."""
        data = self.to_dict()
        if sections is not None:
            data = {k: v for k, v in data.items() if k in sections}
        text = json.dumps(data, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def _plain(value: Any) -> Any:
    if isinstance(value, Enum):
        return value.value
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value
