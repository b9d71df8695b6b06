"""``herdteam view RECORDING [-o game.html] [--png STEP[,STEP...]] [--sim N]``."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from herdteam.errors import ConfigError, ResultsError
from herdteam.files import check_writable

if TYPE_CHECKING:
    from herdteam.view.game import Game


@dataclass(frozen=True, slots=True)
class ViewResult:
    game: Game
    page: Path
    page_bytes: int
    pngs: tuple[Path, ...]
    seconds: float

    def describe(self) -> str:
        g = self.game
        lines = [
            f"wrote {self.page} ({_size(self.page_bytes)}): {g.kind.value}, {g.frames} steps, "
            f"{g.width}x{g.height}, {len(g.agents)} agents, {len(g.cow_ids)} cows, "
            f"{len(g.notes)} annotation changes, in {self.seconds:.1f} s"
        ]
        lines += [f"wrote {p}" for p in self.pngs]
        return "\n".join(lines)


def _size(n: int) -> str:
    if n >= 1 << 20:
        return f"{n / (1 << 20):.1f} MiB"
    return f"{n / 1024:.1f} KiB" if n >= 1024 else f"{n} bytes"


def parse_steps(text: str) -> list[int]:
    """``"0,100,-1"`` -> [0, 100, -1]; negative steps count from the end."""
    try:
        steps = [int(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise ConfigError(f"--png {text!r}: expected steps like 0,100,250") from None
    if not steps:
        raise ConfigError("--png: give at least one step")
    return steps


def png_path(page: Path, step: int) -> Path:
    return page.with_name(f"{page.stem}.step{step}.png")


def write_game(game: Game, out: Path, png_steps: Sequence[int] = ()) -> ViewResult:
    """Write the page (and PNG frames beside it) for a game already loaded."""
    from herdteam.view.page import render_page
    from herdteam.view.png import render_png

    start = time.perf_counter()
    frames = []
    for s in png_steps:
        t = s + game.frames if s < 0 else s
        if not 0 <= t < game.frames:
            raise ConfigError(f"--png {s}: the game has steps 0..{game.frames - 1}")
        frames.append(t)
    data = render_page(game).encode("utf-8")
    pngs = []
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_bytes(data)
        for t in frames:
            path = png_path(out, t)
            path.write_bytes(render_png(game, t))
            pngs.append(path)
    except OSError as exc:
        raise ResultsError(f"cannot write {exc.filename or out}: {exc.strerror}") from None
    return ViewResult(game, out, len(data), tuple(pngs), time.perf_counter() - start)


def view_recording(
    recording: Path, out: Path, png_steps: Sequence[int] = (), sim: int = 1
) -> ViewResult:
    from herdteam.view.load import load_game

    start = time.perf_counter()
    game = load_game(recording, sim=sim)
    result = write_game(game, out, png_steps)
    return ViewResult(
        game, result.page, result.page_bytes, result.pngs, time.perf_counter() - start
    )


def _sim_number(path: Path) -> int:
    return int(path.stem.rsplit(".sim", 1)[1])


def match_with_view(args: argparse.Namespace, play: Callable[[argparse.Namespace], int]) -> int:
    """``herdteam match --view PAGE``: play with the server's world log switched on (into
    a temporary folder), then write the page of each simulation played."""
    import tempfile

    from herdteam.view.load import load_game

    page = Path(args.view)
    check_writable(page, "the page")  # before the game, which may be long
    with tempfile.TemporaryDirectory(prefix="herdteam-view-") as tmp:
        log = Path(tmp) / "world.jsonl"
        code = play(argparse.Namespace(**{**vars(args), "view": None, "world_log": log}))
        logs = (
            [log] if log.exists() else sorted(Path(tmp).glob("world.sim*.jsonl"), key=_sim_number)
        )
        for i, path in enumerate(logs, start=1):
            out = page if len(logs) == 1 else page.with_name(f"{page.stem}.sim{i}{page.suffix}")
            result = write_game(load_game(path), out)
            # --json keeps stdout one JSON object
            print(result.describe(), file=sys.stderr if args.json else sys.stdout)
    return code


def _same_file(a: Path, b: Path) -> bool:
    """The same file, also through a symlink or another spelling of its path."""
    try:
        return a.exists() and b.exists() and a.samefile(b)
    except OSError:
        return False


def _cmd_view(args: argparse.Namespace) -> int:
    if _same_file(Path(args.recording), Path(args.output)):  # the page would replace it
        raise ConfigError(f"-o {args.output}: that is the recording itself; give another page")
    steps = parse_steps(args.png) if args.png is not None else []
    result = view_recording(Path(args.recording), Path(args.output), steps, args.sim)
    for w in result.game.warnings:
        print(f"herdteam: warning: {w}", file=sys.stderr)
    print(result.describe())
    return 0


def add_view_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "view",
        help="a game as one self-contained HTML page (board, replay controls, score chart)",
        description="Write a game as one HTML page that works opened from disk. RECORDING is "
        "a fake_massim world log (--world-log), a real server's world trace "
        "(*.jsonl.gz), a folder of our team's <account>.session.jsonl[.gz] recordings "
        "or one of them, or a raw <account>.conn<n>.recv stream.",
    )
    p.add_argument("recording", help="world log, world trace, session recording(s) or .recv")
    p.add_argument("-o", "--output", default="game.html", help="the page (default game.html)")
    p.add_argument(
        "--png",
        metavar="STEP[,STEP...]",
        help="also write still frames <page>.step<N>.png (negative: from the end)",
    )
    p.add_argument("--sim", type=int, default=1, help="which simulation of a recording (1-based)")
    p.set_defaults(func=_cmd_view)
