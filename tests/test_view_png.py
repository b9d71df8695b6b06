"""`--png` still frames: valid PNG files whose pixels show the board at that step."""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np
import pytest

from herdteam.view import palette
from herdteam.view.load import load_game
from herdteam.view.png import CAPTION_HEIGHT, encode_png, render_board, render_frame, render_png
from tests.viewdata import RecordedGame, play_and_record


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> RecordedGame:
    return play_and_record(tmp_path_factory.mktemp("view-game"))


def _read_png(data: bytes) -> np.ndarray:
    """A strict reader for what encode_png writes (RGB, 8 bit, filter 0), checking CRCs."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    at, chunks = 8, {}
    while at < len(data):
        (length,) = struct.unpack(">I", data[at : at + 4])
        kind, body = data[at + 4 : at + 8], data[at + 8 : at + 8 + length]
        (crc,) = struct.unpack(">I", data[at + 8 + length : at + 12 + length])
        assert crc == zlib.crc32(kind + body), kind
        chunks[kind] = body
        at += 12 + length
    assert list(chunks) == [b"IHDR", b"IDAT", b"IEND"]
    w, h, depth, colour, _, _, _ = struct.unpack(">IIBBBBB", chunks[b"IHDR"])
    assert (depth, colour) == (8, 2)
    rows = np.frombuffer(zlib.decompress(chunks[b"IDAT"]), dtype=np.uint8).reshape(h, 1 + 3 * w)
    assert (rows[:, 0] == 0).all()
    return rows[:, 1:].reshape(h, w, 3)


def _at(img: np.ndarray, cell: tuple[int, int], size: int, top: int = 0) -> tuple[int, ...]:
    x, y = cell
    return tuple(int(v) for v in img[top + y * size + size // 2, x * size + size // 2])


def test_png_round_trips_the_frame(recorded: RecordedGame) -> None:
    game = load_game(recorded.world_log)
    frame = render_frame(game, 30)
    assert (_read_png(encode_png(frame)) == frame).all()
    assert render_png(game, 30) == encode_png(frame)


def test_png_opens_in_pillow_too(recorded: RecordedGame) -> None:
    image = pytest.importorskip("PIL.Image", reason="Pillow (with the plot extra) is absent")
    import io

    game = load_game(recorded.world_log)
    with image.open(io.BytesIO(render_png(game, 5))) as im:
        assert im.mode == "RGB"
        assert (np.asarray(im) == render_frame(game, 5)).all()


def test_frame_shows_agents_cows_obstacles_and_corrals(recorded: RecordedGame) -> None:
    game = load_game(recorded.world_log)
    size = palette.cell_size(game.width, game.height)
    step = 44
    img = _read_png(render_png(game, step))
    assert img.shape == (CAPTION_HEIGHT + 20 * size, 24 * size, 3)
    agents = recorded.agents[step]
    for i, cell in enumerate(agents):
        if agents.count(cell) == 1:
            assert _at(img, cell, size, CAPTION_HEIGHT) == palette.TEAM[0 if i < 3 else 1]
    for cell in recorded.cows[step].values():
        if cell not in agents:
            assert _at(img, cell, size, CAPTION_HEIGHT) == palette.COW
    assert _at(img, (12, 9), size, CAPTION_HEIGHT) == palette.OBSTACLE
    free = {(x, y) for x in range(24) for y in range(20)} - set(agents)
    free -= set(recorded.cows[step].values())
    assert (
        _at(img, sorted(free & {(0, 19), (1, 19), (2, 19)})[0], size, CAPTION_HEIGHT)
        == (palette.CORRAL[0])
    )
    # the caption: the two scores in the teams' colours, and it changes with the step
    caption = img[:CAPTION_HEIGHT].reshape(-1, 3)
    for team in (0, 1):
        assert (caption == palette.TEAM[team]).all(axis=1).any()
    assert not (render_frame(game, 0)[:CAPTION_HEIGHT] == img[:CAPTION_HEIGHT]).all()


def test_team_frame_greys_the_unseen_and_marks_targets(recorded: RecordedGame) -> None:
    game = load_game(recorded.sessions)
    size = palette.cell_size(game.width, game.height)
    step = 12
    board = render_board(game, step)
    unseen = [(x, y) for x in range(24) for y in range(20) if (x, y) not in recorded.seen[step]]
    assert unseen
    for cell in unseen:
        assert _at(board, cell, size) == palette.UNSEEN
    for account in recorded.accounts:
        note = [n for n in recorded.notes[account] if n.step <= step][-1]
        tx, ty = note.target
        assert tuple(board[ty * size + 1, tx * size + 1]) == palette.behaviour_colour(
            note.behaviour
        )
    # the world log carries no annotations: nothing is marked there
    plain = render_board(load_game(recorded.world_log), step)
    behaviour_colours = set(palette.BEHAVIOUR.values())
    assert not any(tuple(int(v) for v in px) in behaviour_colours for px in plain.reshape(-1, 3))


def test_real_trace_frame(tmp_path: Path) -> None:
    trace = Path(__file__).resolve().parents[2] / "shared" / "world-traces" / "lb700-1.jsonl.gz"
    if not trace.exists():
        pytest.skip(f"{trace} not found (../shared is absent)")
    game = load_game(trace)
    size = palette.cell_size(70, 70)
    img = render_board(game, 700)
    cows = [tuple(c) for c in game.cow_pos[700].tolist() if c[0] >= 0]
    agents = [tuple(c) for c in game.agent_pos[700].tolist()]
    inside = [c for c in cows if 55 <= c[0] <= 69 and c[1] <= 14 and c not in agents]
    assert len(inside) >= 30  # the bot team's 32 points at the end
    assert all(_at(img, c, size) == palette.COW for c in inside)


def test_png_of_an_annotated_world_log_draws_the_rings(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The same game with and without annotation records in its world log: the frame
    differs exactly by the notes' drawing (target rings, herd rings, lines, labels)."""
    from herdteam.cli import main
    from herdteam.view.cli import png_path

    annotated = play_and_record(tmp_path / "notes", world_notes=True)
    plain = play_and_record(tmp_path / "plain")
    step = 17  # the notes of step 15 are in force
    images = []
    for rec in (annotated, plain):
        page = rec.world_log.with_suffix(".html")
        assert main(["view", str(rec.world_log), "-o", str(page), "--png", str(step)]) == 0
        assert "annotation changes" in capsys.readouterr().out
        images.append(_read_png(png_path(page, step).read_bytes())[CAPTION_HEIGHT:])
    with_notes, without = images
    assert annotated.agents == plain.agents  # one game, twice
    size = palette.cell_size(24, 20)
    notes = {a: [n for n in annotated.notes[a] if n.step <= step][-1] for a in annotated.accounts}
    colours = {palette.behaviour_colour(n.behaviour) for n in notes.values()}
    for note in notes.values():
        tx, ty = note.target  # a thick ring: its corner pixel, which no agent disc reaches
        corner = (ty * size + 1, tx * size + 1)
        assert tuple(int(v) for v in with_notes[corner]) in colours
        assert tuple(int(v) for v in without[corner]) not in colours
    targets = {n.target for n in notes.values()}
    cows = annotated.cows[step]
    herd_cells = {cows[c] for n in notes.values() for c in n.herd if c in cows} - targets
    assert herd_cells, "no herd cow to look at"
    for x, y in herd_cells:  # a thin ring around the cow's cell
        border = np.concatenate([
            with_notes[y * size, x * size : (x + 1) * size],
            with_notes[(y + 1) * size - 1, x * size : (x + 1) * size],
        ])
        ringed = sum(tuple(int(v) for v in px) in colours for px in border)
        assert ringed >= len(border) // 2, (x, y)
        plain_border = without[y * size, x * size : (x + 1) * size]
        assert not any(tuple(int(v) for v in px) in colours for px in plain_border)
    # nothing else changed: every pixel that differs has a note's colour
    differs = (with_notes != without).any(axis=2)
    assert differs.any()
    assert all(tuple(int(v) for v in px) in colours for px in with_notes[differs])
