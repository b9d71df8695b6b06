"""Wiring for ``herdteam run`` (against any server) and ``herdteam match`` (local).

``match`` starts the bundled fake server in this process on a free loopback port and
plays our team against a bundled opponent team, both over real TCP, in one event loop.
"""

from __future__ import annotations

import asyncio
import contextlib
import signal
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from herdteam.errors import ConfigError, ResultsError
from herdteam.files import check_writable
from herdteam.policies import choose_policy, fit_table
from herdteam.policy import AgentNote, TeamPolicy
from herdteam.progress import StatusLine
from herdteam.runtime.connection import LinkOptions
from herdteam.runtime.team import TeamRunner, TeamStats, TeamStatus, TimingOptions

if TYPE_CHECKING:
    from fake_massim.config import WorldConfig
    from fake_massim.server import MatchResult
    from herdteam.runtime.teamfile import TeamFile


class StatusPrinter:
    """A team's progress on stderr: one updating line on a terminal, lines otherwise."""

    def __init__(self, prefix: str = "") -> None:
        self.prefix = prefix
        self.line = StatusLine()
        self._connected = -1

    def __call__(self, status: TeamStatus) -> None:
        prefix = self.prefix
        if status.note:
            # a simulation that ended leaves no status worth redrawing under its line
            self.line.line(prefix + status.note, redraw=status.simulation is not None)
            return
        if status.waiting and not status.connected:
            self.line.update(f"{prefix}waiting for the server: {status.waiting}", force=True)
            return
        changed, self._connected = status.connected != self._connected, status.connected
        text = f"{prefix}{status.connected}/{status.accounts} connected"
        if status.simulation is not None:
            text += (
                f", simulation {status.simulation} vs {status.opponent or '(no opponent)'}, "
                f"step {status.step + 1}/{status.steps}, score {status.score}, "
                f"{status.fallbacks} fallbacks"
            )
        self.line.update(text, force=changed)

    def close(self) -> None:
        self.line.close()


def _percentile(values: list[float], q: float) -> float | None:
    if not values:
        return None
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def _ms(seconds: float | None) -> float | None:
    return None if seconds is None else round(seconds * 1000, 3)


def stats_json(stats: TeamStats) -> dict[str, Any]:
    pol = stats.policy_seconds
    ovh = stats.overhead_seconds
    return {
        "steps": stats.steps,
        "decisions": stats.decisions,
        "fallbacks": stats.fallbacks,
        # first to last perception of a step: how far apart the server sent them
        "gather_ms_median": _ms(_percentile(stats.gather_seconds, 0.5)),
        "gather_ms_max": _ms(max(stats.gather_seconds, default=None)),
        "late_perceptions": stats.late_perceptions,
        "missed_deadlines": stats.missed_deadlines,
        "reconnects": stats.reconnects,
        "policy_ms_median": round(statistics.median(pol) * 1000, 3) if pol else None,
        "policy_ms_p99": round((_percentile(pol, 0.99) or 0) * 1000, 3) if pol else None,
        "overhead_ms_median": round(statistics.median(ovh) * 1000, 3) if ovh else None,
        "overhead_ms_p99": round((_percentile(ovh, 0.99) or 0) * 1000, 3) if ovh else None,
        "simulations": [
            {"id": s.sim_id, "opponent": s.opponent, "result": s.result, "score": s.score}
            for s in stats.simulations
        ],
    }


def record_dir_for(base: Path | None, label: str) -> Path | None:
    if base is None:
        return None
    stamp = time.strftime("%Y%m%d-%H%M%S")
    path = base / f"{stamp}-{label}"
    try:  # before the game: a folder that cannot be made fails now, as one line
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ResultsError(
            f"--record-dir {base}: cannot make {exc.filename or path}: {exc.strerror}"
        ) from None
    return path


def check_outputs(policy: TeamPolicy) -> None:
    """A learning policy saves its tables (--save-qtables) only once a simulation is over:
    a path it could not write fails now, not after the game with the tables lost."""
    path = getattr(getattr(policy, "config", None), "save_qtables", None)
    if path is not None:
        check_writable(Path(path), "the Q-table file")


def check_port(port: int | None) -> None:
    if port is not None and not 1 <= port <= 65535:
        raise ConfigError(f"--port {port}: a server's port is 1-65535")


# --- herdteam run ----------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class RunRequest:
    team_file: Path
    host: str | None = None
    port: int | None = None
    policy: str | None = None
    policy_options: tuple[tuple[str, Any], ...] = ()  # over the team file's [policy]
    seed: int = 0
    record: Path | None = Path("runs")
    quiet: bool = False


