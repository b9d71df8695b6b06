"""One trial: all agents learn in the same world clock for a number of episodes.

Each world step every agent still in its episode acts once (in agent order), then the
team's ``end_step`` runs (the proposed method's coordinator merges there). An episode of
an agent ends at the goal or after ``max_steps`` of its own steps; its length (steps,
capped) is the metric. ``EpisodeMode.WAIT``: finished agents idle until the episode is
over for all, so episode e means the same moment for every agent. ``RESTART``: a
finished agent starts its next episode at once, each agent counting its own episodes.
"""

from __future__ import annotations

from typing import Protocol

from herdteam.experiments.goalsearch.config import EpisodeMode, QLearningConfig
from herdteam.experiments.goalsearch.env import GoalSearchEnv, RandomStream


class Team(Protocol):
    """What a method provides: acting, learning from a real step, and the step end."""

    def act(self, agent: int, x: float, y: float, epsilon: float) -> int: ...

    def learn(
        self,
        agent: int,
        x: float,
        y: float,
        action: int,
        reward: float,
        nx: float,
        ny: float,
        done: bool,
    ) -> None: ...

    def end_step(self) -> None: ...


def run_trial(
    env: GoalSearchEnv,
    team: Team,
    learning: QLearningConfig,
    episodes: int,
    rs: RandomStream,
) -> list[list[int]]:
    """Steps of every (agent, episode), ``result[agent][episode]``."""
    if env.cfg.episode_mode is EpisodeMode.WAIT:
        return _run_lockstep(env, team, learning, episodes, rs)
    return _run_restart(env, team, learning, episodes, rs)


def _run_lockstep(
    env: GoalSearchEnv, team: Team, lc: QLearningConfig, episodes: int, rs: RandomStream
) -> list[list[int]]:
    n = env.n_agents
    cap = env.cfg.max_steps
    result: list[list[int]] = [[] for _ in range(n)]
    for episode in range(episodes):
        eps = lc.epsilon(episode)
        pos = [env.start_position(i, rs) for i in range(n)]
        steps = [0] * n
        active = list(range(n))
        while active:
            still = []
            for i in active:
                x, y = pos[i]
                a = team.act(i, x, y, eps)
                nx, ny, r, done = env.step(x, y, a, rs)
                team.learn(i, x, y, a, r, nx, ny, done)
                pos[i] = (nx, ny)
                steps[i] += 1
                if not done and steps[i] < cap:
                    still.append(i)
            team.end_step()
            active = still
        for i in range(n):
            result[i].append(steps[i])
    return result


def _run_restart(
    env: GoalSearchEnv, team: Team, lc: QLearningConfig, episodes: int, rs: RandomStream
) -> list[list[int]]:
    n = env.n_agents
    cap = env.cfg.max_steps
    result: list[list[int]] = [[] for _ in range(n)]
    pos = [env.start_position(i, rs) for i in range(n)]
    steps = [0] * n
    while any(len(result[i]) < episodes for i in range(n)):
        for i in range(n):
            if len(result[i]) >= episodes:
                continue  # this agent has done its episodes; it idles
            x, y = pos[i]
            a = team.act(i, x, y, lc.epsilon(len(result[i])))
            nx, ny, r, done = env.step(x, y, a, rs)
            team.learn(i, x, y, a, r, nx, ny, done)
            steps[i] += 1
            if done or steps[i] >= cap:
                result[i].append(steps[i])
                steps[i] = 0
                pos[i] = env.start_position(i, rs)
            else:
                pos[i] = (nx, ny)
        team.end_step()
    return result
