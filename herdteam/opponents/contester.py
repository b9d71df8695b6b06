"""``contester``: a team that fights for the herds the other team is working.

- **Contested herds.** The remembered cows' connected components (Chebyshev distance
  <= 3) are the herds. A herd of ``MIN_CONTEST`` cows or more is contested when an enemy
  agent stands within ``ESCORT`` cells of one of its cows (it is probably herding it), or
  when its cows came at least ``PROGRESS`` steps a cow nearer the enemy's corral over the
  last ``LAG`` steps with none of our agents near (it is being driven there:
  :mod:`herdteam.tactics.contest`). Its cows stay marked for ``MEMORY`` steps, since
  enemies are seen only near our agents; a herd with half its cows marked is contested.
- **Fighting for one.** The contested herd nearest the enemy's corral (``MAX_CONTESTS``)
  gets two agents (three from ``TRIO_FROM`` cows), the nearest, whatever they were doing.
  They stand on a line one cell behind the herd for pushing it along the mean of the way
  to our corral and the way away from theirs, which puts them between the herd and the
  enemy's corral, on its way in: they block the drive and take the herd towards our
  corral. An agent on the wrong side goes round the herd.
- **A lookout.** While nothing is contested, one agent (``WATCHERS``) stands on the
  enemy's way in, ``WATCH`` steps out along its corral field from the map's centre: herds
  driven there pass it, and it sees them and the enemy's herders.
- **The rest herd free cows**, brainbug's way (a drive line one cell behind the last cow,
  one agent per herd, two from 8 cows), and explore when there are none.

The opponent's corral is estimated as raider's (:class:`~herdteam.tactics.corral.EnemyCorral`),
and cows in it are left alone: ``contester`` fights in the field, not in their corral.
Unlike ``raider`` no agent has a fixed role, and nobody parks in the enemy's entrance.
"""

from __future__ import annotations

from herdteam import numerics
from herdteam.opponents.base import KnownHerd, Point, RuleTeam, Target
from herdteam.opponents.brainbug import drive_line
from herdteam.tactics.assignment import HerdGroups
from herdteam.tactics.contest import CowTrail, advance, escorted
from herdteam.tactics.corral import UNREACHED_FROM
from herdteam.tactics.formation import assign_greedy, detour, free_slot, line_slots, reach_along
from herdteam.tactics.geometry import Vec, clamp_point, perpendicular, unit
from herdteam.tactics.navigation import IntGrid, descend
from herdteam.tactics.occupancy import TeamStep
from herdteam.teamview import TeamView

LINK = 3  # Chebyshev distance linking two cows of one herd
LOOKAHEAD = 5  # cells of a corral field followed for a herd's way
ESCORT = 5  # an enemy this close (Chebyshev) to a cow is working the herd
LAG = 12  # steps over which a herd's advance towards the enemy's corral is measured
PROGRESS = 2  # field steps a cow, over LAG steps, that count as being driven
MEMORY = 20  # steps a contested herd's cows stay marked
MAX_CONTESTS = 1
MIN_CONTEST = 3  # cows a herd needs to be worth fighting for
OURS_NEAR = 6  # a herd moves by our doing when one of ours is this close (Chebyshev)
TRIO_FROM = 10  # cows from which a contested herd gets three agents
STANDOFF = 1.0  # cells between the line and the last cow
PAIR_FROM = 8
WATCHERS = 1  # lookouts on the enemy's way in while nothing is contested
WATCH = 12  # their posts: this many steps out along the enemy's corral field


def herders_for(cows: int) -> int:
    """Free herds: one agent per herd, two from ``PAIR_FROM`` cows."""
    return 0 if cows <= 0 else 1 + (cows >= PAIR_FROM)


def contesters_for(cows: int) -> int:
    return 0 if cows <= 0 else 2 + (cows >= TRIO_FROM)


def push_way(ours: Vec, theirs: Vec) -> Vec:
    """The way to push a contested herd: the mean of towards our corral (``ours``) and
    away from theirs (``theirs`` points towards it); ``ours`` when they cancel out."""
    way = unit(ours[0] - theirs[0], ours[1] - theirs[1])
    return way if way != (0.0, 0.0) else ours


