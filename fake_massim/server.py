"""A MASSIM-2008-compatible match server over asyncio, on top of the pure world core.

One :class:`MatchServer` serves one match (one or more simulations) to the accounts of a
:class:`~fake_massim.config.WorldConfig`. It speaks the bytes a real server speaks
(``herdteam.protocol.codec.encode``), and follows the real server's rules where the
documents are silent: a per-account message counter for ids, a step timeout plus a
grace period, the first valid action wins, wrong ids are ignored, reconnecting gets the
running simulation's sim-start again (the same bytes) and then the next request, and a
second login for an account replaces the first.

Unlike the real server it starts a step as soon as every agent that was asked has
answered (fast clients get fast games), it never waits for an agent that is not
connected, and bad clients cannot hurt the match: a client that does not authenticate
in time, floods, sends oversize frames or stops reading is logged and dropped; garbage
frames are logged and ignored. Nothing here busy-waits.
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from fake_massim.config import WorldConfig
from fake_massim.core import World, simulation_rng
from fake_massim.pacing import Pacing

if TYPE_CHECKING:
    from fake_massim.worldlog import WorldLogWriter
from herdteam.errors import ConfigError, FrameTooLarge, ProtocolError
from herdteam.protocol.codec import decode_agent_message, encode
from herdteam.protocol.framing import FrameBuffer, frame
from herdteam.protocol.messages import (
    Action,
    AuthRequest,
    AuthResponse,
    AuthResult,
    Bye,
    Direction,
    Ping,
    Pong,
    RequestAction,
    SimEnd,
    SimResult,
)

log = logging.getLogger("fake_massim")


class DropLog:
    """Logs the first few events of each kind per window, then one summary per window.

    A flood of bad clients (thousands of connect/garbage/drop cycles) must not flood the
    log: each kind ("dropped: flooding", "bad frame", ...) gets ``burst`` lines per
    ``window`` seconds; the rest is counted and summarised when the window ends or at
    :meth:`flush`.
    """

    def __init__(
        self, burst: int = 5, window: float = 10.0, clock: Callable[[], float] = time.monotonic
    ) -> None:
        self.burst, self.window = burst, window
        self.clock = clock  # injected: a test's own clock decides when a window ends
        self._start = clock()
        self._seen: dict[str, int] = {}
        self._level: dict[str, int] = {}

    def event(self, kind: str, level: int, message: str, *args: object) -> None:
        now = self.clock()
        if now - self._start >= self.window:
            self.flush()
            self._start = now
        n = self._seen.get(kind, 0) + 1
        self._seen[kind] = n
        self._level[kind] = max(level, self._level.get(kind, logging.NOTSET))
        if n <= self.burst:
            log.log(level, message, *args)

    def flush(self) -> None:
        """Summarise what the window held back."""
        for kind, n in sorted(self._seen.items()):
            if n > self.burst:
                log.log(
                    self._level[kind],
                    "%d more like that in %.0f s: %s", n - self.burst, self.window, kind,
                )
        self._seen.clear()
        self._level.clear()


def now_ms() -> int:
    return int(time.time() * 1000)


@dataclass(frozen=True, slots=True)
class ServerOptions:
    host: str = "127.0.0.1"
    port: int = 12300
    loose: bool = False  # write a loss as result="loose", as the real server does
    ping: bool = True  # answer pings (a real server has them disabled)
    start_wait: float | None = None  # start after this many seconds even if not all came
    auth_timeout: float = 10.0  # a connection must authenticate within this
    max_frame: int = 65536  # the real config's maxpacketlength
    # beyond this a client counts as flooding; a legitimate one sends one action per step,
    # and a fast match runs several hundred steps per second
    max_frames_per_second: int = 5000
    max_write_buffer: int = 4 << 20  # a client that stops reading is dropped past this
    step_timeout_ms: int | None = None  # None: the config's
    grace_ms: int | None = None
    world_log: Path | None = None
    pacing: Pacing | None = None  # spread each team's perceptions as a real server does
    pacing_seed: int = 0


@dataclass(slots=True)
class SimulationOutcome:
    index: int
    steps: int
    scores: tuple[int, ...]
    winner: str | None  # None: a draw


@dataclass(slots=True)
class MatchResult:
    teams: tuple[str, ...]
    simulations: list[SimulationOutcome] = field(default_factory=list)
    steps: int = 0
    seconds: float = 0.0
    missed_actions: int = 0
    missed_by_team: list[int] = field(default_factory=list)
    dropped_clients: int = 0
    bad_frames: int = 0
    logins: int = 0

    @property
    def totals(self) -> tuple[int, ...]:
        return tuple(sum(s.scores[t] for s in self.simulations) for t in range(len(self.teams)))

    @property
    def winner(self) -> str | None:
        wins = [0] * len(self.teams)
        for s in self.simulations:
            if s.winner is not None:
                wins[self.teams.index(s.winner)] += 1
        if len(self.teams) < 2 or wins[0] == wins[1]:
            return None if len(self.teams) > 1 else self.teams[0]
        return self.teams[int(np.argmax(wins))]

    def to_json(self) -> dict[str, Any]:
        return {
            "teams": list(self.teams),
            "scores": dict(zip(self.teams, self.totals, strict=True)),
            "winner": self.winner,
            "simulations": [dataclasses.asdict(s) for s in self.simulations],
            "steps": self.steps,
            "seconds": round(self.seconds, 3),
            "steps_per_second": round(self.steps / self.seconds, 1) if self.seconds else None,
            "missed_actions": self.missed_actions,
            "missed_by_team": dict(zip(self.teams, self.missed_by_team, strict=False)),
            "dropped_clients": self.dropped_clients,
            "bad_frames": self.bad_frames,
            "logins": self.logins,
        }


class _Client:
    """One TCP connection; sends never block the match (a slow reader gets dropped)."""

    def __init__(
        self, writer: asyncio.StreamWriter, limit: int, drops: DropLog | None = None
    ) -> None:
        self.writer = writer
        self.limit = limit
        self.drops = drops or DropLog()
        self.stalled = False  # dropped because it stopped reading
        peer = writer.get_extra_info("peername")
        self.peer = f"{peer[0]}:{peer[1]}" if isinstance(peer, tuple) else str(peer)
        self.account: str | None = None
        self.closed = False

    def send(self, payload: bytes) -> bool:
        if self.closed:
            return False
        transport = self.writer.transport
        if transport.is_closing():
            self.closed = True
            return False
        if transport.get_write_buffer_size() > self.limit:
            self.drops.event(
                "dropped: stopped reading", logging.WARNING,
                "%s (%s) stopped reading; dropping it", self.peer, self.account,
            )
            self.stalled = True
            self.close()
            return False
        self.writer.write(frame(payload))
        return True

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            self.writer.close()


@dataclass(slots=True)
class _StepState:
    # A bare future, not an Event + wait_for: wait_for wraps the wait in a new Task every
    # step, and waking through it costs extra loop iterations after the last answer.
    done: asyncio.Future[None]
    request_ids: dict[str, str] = field(default_factory=dict)  # account -> id asked
    actions: dict[str, Direction] = field(default_factory=dict)
    unsent: int = 0  # perceptions still held back by the pacing

    def finish(self) -> None:
        if not self.done.done():
            self.done.set_result(None)


class MatchServer:
    """Serves one match; ``await start()`` then ``await run()``.

    ``config`` gives the accounts, the timing and, by default, the world of each of its
    ``simulations``; ``worlds`` (a contest match, :func:`fake_massim.matches.match_worlds`)
    plays simulation k on ``worlds[k]`` instead, on the same connections: every world
    must have ``config``'s accounts.

    ``drops``: the log throttle for bad clients (default: a :class:`DropLog` of 5 lines
    per kind per 10 s on ``time.monotonic``; a test passes one on its own clock)."""

    def __init__(
        self,
        config: WorldConfig,
        options: ServerOptions | None = None,
        *,
        drops: DropLog | None = None,
        worlds: Sequence[WorldConfig] | None = None,
    ) -> None:
        self.config = config
        self.worlds = tuple(worlds) if worlds else (config,) * config.simulations
        for k, world in enumerate(self.worlds):
            if [t.accounts for t in world.teams] != [t.accounts for t in config.teams]:
                raise ConfigError(f"simulation {k + 1} ({world.name}): other accounts")
        self.options = options or ServerOptions()
        self.accounts = {
            acc.username: (t, acc) for t, team in enumerate(config.teams) for acc in team.accounts
        }
        self.clients: dict[str, _Client] = {}
        self.result = MatchResult(teams=tuple(t.name for t in config.teams))
        self.result.missed_by_team = [0] * len(config.teams)
        self._all_connected = asyncio.Event()
        self._server: asyncio.Server | None = None
        self._sim_start: dict[str, bytes] = {}  # account -> bytes of the running sim-start
        self._step: _StepState | None = None
        self._counter = 0  # the per-account message id counter (same for every account)
        self._tasks: set[asyncio.Task[None]] = set()
        self._pacing_rng = np.random.default_rng([self.options.pacing_seed, 0x9ACE])
        self.drops = drops if drops is not None else DropLog()
        self.world: World | None = None
        self._world_log: WorldLogWriter | None = None  # the running simulation's

    @property
    def timeout_ms(self) -> int:
        return self.options.step_timeout_ms or self.config.step_timeout_ms

    @property
    def grace_ms(self) -> int:
        g = self.options.grace_ms
        return self.config.grace_ms if g is None else g

    # --- lifecycle ----------------------------------------------------------------------

    async def start(self) -> int:
        """Listen; returns the port (useful with port 0)."""
        self._server = await asyncio.start_server(
            self._accept, self.options.host, self.options.port, limit=1 << 16
        )
        port: int = self._server.sockets[0].getsockname()[1]
        log.info("listening on %s:%d", self.options.host, port)
        return port

    async def close(self) -> None:
        """Stop listening, close every connection and wait for their tasks to end."""
        if self._server is not None:
            self._server.close()
        for client in list(self.clients.values()):
            client.close()
        tasks = list(self._tasks)
        for task in tasks:
            task.cancel()
        if tasks:
            await asyncio.gather(*tasks, return_exceptions=True)
        if self._server is not None:
            with contextlib.suppress(Exception):
                await self._server.wait_closed()
        self.drops.flush()

    def drop(self, username: str) -> bool:
        """Close an account's connection (for fault-injection tests and operators)."""
        client = self.clients.get(username)
        if client is None:
            return False
        client.close()
        return True

    def annotate(
        self,
        agent: str,
        step: int,
        behaviour: str | None = None,
        role: str | None = None,
        target: tuple[int, int] | None = None,
        herd: Sequence[str] = (),
    ) -> bool:
        """Put a team's note on what ``agent`` does from ``step`` on into the world log
        (``ServerOptions.world_log``), for a team in this process (``herdteam match
        --view``). Only for the step being played: a late note may belong to a step or
        simulation the log has moved past. False if nothing was written."""
        logger, world = self._world_log, self.world
        if logger is None or world is None or self._step is None:
            return False
        if step != world.step_index or agent not in self.accounts:
            return False
        logger.annotate(agent, step, behaviour, role, target, herd)
        return True

    async def run(self) -> MatchResult:
        """Wait for the agents, play every simulation, say bye, close."""
        await self._wait_for_agents()
        started = time.perf_counter()
        for sim, world in enumerate(self.worlds):
            await self._play_simulation(sim, world)
        self.result.seconds = time.perf_counter() - started
        bye = encode(Bye(now_ms()))
        for client in list(self.clients.values()):
            client.send(bye)
        await asyncio.sleep(0.05)  # let the byes drain before closing
        await self.close()
        return self.result

    async def _wait_for_agents(self) -> None:
        if not self.accounts:
            return
        wait = self.options.start_wait
        if wait is None:
            await self._all_connected.wait()
            return
        with contextlib.suppress(TimeoutError):
            await asyncio.wait_for(self._all_connected.wait(), wait)
        missing = sorted(set(self.accounts) - set(self.clients))
        if missing:
            log.warning("starting without %s", ", ".join(missing))

    # --- one simulation -----------------------------------------------------------------

    async def _play_simulation(self, sim: int, config: WorldConfig) -> None:
        world = World(config, simulation_rng(config, sim))
        self.world = world
        sim_id = str(self._counter)
        self._sim_start.clear()
        for agent in world.agents:
            msg = world.sim_start_for(agent.index, sim_id=sim_id, timestamp=now_ms())
            self._sim_start[agent.username] = encode(msg)
        for name, data in self._sim_start.items():
            if name in self.clients:
                self.clients[name].send(data)
        logger = None
        if self.options.world_log is not None:
            from fake_massim.worldlog import WorldLogWriter

            path = self.options.world_log
            if len(self.worlds) > 1:
                path = path.with_name(f"{path.stem}.sim{sim}{path.suffix}")
            logger = WorldLogWriter.open(path, world)
            logger.record(world)  # the initial state (played 0), as the format says
        self._world_log = logger
        try:
            while not world.finished:
                self._counter += 1
                await self._play_step(world, str(self._counter))
                if logger is not None:
                    logger.record(world)
        finally:
            self._world_log = None
            if logger is not None:
                logger.close()
        self._counter += 1
        self._end_simulation(world, sim)
        self._counter += 1  # the next sim-start's id, as the real server counts
        self._sim_start.clear()

    async def _play_step(self, world: World, request_id: str) -> None:
        loop = asyncio.get_running_loop()
        state = _StepState(loop.create_future())
        self._step = state
        delays = self._pacing_delays(world)
        held: list[int] = []
        for agent in world.agents:
            if delays is None or delays[agent.index] <= 0:
                self._send_request(state, world, agent.index, request_id)
            else:
                held.append(agent.index)
        # Held perceptions are timed from here, after the step's first ones went out: the
        # offsets are spacings from the first perception, so none goes early, however
        # long the sending took (scheduled before it, they could, on a loaded machine).
        for index in held:
            assert delays is not None  # only pacing holds perceptions back
            state.unsent += 1
            loop.call_later(delays[index], self._send_held, state, world, index, request_id)
        self._check_done(state)
        last = 0.0 if delays is None else float(delays.max())
        wait = last + (self.timeout_ms + self.grace_ms) / 1000.0
        timer = loop.call_later(wait, state.finish)
        try:
            await state.done
        finally:
            timer.cancel()
        self._step = None
        for name in state.request_ids:
            if name not in state.actions:
                self.result.missed_actions += 1
                self.result.missed_by_team[self.accounts[name][0]] += 1
        actions = {world.agent_index(name): direction for name, direction in state.actions.items()}
        world.step(actions)
        self.result.steps += 1

    def _pacing_delays(self, world: World) -> np.ndarray | None:
        """Seconds to hold back each agent's perception this step (None: send at once)."""
        pacing = self.options.pacing
        if pacing is None:
            return None
        delays = np.zeros(len(world.agents))
        for t, team in enumerate(self.config.teams):
            members = [a.index for a in world.agents if a.team == t]
            delays[members] = pacing.draw(self._pacing_rng, team.size)
        return delays

    def _send_request(self, state: _StepState, world: World, index: int, request_id: str) -> None:
        agent = world.agents[index]
        client = self.clients.get(agent.username)
        if client is None:
            return
        # As the real server: the deadline is this message's own timestamp plus the timeout.
        sent = now_ms()
        p = world.perception(index, sent + self.timeout_ms)
        if p.request_id != request_id:  # the core counts steps, we count messages
            p = dataclasses.replace(p, request_id=request_id)
        if client.send(encode(RequestAction(p, sent))):
            state.request_ids[agent.username] = request_id

    def _send_held(self, state: _StepState, world: World, index: int, request_id: str) -> None:
        state.unsent -= 1
        if state.done.done():
            return
        self._send_request(state, world, index, request_id)
        self._check_done(state)

    def _check_done(self, state: _StepState) -> None:
        if state.unsent:
            return  # the pacing still holds perceptions back
        for name in state.request_ids:
            if name not in state.actions and name in self.clients:
                return  # still waiting for someone connected
        state.finish()

    def _end_simulation(self, world: World, sim: int) -> None:
        scores = world.scores
        names = self.result.teams
        winner = None
        if len(names) == 2 and scores[0] != scores[1]:
            winner = names[0] if scores[0] > scores[1] else names[1]
        elif len(names) == 1:
            winner = names[0]
        self.result.simulations.append(
            SimulationOutcome(sim, world.step_index, tuple(scores[: len(names)]), winner)
        )
        for agent in world.agents:
            client = self.clients.get(agent.username)
            if client is None:
                continue
            mine = scores[agent.team]
            if winner is None:
                result = SimResult.DRAW
            else:
                result = SimResult.WIN if winner == agent.team_name else SimResult.LOSE
            client.send(encode(SimEnd(mine, result, now_ms()), loose=self.options.loose))
        log.info("simulation %d ended after %d steps: %s", sim, world.step_index, scores)

    # --- connections --------------------------------------------------------------------

    def _accept(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        # A plain callback that owns the connection's task: handed a coroutine instead,
        # asyncio (3.11) would call task.exception() on a task cancelled before it ran
        # and log a CancelledError traceback at shutdown.
        task = asyncio.get_running_loop().create_task(self._on_connect(reader, writer))
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)

    async def _on_connect(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        client = _Client(writer, self.options.max_write_buffer, self.drops)
        try:
            await self._serve(client, reader)
        except (ConnectionError, OSError) as exc:
            self.drops.event(
                "connection error", logging.INFO,
                "%s (%s): connection error: %s", client.peer, client.account, exc,
            )
        except asyncio.CancelledError:
            pass  # the server is closing: end this connection quietly
        finally:
            self._forget(client)
            client.close()

    async def _serve(self, client: _Client, reader: asyncio.StreamReader) -> None:
        buf = FrameBuffer(self.options.max_frame)
        window_start, window_frames = time.monotonic(), 0
        deadline = time.monotonic() + self.options.auth_timeout
        while not client.closed:
            timeout = None if client.account else max(0.0, deadline - time.monotonic())
            try:
                chunk = await asyncio.wait_for(reader.read(65536), timeout)
            except TimeoutError:
                self.drops.event(
                    "dropped: no authentication", logging.INFO,
                    "%s: no authentication within %.1f s; dropped", client.peer, timeout,
                )
                self.result.dropped_clients += 1
                return
            if not chunk:
                return  # EOF: the peer closed
            items = buf.feed(chunk)
            window_frames += len(items)
            if time.monotonic() - window_start >= 1.0:
                window_start, window_frames = time.monotonic(), len(items)
            if window_frames > self.options.max_frames_per_second:
                self.drops.event(
                    "dropped: flooding", logging.WARNING,
                    "%s (%s): flooding; dropped", client.peer, client.account,
                )
                self.result.dropped_clients += 1
                return
            for item in items:
                if isinstance(item, FrameTooLarge):
                    self.drops.event(
                        "dropped: oversize frame", logging.WARNING,
                        "%s (%s): oversize frame; dropped", client.peer, client.account,
                    )
                    self.result.dropped_clients += 1
                    return
                self._on_frame(client, item)

    def _on_frame(self, client: _Client, data: bytes) -> None:
        try:
            msg = decode_agent_message(data)
        except ProtocolError as exc:
            self.result.bad_frames += 1
            self.drops.event(
                "bad frame", logging.INFO,
                "%s (%s): ignored a bad frame: %s", client.peer, client.account, exc.reason,
            )
            return
        if isinstance(msg, AuthRequest):
            self._on_auth(client, msg)
        elif client.account is None:
            self.drops.event(
                "message before authentication", logging.INFO,
                "%s: %s before authentication; ignored", client.peer, type(msg).__name__,
            )
        elif isinstance(msg, Action):
            self._on_action(client, msg)
        elif isinstance(msg, Ping) and self.options.ping:
            client.send(encode(Pong(msg.payload, now_ms())))

    def _on_auth(self, client: _Client, msg: AuthRequest) -> None:
        if client.account is not None:
            return  # already logged in on this connection
        known = self.accounts.get(msg.username)
        if known is None or known[1].password != msg.password:
            self.drops.event(
                "authentication failed", logging.INFO,
                "%s: authentication failed for %r", client.peer, msg.username,
            )
            client.send(encode(AuthResponse(AuthResult.FAIL, now_ms())))
            client.close()
            return
        old = self.clients.get(msg.username)
        if old is not None and old is not client:
            log.info(
                "%s logged in again from %s; closing the older connection",
                msg.username,
                client.peer,
            )
            old.account = None
            old.close()
        client.account = msg.username
        self.clients[msg.username] = client
        self.result.logins += 1
        client.send(encode(AuthResponse(AuthResult.OK, now_ms())))
        running = self._sim_start.get(msg.username)
        if running is not None:
            client.send(running)  # the original bytes, old timestamp (as the real server)
        if set(self.clients) >= set(self.accounts):
            self._all_connected.set()

    def _on_action(self, client: _Client, msg: Action) -> None:
        state = self._step
        name = client.account
        if state is None or name is None:
            return
        if state.request_ids.get(name) != msg.request_id or name in state.actions:
            return  # wrong id or a second answer: the first valid one wins
        state.actions[name] = msg.direction
        self._check_done(state)

    def _forget(self, client: _Client) -> None:
        if client.stalled:
            self.result.dropped_clients += 1
        name = client.account
        if name is not None and self.clients.get(name) is client:
            del self.clients[name]
            self._all_connected.clear()
            if self._step is not None:
                self._check_done(self._step)  # do not wait for an agent that is gone
