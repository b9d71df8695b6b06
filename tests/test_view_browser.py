"""The `herdteam view` page in a real browser: headless Chromium opens it from disk, the
test moves the slider with the keyboard and checks what the canvas shows (pixel colours at
known cells), the score text, play/pause, speed, and that the page fetches nothing.
Screenshots are kept in test-artifacts/view/ (printed)."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from herdteam.cli import main
from herdteam.view import palette
from herdteam.view.load import load_game
from herdteam.view.png import render_board
from tests.browser import BrowserUnavailable, start_chromium
from tests.sync import HANG, wait_until
from tests.viewdata import RecordedGame, play_and_record

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[1]
ARTIFACTS = ROOT / "test-artifacts" / "view"


@pytest.fixture(scope="module")
def browser(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    try:
        driver = start_chromium(tmp_path_factory.mktemp("chromium-profile"))
    except BrowserUnavailable as exc:
        pytest.skip(f"no headless browser: {exc}")
    yield driver
    driver.quit()


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> RecordedGame:
    return play_and_record(tmp_path_factory.mktemp("view-game"))


def _page(recording: Path, out: Path, capsys: pytest.CaptureFixture[str]) -> Path:
    assert main(["view", str(recording), "-o", str(out)]) == 0
    assert f"wrote {out} (" in capsys.readouterr().out
    return out


def _open(driver: Any, page: Path) -> dict[str, Any]:
    driver.get(page.as_uri())
    deadline = time.monotonic() + HANG  # only a page that never loads gets there
    while time.monotonic() < deadline:
        state = driver.execute_script("return window.herdView || null")
        if state is not None:
            assert state.get("ready"), state
            return dict(state)
        time.sleep(0.02)
    raise AssertionError(f"the page never got ready; console: {driver.get_log('browser')}")


def _go_to(driver: Any, step: int) -> None:
    """Move the slider as a person does: focus it, Home, then the right arrow."""
    from selenium.webdriver.common.keys import Keys

    slider = driver.find_element("id", "slider")
    slider.click()
    slider.send_keys(Keys.HOME)
    slider.send_keys(Keys.ARROW_RIGHT * step)
    assert driver.execute_script("return herdView.step()") == step
    assert slider.get_attribute("value") == str(step)
    assert driver.find_element("id", "step-label").text.startswith(f"step {step} / ")


def _pixel(driver: Any, x: int, y: int) -> tuple[int, int, int]:
    rgba = driver.execute_script(
        "return Array.from(document.getElementById('board').getContext('2d')"
        ".getImageData(arguments[0], arguments[1], 1, 1).data)",
        x,
        y,
    )
    assert rgba[3] == 255
    return (rgba[0], rgba[1], rgba[2])


def _centre(driver: Any, cell: tuple[int, int], size: int) -> tuple[int, int, int]:
    return _pixel(driver, cell[0] * size + size // 2, cell[1] * size + size // 2)


def _keep_screenshot(driver: Any, name: str, capsys: pytest.CaptureFixture[str]) -> None:
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    path = ARTIFACTS / name
    assert driver.save_screenshot(str(path))
    assert path.stat().st_size > 1000
    with capsys.disabled():
        print(f"\n[browser screenshot: {path}]")


def _severe(driver: Any) -> list[Any]:
    return [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]


def test_world_log_page_draws_the_known_board_and_score(
    browser: Any, recorded: RecordedGame, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    page = _page(recorded.world_log, tmp_path / "world.html", capsys)
    state = _open(browser, page)
    size = state["cell"]
    assert state["frames"] == len(recorded.agents) and size == palette.cell_size(24, 20)
    # a step whose score differs from the start, so the text must follow the slider
    step = next(t for t in range(10, len(recorded.scores)) if recorded.scores[t] != (0, 0))
    _go_to(browser, step)
    ours, theirs = recorded.scores[step]
    assert browser.find_element("id", "score").text == f"red {ours} : {theirs} blue"

    agents = recorded.agents[step]
    alone = [c for c in agents if agents.count(c) == 1]
    for i, cell in enumerate(agents):
        if cell in alone:
            assert _centre(browser, cell, size) == palette.TEAM[0 if i < 3 else 1], (i, cell)
    cows = [c for c in recorded.cows[step].values() if c not in agents]
    assert cows, "no cow to look at"
    for cell in cows:
        assert _centre(browser, cell, size) == palette.COW, cell
    assert _centre(browser, (12, 4), size) == palette.OBSTACLE
    assert _centre(browser, (12, 16), size) == palette.PASTURE  # just past the wall's end
    taken = set(agents) | set(recorded.cows[step].values())
    assert (22, 3) not in taken and _centre(browser, (22, 3), size) == palette.CORRAL[1]

    # the page and the PNG renderer agree on every cell centre
    board = render_board(load_game(recorded.world_log), step)
    for x in range(24):
        for y in range(20):
            px = board[y * size + size // 2, x * size + size // 2]
            assert _centre(browser, (x, y), size) == tuple(int(v) for v in px), (x, y)
    _keep_screenshot(browser, "world-log.png", capsys)
    # nothing fetched, nothing failed
    assert browser.execute_script("return performance.getEntriesByType('resource').length") == 0
    assert _severe(browser) == []


def test_play_pause_and_speed(
    browser: Any, recorded: RecordedGame, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from selenium.webdriver.support.ui import Select

    _open(browser, _page(recorded.world_log, tmp_path / "world.html", capsys))
    last = len(recorded.agents) - 1
    Select(browser.find_element("id", "speed")).select_by_value("20")
    play = browser.find_element("id", "play")
    play.click()
    assert play.text == "Pause"
    # paused once it has moved (seen, not assumed after a sleep), long before the end
    wait_until(lambda: browser.execute_script("return herdView.step()") > 0, "playing")
    play.click()
    assert play.text == "Play"
    paused_at = browser.execute_script("return herdView.step()")
    assert 0 < paused_at < last
    time.sleep(0.3)
    assert browser.execute_script("return herdView.step()") == paused_at
    expected = recorded.scores[paused_at]
    assert browser.find_element("id", "score").text == f"red {expected[0]} : {expected[1]} blue"
    # at the fastest speed it runs to the end and stops there
    Select(browser.find_element("id", "speed")).select_by_value("2000")
    play.click()
    wait_until(lambda: not browser.execute_script("return herdView.playing()"), "the end")
    assert browser.execute_script("return herdView.step()") == last
    assert play.text == "Play"


def test_team_recordings_page_greys_the_unseen_and_draws_annotations(
    browser: Any, recorded: RecordedGame, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from selenium.webdriver.common.keys import Keys

    page = _page(recorded.sessions, tmp_path / "team.html", capsys)
    size = _open(browser, page)["cell"]
    step = 17  # notes of step 15 are in force
    _go_to(browser, step)
    score = recorded.scores[step][0]
    assert browser.find_element("id", "score").text == f"red {score} : ? blue"
    seen = recorded.seen[step]
    agents = recorded.agents[step][:3]
    unseen = [(x, y) for x in range(24) for y in range(20) if (x, y) not in seen]
    assert unseen, "the team saw the whole board: nothing to grey"
    for cell in unseen[:: max(1, len(unseen) // 25)]:
        assert _centre(browser, cell, size) == palette.UNSEEN, cell
    notes = {a: [n for n in recorded.notes[a] if n.step <= step][-1] for a in recorded.accounts}
    lines = [(agents[i], notes[a].target) for i, a in enumerate(recorded.accounts)]

    def under_a_line(c: tuple[int, int]) -> bool:  # the dashed agent-target lines
        return any(
            min(a[0], b[0]) <= c[0] <= max(a[0], b[0])
            and min(a[1], b[1]) <= c[1] <= max(a[1], b[1])
            for a, b in lines
        )

    empty_seen = sorted(seen - set(recorded.seen_cows[step].values()) - set(recorded.agents[step]))
    # not in the corral, not the wall, no overlay
    plain = [c for c in empty_seen if c[1] < 15 and c[0] != 12 and not under_a_line(c)]
    assert _centre(browser, plain[0], size) == palette.PASTURE
    cows = [c for c in recorded.seen_cows[step].values() if c not in recorded.agents[step]]
    assert [c for c in cows if not under_a_line(c)], "no cow clear of the overlay to look at"
    for cell in cows:
        if not under_a_line(cell):
            assert _centre(browser, cell, size) == palette.COW, cell
    for cell in agents:
        if agents.count(cell) == 1:
            assert _centre(browser, cell, size) == palette.TEAM[0], cell
    # each agent's target: a thick ring in its behaviour's colour (a corner pixel, which
    # no agent disc reaches), and its behaviour and role in the table
    rows = browser.find_elements("css selector", "#agents tbody tr")
    for i, account in enumerate(recorded.accounts):
        note = notes[account]
        tx, ty = note.target
        colour = palette.behaviour_colour(note.behaviour)
        assert _pixel(browser, tx * size + 1, ty * size + 1) == colour, (account, note)
        cells = rows[i].find_elements("tag name", "td")
        assert cells[0].text == account
        assert cells[2].text == note.behaviour.replace("_", " ")
        assert cells[3].text == note.role
        assert cells[4].text == f"{tx},{ty}"
    _keep_screenshot(browser, "team-recordings.png", capsys)
    # one step back with the keyboard: the notes of step 15 still hold at 16
    browser.find_element("id", "slider").send_keys(Keys.ARROW_LEFT)
    assert browser.execute_script("return herdView.step()") == step - 1
    first = recorded.notes[recorded.accounts[0]]
    expected = [n for n in first if n.step <= step - 1][-1].behaviour.replace("_", " ")
    assert rows[0].find_elements("tag name", "td")[2].text == expected
    assert _severe(browser) == []


def test_annotated_world_log_page_draws_the_notes_like_the_png(
    browser: Any, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A world log with annotation records (as the tournament and `match --view` write):
    target rings where the PNG has them, behaviour and role in the table, for both the
    noted agents and not the others."""
    rec = play_and_record(tmp_path / "game", world_notes=True)
    page = _page(rec.world_log, tmp_path / "noted.html", capsys)
    size = _open(browser, page)["cell"]
    step = 22  # notes of step 20 in force
    _go_to(browser, step)
    board = render_board(load_game(rec.world_log), step)
    rows = browser.find_elements("css selector", "#agents tbody tr")
    for i, account in enumerate(rec.accounts):
        note = [n for n in rec.notes[account] if n.step <= step][-1]
        tx, ty = note.target
        colour = palette.behaviour_colour(note.behaviour)
        corner = (tx * size + 1, ty * size + 1)
        assert _pixel(browser, *corner) == colour == tuple(int(v) for v in board[corner[::-1]])
        cells = rows[i].find_elements("tag name", "td")
        assert [c.text for c in cells[2:5]] == [
            note.behaviour.replace("_", " "), note.role, f"{tx},{ty}",
        ]
    for row in rows[len(rec.accounts) :]:  # the other team wrote no notes
        assert [c.text for c in row.find_elements("tag name", "td")[2:6]] == ["", "", "", ""]
    _keep_screenshot(browser, "world-log-notes.png", capsys)
    assert _severe(browser) == []