def team_policy(team: TeamFile, arg: str | None, flags: dict[str, Any]) -> TeamPolicy:
    """The team's policy: the team file's with its ``[policy]`` table, or ``arg`` (--policy)
    with the options of that table it takes (a policy file: its own), and one line on
    stderr naming those left out. The flags (--gamma ...) are the user's own request: a
    policy that has no such option refuses them."""
    table, note = team.policy_options, ""
    if arg is not None and arg != team.policy:
        table, note = fit_table(arg, table)
    policy = choose_policy(arg or team.policy, table, flags)
    if note:  # after the policy is made: a refused flag is the one line an error gets
        print(f"herdteam: note: {note}", file=sys.stderr)
    return policy


async def run_team(req: RunRequest) -> TeamStats:
    from herdteam.runtime.teamfile import load_team_file

    check_port(req.port)
    if req.seed < 0:  # numpy's seeds are >= 0 (match refuses -1 through the world's seed)
        raise ConfigError(f"--seed {req.seed}: seeds are >= 0")
    team = load_team_file(req.team_file)
    policy = team_policy(team, req.policy, dict(req.policy_options))
    check_outputs(policy)
    printer = None if req.quiet else StatusPrinter()
    # `is None`, not `or`: --port 0 is refused above, never taken for "not given"
    port = team.port if req.port is None else req.port
    link = LinkOptions(host=req.host or team.host, port=port)
    runner = TeamRunner(
        team.accounts,
        policy,
        link,
        timing=team.timing,
        seed=req.seed,
        record_dir=record_dir_for(req.record, team.name),
        on_status=printer,
    )
    try:
        return await run_interruptible(runner)
    finally:
        if printer is not None:
            printer.close()


class Interrupt:
    """Ctrl-C (SIGINT) calls ``stop`` once; a second Ctrl-C raises KeyboardInterrupt.

    The handler is the loop's (it wakes the loop from any thread the signal lands on) and
    stops by flags, not by cancelling a task: on Python 3.11 a cancellation can be
    swallowed by ``asyncio.wait_for`` and the team would play on."""

    def __init__(self, stop: Callable[[], None]) -> None:
        self.stop = stop
        self.pressed = False
        self._loop: asyncio.AbstractEventLoop | None = None

    def __enter__(self) -> Interrupt:
        loop = asyncio.get_running_loop()
        with contextlib.suppress(NotImplementedError, RuntimeError, ValueError):
            loop.add_signal_handler(signal.SIGINT, self._on_sigint)
            self._loop = loop
        return self

    def __exit__(self, *exc: object) -> None:
        if self._loop is not None:
            self._loop.remove_signal_handler(signal.SIGINT)

    def _on_sigint(self) -> None:
        if self.pressed:
            raise KeyboardInterrupt  # a second Ctrl-C: out, now
        self.pressed = True
        self.stop()


async def run_interruptible(runner: TeamRunner) -> TeamStats:
    """Run a team; Ctrl-C stops it at once and raises KeyboardInterrupt after."""
    with Interrupt(runner.interrupt) as interrupt:
        stats = await runner.run()
    if interrupt.pressed:
        raise KeyboardInterrupt
    return stats


# --- herdteam match --------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class MatchRequest:
    configs: tuple[Path | str, ...] = ()  # files or bundled configs' names, by simulation
    simulations: int = 1  # of the match, on the same connections (herdteam.cli.matches)
    steps: int | None = None
    seed: int = 0
    policy: str = "learning"
    opponent: str = "baseline"
    policy_options: tuple[tuple[str, Any], ...] = ()
    record: Path | None = Path("runs")
    quiet: bool = False
    timing: TimingOptions = field(default_factory=TimingOptions)
    world_log: Path | None = None  # the server's per-step world log (for `--view`)
    pacing: str | None = None  # "real" or a pacing file: the server spreads perceptions


@dataclass(frozen=True, slots=True)
class TcpTeam:
    """One team of a local match over TCP: its policy, seed, recordings and status."""

    policy: TeamPolicy
    seed: int
    record_dir: Path | None = None
    on_status: Callable[[TeamStatus], None] | None = None


