from __future__ import annotations

from herdteam.protocol.messages import Content, Perception, SimStart
from herdteam.teamview import TeamView

SIM = SimStart("0", "bot", 10, 20, 20, 0, 4, 15, 19)
C = Content


def percept(
    step: int,
    pos: tuple[int, int],
    cells: list[tuple[int, int, int]],
    cows: list[tuple[str, int, int]] = (),
) -> Perception:  # type: ignore[assignment]
    return Perception.build(
        step=step,
        request_id=str(step + 1),
        deadline=0,
        posx=pos[0],
        posy=pos[1],
        score=0,
        xs=[c[0] for c in cells],
        ys=[c[1] for c in cells],
        contents=[c[2] for c in cells],
        cows=list(cows),
    )


def test_pools_obstacles_cows_enemies_and_last_seen() -> None:
    v = TeamView(SIM)
    a = percept(0, (5, 5), [(5, 5, C.ALLY), (6, 5, C.COW), (7, 5, C.OBSTACLE)], [("3", 6, 5)])
    b = percept(0, (9, 9), [(9, 9, C.ALLY), (9, 10, C.ENEMY), (8, 8, C.UNKNOWN)])
    v.update({"a": a, "b": b})
    assert [(c.cow_id, c.x, c.y, c.seen_step) for c in v.cows()] == [("3", 6, 5, 0)]
    assert v.obstacles[7, 5] and not v.obstacles[6, 5]
    assert v.enemies == [(9, 10)]
    assert v.allies == {"a": (5, 5), "b": (9, 9)}
    assert v.last_seen[6, 5] == 0 and v.last_seen[8, 8] == -1  # unknown is not seen


def test_a_cow_is_forgotten_when_its_cell_is_seen_without_it_and_aged_otherwise() -> None:
    v = TeamView(SIM)
    v.update({"a": percept(0, (5, 5), [(6, 5, C.COW), (1, 1, C.COW)], [("3", 6, 5), ("4", 1, 1)])})
    v.update({"a": percept(1, (5, 5), [(6, 5, C.EMPTY)])})  # cow 3's cell empty now
    assert [c.cow_id for c in v.cows()] == ["4"]
    assert v.cows(max_age=0) == [] and len(v.cows(max_age=1)) == 1
    assert v.cow_positions().tolist() == [[1, 1]]
    v.update({"a": percept(2, (5, 5), [(7, 7, C.COW)], [("3", 7, 7)])})  # seen again elsewhere
    assert sorted((c.cow_id, c.x, c.y) for c in v.cows()) == [("3", 7, 7), ("4", 1, 1)]


def test_off_grid_cells_are_ignored_and_queries() -> None:
    v = TeamView(SIM)
    v.update({"a": percept(0, (0, 0), [(-1, 0, C.OBSTACLE), (0, 0, C.ALLY)])})
    assert not v.obstacles.any()
    assert v.in_corral(0, 16) and not v.in_corral(5, 16)
    assert v.is_free(3, 3) and not v.is_free(-1, 0)