class ContesterPolicy(RuleTeam):
    """Fights for the herds the other team works (module docstring)."""

    name = "contester"

    def reset(self) -> None:
        self.groups: HerdGroups[KnownHerd] = HerdGroups()
        self.contests: HerdGroups[KnownHerd] = HerdGroups()
        self.watch_enemy_corral()
        self.trail = CowTrail(LAG)
        self.marked: dict[str, int] = {}  # cow id -> the last step it counts as contested
        self.watchers: list[str] = []

    def plan(self, view: TeamView, now: TeamStep, field: IntGrid) -> dict[str, Target]:
        efield = self.enemy_corral_field(view, now)
        self.trail.record(view.step, now.cows)
        herds = self.component_herds(view, field, LINK, LOOKAHEAD)
        contested = self.contested(view, herds, efield)
        targets = self.fight(contested, now, efield, view)
        if not targets:
            targets = self.watch(efield, now.positions)
        busy = {id(h) for h in contested}
        free = [h for h in herds if id(h) not in busy]
        claimed = self.herd(free, now, view, targets)
        return self.explore_rest(view, now, targets, [*claimed, *(h.gcm for h in contested)])

    def fight(
        self, contested: list[KnownHerd], now: TeamStep, efield: IntGrid, view: TeamView
    ) -> dict[str, Target]:
        """The contesters' targets: each contested herd's agents on its slots."""
        pos = now.positions
        staffed = self.contests.assign(contested, pos, lambda h: contesters_for(h.size), now.step)
        targets: dict[str, Target] = {}
        for g, h in staffed:
            slots = self.contest_slots(h, len(g.members), efield, view)
            for a, k in assign_greedy({a: pos[a] for a in g.members}, slots).items():
                targets[a] = detour(pos[a], h.gcm, h.radius, slots[k])
        return targets

    def herd(
        self, free: list[KnownHerd], now: TeamStep, view: TeamView, targets: dict[str, Target]
    ) -> list[Point]:
        """The agents without a target herd the free herds on brainbug's drive line (into
        ``targets``); returns the centres of the herds they work."""
        pos = now.positions
        pool = {a: p for a, p in pos.items() if a not in targets}
        herding = self.groups.assign(free, pool, lambda h: herders_for(h.size), now.step)
        for g, h in herding:
            line = [
                free_slot(clamp_point(p, self.width, self.height), h.gcm, view.obstacles)
                for p in drive_line(h, len(g.members))
            ]
            for a, k in assign_greedy({a: pos[a] for a in g.members}, line).items():
                targets[a] = detour(pos[a], h.gcm, h.radius, line[k])
        return [h.gcm for _, h in herding]

    # --- which herds ---------------------------------------------------------------------

    def contested(self, view: TeamView, herds: list[KnownHerd], efield: IntGrid) -> list[KnownHerd]:
        """The contested herds (module docstring), nearest the enemy's corral first, at
        most ``MAX_CONTESTS``; marks the cows of the herds found contested this step."""
        step = view.step
        self.marked = {c: s for c, s in self.marked.items() if s >= step}
        out: list[tuple[int, int, KnownHerd]] = []
        ours = list(view.allies.values())
        for h in herds:
            if h.size < MIN_CONTEST:
                continue
            gained, seen = advance(self.trail, step, h.ids, h.positions, efield)
            # a herd our own agents push may well go the enemy's way for a while
            driven = seen > 0 and gained >= PROGRESS * seen
            driven = driven and not escorted(h.positions, ours, OURS_NEAR)
            if driven or escorted(h.positions, view.enemies, ESCORT):
                for cow in h.ids:
                    self.marked[cow] = step + MEMORY
            if 2 * sum(cow in self.marked for cow in h.ids) >= h.size:
                theirs = self.enemy_field.distance(efield, h.gcm)
                out.append((theirs, -h.size, h))
        out.sort(key=lambda t: (t[0], t[1], t[2].gcm))
        return [h for _, _, h in out[:MAX_CONTESTS]]

    # --- lookouts ------------------------------------------------------------------------

    def posts(self, efield: IntGrid) -> list[Point]:
        """Where herds on their way into the enemy's corral pass: ``WATCH`` steps out along
        its field from the map's centre and from the two corners that hold no corral
        (near ones dropped: at most ``WATCHERS``)."""
        w, h = self.width - 1, self.height - 1
        corners = [(0, 0), (w, 0), (0, h), (w, h)]
        mine, theirs = self.corral.center, self.enemy.rect.center
        spare = sorted(
            corners,
            key=lambda c: -min(
                numerics.fixed_dist(c, mine), numerics.fixed_dist(c, theirs)
            ),
        )[:2]
        out: list[Point] = []
        for ox, oy in [(w // 2, h // 2), *spare]:
            dist = int(efield[ox, oy])
            if dist >= UNREACHED_FROM or dist <= WATCH:
                continue
            x, y = descend(efield, (ox, oy), dist - WATCH)
            if all(max(abs(x - px), abs(y - py)) > 2 * WATCH // 3 for px, py in out):
                out.append((float(x), float(y)))
        return out[:WATCHERS]

    def watch(self, efield: IntGrid, pool: dict[str, tuple[int, int]]) -> dict[str, Target]:
        """Lookouts on the posts: the agents of the last step's lookouts first, then the
        nearest."""
        posts = self.posts(efield)
        keep = {a: pool[a] for a in self.watchers if a in pool}
        got = assign_greedy(keep, posts)
        rest = [p for k, p in enumerate(posts) if k not in got.values()]
        others = {a: p for a, p in pool.items() if a not in got}
        more = assign_greedy(others, rest)
        targets: dict[str, Target] = {a: posts[k] for a, k in got.items()}
        targets.update({a: rest[k] for a, k in more.items()})
        self.watchers = sorted(targets)
        return targets

    # --- where to stand ------------------------------------------------------------------

    def contest_slots(self, h: KnownHerd, n: int, efield: IntGrid, view: TeamView) -> list[Point]:
        """``n`` slots on a line behind ``h`` for pushing it along :func:`push_way`."""
        goal = self.enemy_field.herd_goal(efield, h.gcm, LOOKAHEAD)
        theirs = unit(goal[0] - h.gcm[0], goal[1] - h.gcm[1])
        way = push_way(h.heading, theirs)
        back = (-way[0], -way[1])
        d = reach_along(h.positions, h.gcm, back) + STANDOFF
        centre = (h.gcm[0] + d * back[0], h.gcm[1] + d * back[1])
        return [
            free_slot(clamp_point(p, self.width, self.height), h.gcm, view.obstacles)
            for p in line_slots(centre, perpendicular(way), n)
        ]