async def play_over_tcp(
    config: WorldConfig,
    teams: Sequence[TcpTeam],
    *,
    timing: TimingOptions | None = None,
    world_log: Path | None = None,
    pacing: str | None = None,
    worlds: Sequence[WorldConfig] | None = None,
) -> tuple[MatchResult, list[TeamStats]]:
    """The bundled server on a free loopback port and one team per config team, each over
    real TCP, in this event loop; Ctrl-C stops all of it (KeyboardInterrupt after).
    ``pacing``: "real" or a pacing file (fake_massim.pacing), else perceptions go at once.
    ``worlds``: a contest match's simulations (MatchServer's), else config's own."""
    from fake_massim.pacing import load_pacing
    from fake_massim.server import MatchServer, ServerOptions

    options_ = ServerOptions(
        host="127.0.0.1",
        port=0,
        start_wait=30.0,
        world_log=world_log,
        pacing=None if pacing is None else load_pacing(pacing),
        pacing_seed=config.seed,
    )
    server = MatchServer(config, options_, worlds=worlds)
    port = await server.start()

    def to_world_log(agent: str, step: int, note: AgentNote) -> None:
        server.annotate(agent, step, note.behaviour, note.role, note.target, note.herd)

    runners = [
        TeamRunner(
            [(a.username, a.password) for a in team_cfg.accounts],
            team.policy,
            LinkOptions(host="127.0.0.1", port=port),
            timing=timing or TimingOptions(),
            seed=team.seed,
            record_dir=team.record_dir,
            on_status=team.on_status,
            # the policies' notes go into the world log too, for the page (--view)
            on_note=to_world_log if world_log is not None else None,
        )
        for team_cfg, team in zip(config.teams, teams, strict=True)
    ]
    server_task = asyncio.create_task(server.run())
    team_tasks = [asyncio.create_task(r.run()) for r in runners]

    def stop() -> None:
        for r in runners:
            r.interrupt()
        server_task.cancel()

    try:
        with Interrupt(stop) as interrupt:
            # the server ends the match; a team that fails (say, a Q-table file it cannot
            # read) ends it too
            await asyncio.wait([server_task, *team_tasks], return_when=asyncio.FIRST_EXCEPTION)
            stats = await asyncio.gather(*team_tasks)
        if interrupt.pressed:
            raise KeyboardInterrupt
        return server_task.result(), list(stats)
    finally:
        server_task.cancel()
        await server.close()
        for t in team_tasks:
            if not t.done():
                t.cancel()
                with contextlib.suppress(BaseException):
                    await t


async def play_match(req: MatchRequest) -> dict[str, Any]:
    from herdteam.cli.matches import load_match_worlds, match_json

    names, worlds = load_match_worlds(req.configs, req.simulations, req.seed, req.steps)
    config = worlds[0]
    ours_cfg, theirs_cfg = config.teams
    record = req.record
    policies = [choose_policy(req.policy, {}, dict(req.policy_options)),
                choose_policy(req.opponent, {}, {})]
    for policy in policies:
        check_outputs(policy)
    printer = None if req.quiet else StatusPrinter(f"[{ours_cfg.name}] ")
    teams = [
        TcpTeam(
            policy,
            seed,
            record_dir_for(record, team.name) if record else None,
            printer if team is ours_cfg else None,
        )
        for team, policy, seed in (
            (ours_cfg, policies[0], req.seed),
            (theirs_cfg, policies[1], req.seed + 1),
        )
    ]
    try:
        result, stats = await play_over_tcp(
            config, teams, timing=req.timing, world_log=req.world_log, pacing=req.pacing,
            worlds=worlds if len(worlds) > 1 else None,
        )
    finally:
        if printer is not None:
            printer.close()
    ours, theirs = stats
    totals = result.totals
    winner = result.winner
    return {
        "config": ", ".join(names),
        "steps": result.steps,
        "simulations": len(result.simulations),
        "teams": {"ours": ours_cfg.name, "theirs": theirs_cfg.name},
        "policy": req.policy,
        "opponent": req.opponent,
        "score": {"ours": totals[0], "theirs": totals[1]},
        "winner": "ours" if winner == ours_cfg.name else "theirs" if winner else "draw",
        "seconds": round(result.seconds, 3),
        "steps_per_second": round(result.steps / result.seconds, 1) if result.seconds else None,
        # actions of ours the server did not get in time (what a real server would skip)
        "missed_deadlines": result.missed_by_team[0],
        "missed_deadlines_theirs": result.missed_by_team[1],
        "reconnects": ours.reconnects,
        "ours": stats_json(ours),
        "theirs": stats_json(theirs),
        "tables": tables_json(teams[0].policy),
        **match_json(result, names, ours_cfg.name),
    }


def tables_json(policy: TeamPolicy) -> dict[str, Any] | None:
    """Which Q-tables a learning team played with (None for a policy without tables)."""
    from herdteam.learning.knowledge import Knowledge
    from herdteam.learning.shipped import shipped_path

    knowledge = getattr(policy, "knowledge", None)
    if not isinstance(knowledge, Knowledge):
        return None
    path = getattr(getattr(policy, "config", None), "qtables", None)
    shipped = shipped_path()
    return {
        "file": str(path) if path is not None else None,
        "shipped": path is not None and shipped is not None and Path(path) == shipped,
        "note": getattr(policy, "tables_note", ""),
        **knowledge.summary(),
    }
