"""``fake-massim fidelity``: replay real-server world traces through fake_massim's rules.

For every step of a trace the real state before the step is put into a
:class:`~fake_massim.core.World` (``World.restore``) and fake_massim's own rule code is
asked what may happen next; the trace says what did:

- **agents**: the executed action and its failure flag are given; our rule names the
  outcome (stay, or the target cell) exactly, except when several agents aim at one cell
  (one random winner);
- **cows**: from the real board after the agents moved, each cow due to move gets our
  claim distribution (``World.cow_claim_table``: its wanted move, or the blocked draw) and,
  from the claims of all due cows, the exact probability of each outcome under the random
  move order (:func:`outcome_probabilities`). A case is *deterministic* when one outcome
  has probability 1, *random* otherwise; the real outcome must be the deterministic one,
  or one our rule allows;
- **phases**: a cow that is not due must not move;
- **scores**: our count of the cows standing in each corral must equal the trace's.

The random part is compared as distributions with Pearson's chi-square over pooled
categories (agent failures, contested agent cells, contested cow cells, the blocked cows'
draws by direction), giving one p-value. Cases whose probabilities this module cannot give
exactly (a hidden due cow standing on a claimed cell re-marks it at a random moment) count
for agreement but not for the chi-square.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from fake_massim import rules as rules_module
from fake_massim.core import World
from fake_massim.rules import RulesProfile
from fake_massim.traces import WorldTrace, load_trace, trace_config
from herdteam.cowmodel import DIRECTION_OFFSETS
from herdteam.protocol.messages import ALL_DIRECTIONS
from herdteam.stats import chi2_sf

IntArray = npt.NDArray[np.intp]
FloatArray = npt.NDArray[np.float64]
_SURE = 1.0 - 1e-9
_OFFSET_INDEX = {tuple(o): i for i, o in enumerate(DIRECTION_OFFSETS.tolist())}
_MIN_EXPECTED = 5.0  # pool chi-square cells expected fewer times than this
MAX_EXAMPLES = 10


def win_probabilities(q: Sequence[float]) -> FloatArray:
    """P(claimant i claims the cell *and* gets it), for independent claims q_i.

    The first claimant in a uniformly random order gets the cell, so given that i claims it
    and a set S of others does, i wins with probability 1/(|S|+1) = integral over t in
    [0, 1] of t^|S|; averaging over the independent claims of the others gives
    q_i * integral of prod_{j != i} (1 - q_j + q_j t) dt, a polynomial integral.
    """
    qs = np.asarray(q, dtype=np.float64)
    out = np.zeros(len(qs))
    for i in range(len(qs)):
        poly = np.array([1.0])  # coefficients, lowest power first
        for j in range(len(qs)):
            if j != i:
                poly = np.convolve(poly, [1.0 - qs[j], qs[j]])
        out[i] = qs[i] * float(np.sum(poly / np.arange(1, len(poly) + 1)))
    return out


def outcome_probabilities(
    claims: FloatArray, cells: IntArray, contested_by_stayer: npt.NDArray[np.bool_]
) -> tuple[FloatArray, npt.NDArray[np.bool_]]:
    """(n, 9) outcome probabilities of the due cows, and which rows are approximate.

    ``claims[i, d]`` is cow i's probability to try move d, ``cells[i, d]`` the flat cell
    that move leads to; ``contested_by_stayer[c]`` marks cells where a hidden due cow stands
    (it may mark the cell at a random moment of the move loop: not modelled exactly).
    """
    n = len(claims)
    by_cell: dict[int, list[tuple[int, int, float]]] = defaultdict(list)
    for i, d in zip(*np.nonzero(claims[:, 1:] > 0), strict=True):
        by_cell[int(cells[i, d + 1])].append((int(i), int(d + 1), float(claims[i, d + 1])))
    out = np.zeros((n, claims.shape[1]))
    approx = np.zeros(n, dtype=bool)
    for cell, claimants in by_cell.items():
        wins = win_probabilities([q for _, _, q in claimants])
        for (i, d, _), w in zip(claimants, wins, strict=True):
            out[i, d] = w
            approx[i] |= bool(contested_by_stayer[cell])
    out[:, 0] = np.clip(1.0 - out[:, 1:].sum(axis=1), 0.0, 1.0)
    return out, approx


@dataclass(slots=True)
class Chi2Cell:
    observed: float = 0.0
    expected: float = 0.0


@dataclass(slots=True)
class Tally:
    """Counts of one trace (or of several, added up)."""

    cow_decisions: int = 0
    cow_agree: int = 0
    deterministic: int = 0
    deterministic_agree: int = 0
    random: int = 0
    random_allowed: int = 0
    approximate: int = 0
    cow_moves: int = 0
    phase_checks: int = 0
    phase_agree: int = 0
    phases_inferred: int = 0
    phases_unknown: int = 0
    agent_decisions: int = 0
    agent_agree: int = 0
    agent_deterministic: int = 0
    agent_deterministic_agree: int = 0
    score_lines: int = 0
    score_agree: int = 0
    # group -> category -> cell
    chi2: dict[str, dict[str, Chi2Cell]] = field(
        default_factory=lambda: defaultdict(lambda: defaultdict(Chi2Cell))
    )
    examples: list[str] = field(default_factory=list)

    def add(self, other: Tally) -> None:
        for f in fields(self):
            mine = getattr(self, f.name)
            if isinstance(mine, int):
                setattr(self, f.name, mine + getattr(other, f.name))
        for group, cats in other.chi2.items():
            for cat, cell in cats.items():
                self.chi2[group][cat].observed += cell.observed
                self.chi2[group][cat].expected += cell.expected
        self.examples.extend(other.examples[: max(0, MAX_EXAMPLES - len(self.examples))])

    def note(self, text: str) -> None:
        if len(self.examples) < MAX_EXAMPLES:
            self.examples.append(text)

    def count(self, group: str, category: str, observed: float, expected: float) -> None:
        cell = self.chi2[group][category]
        cell.observed += observed
        cell.expected += expected


def infer_phases(trace: WorldTrace, period: int) -> tuple[IntArray, int, int]:
    """Each cow's phase: the trace's, or read off its moves where the trace gives none.

    Returns the phases (-1 where unknown), how many were inferred and how many stay unknown.
    """
    phases = trace.cow_turn.copy()
    moved = np.any(trace.cow_pos[1:] != trace.cow_pos[:-1], axis=2)  # (T-1, C)
    steps = np.arange(1, trace.n_lines)
    inferred = unknown = 0
    for cow in np.flatnonzero(phases < 0).tolist():
        residues = set((steps[moved[:, cow]] % period).tolist())
        if len(residues) == 1:
            phases[cow] = residues.pop()
            inferred += 1
        else:
            unknown += 1
    return phases, inferred, unknown


class TraceReplay:
    """Replays one trace step by step through a World of the same game."""

    def __init__(self, trace: WorldTrace, rules: RulesProfile = RulesProfile.MASSIM2011) -> None:
        self.trace = trace
        self.config = trace_config(trace).with_changes(rules=rules)
        self.world = World(self.config, np.random.default_rng(0))
        index = {a.username: a.index for a in self.world.agents}
        # Column of the trace for each world agent index.
        self.columns = np.array(
            [trace.agent_names.index(a.username) for a in self.world.agents], dtype=np.intp
        )
        assert sorted(index.values()) == list(range(len(self.columns)))
        period = self.config.cow_period
        turns, inferred, unknown = infer_phases(trace, period)
        # The server moves a cow in server step k = t when t % period == its turn; name that
        # phase the way this profile numbers the world step t - 1 (a label, not a rule).
        relabel = np.array(
            [rules_module.phase_of_world_step((k - 1) % period, period, rules) for k in
             range(period)], dtype=np.intp
        )
        self.phases = np.where(turns >= 0, relabel[np.maximum(turns, 0)], -1)
        self.tally = Tally(phases_inferred=inferred, phases_unknown=unknown)

    def run(self) -> Tally:
        for t in range(1, self.trace.n_lines):
            self._agents(t)
            self._cows(t)
            self._score(t)
        return self.tally

    def _restore(self, agents_line: int, cows_line: int) -> None:
        tr = self.trace
        self.world.restore(
            cows_line,
            tr.agent_pos[agents_line][self.columns],
            tr.cow_pos[cows_line],
            ~tr.cow_hidden[cows_line],
            np.where(self.phases >= 0, self.phases, -1),
        )

    # --- agents -------------------------------------------------------------------------

    def _agents(self, t: int) -> None:
        tr, tally, cols = self.trace, self.tally, self.columns
        self._restore(t - 1, t - 1)
        acts = np.maximum(tr.actions[t][cols], 0)  # an unknown action name is no move
        failed = tr.failed[t][cols]
        targets = self.world.agent_targets(acts, failed)
        before, after = tr.agent_pos[t - 1][cols], tr.agent_pos[t][cols]
        moved = np.any(before != after, axis=1)
        landed = self.world.flat_cells(after)
        tally.count("agent failure", "failed", failed.sum(), len(failed) * self.config.p_fail)
        tally.count(
            "agent failure", "not failed", (~failed).sum(), len(failed) * (1 - self.config.p_fail)
        )
        claimants: dict[int, list[int]] = defaultdict(list)
        for i in np.flatnonzero(targets >= 0).tolist():
            claimants[int(targets[i])].append(i)
        for i in range(len(acts)):
            tally.agent_decisions += 1
            name = self.world.agents[i].username
            old_ok = bool(np.all(tr.agent_old[t][cols[i]] == before[i]))
            if targets[i] < 0:
                ok = old_ok and not moved[i]
                tally.agent_deterministic += 1
                tally.agent_deterministic_agree += int(ok)
            else:
                ok = old_ok and (not moved[i] or landed[i] == targets[i])
                rivals = claimants[int(targets[i])]
                if len(rivals) == 1:
                    ok = ok and bool(moved[i])
                    tally.agent_deterministic += 1
                    tally.agent_deterministic_agree += int(ok)
                else:
                    ok = ok and sum(bool(moved[j]) for j in rivals) == 1
            tally.agent_agree += int(ok)
            if not ok:
                tally.note(f"{tr.name} step {t}: agent {name} {ALL_DIRECTIONS[acts[i]].value}"
                           f" {before[i].tolist()} -> {after[i].tolist()}")
        for rivals in claimants.values():
            if len(rivals) > 1:
                k = len(rivals)
                first = bool(moved[min(rivals)])
                tally.count("agent contest", "first listed wins", first, 1.0 / k)
                tally.count("agent contest", "another wins", not first, 1.0 - 1.0 / k)

    # --- cows ---------------------------------------------------------------------------

    def _cows(self, t: int) -> None:
        tr, tally, world = self.trace, self.tally, self.world
        self._restore(t, t - 1)  # agents after their moves, cows before theirs
        due = world.due_cows()
        moved = np.any(tr.cow_pos[t] != tr.cow_pos[t - 1], axis=1)
        not_due = np.ones(tr.n_cows, dtype=bool)
        not_due[due] = False
        given = not_due & (tr.cow_turn >= 0)
        tally.phase_checks += int(given.sum())
        tally.phase_agree += int((given & ~moved).sum())
        for cow in np.flatnonzero(given & moved).tolist():
            tally.note(f"{tr.name} step {t}: cow {cow} moved off its phase")
        if len(due) == 0:
            return
        claims = world.cow_claim_table(due)
        pos = tr.cow_pos[t - 1][due]
        cells = world.flat_cells(pos)[:, None] + world.flat_steps[None, :]
        stayer_cells = np.zeros(world.board.size, dtype=bool)
        stayer_cells[cells[world.hidden_cows(due), 0]] = True
        probs, approx = outcome_probabilities(claims, cells, stayer_cells)
        step = tr.cow_pos[t][due] - pos
        real = np.array([_OFFSET_INDEX.get(tuple(d), -1) for d in step.tolist()], dtype=np.intp)
        for i, cow in enumerate(due.tolist()):
            self._judge_cow(t, cow, claims[i], probs[i], int(real[i]), bool(approx[i]))

    def _judge_cow(
        self, t: int, cow: int, claim: FloatArray, prob: FloatArray, real: int, approx: bool
    ) -> None:
        tally = self.tally
        tally.cow_decisions += 1
        tally.cow_moves += int(real > 0)
        allowed = real >= 0 and prob[real] > 0
        if prob.max() >= _SURE and not approx:
            ok = allowed and prob[real] >= _SURE
            tally.deterministic += 1
            tally.deterministic_agree += int(ok)
        else:
            ok = allowed
            tally.random += 1
            tally.random_allowed += int(ok)
            tally.approximate += int(approx)
            if ok and not approx:
                self._count_random(claim, prob, real)
        tally.cow_agree += int(ok)
        if not ok:
            seen = ALL_DIRECTIONS[real].value if real >= 0 else "a jump"
            likely = ALL_DIRECTIONS[int(np.argmax(prob))].value
            tally.note(f"{self.trace.name} step {t}: cow {cow} did {seen}, rule says {likely}")

    def _count_random(self, claim: FloatArray, prob: FloatArray, real: int) -> None:
        if np.count_nonzero(claim) == 1:  # a plain claim on a cell others claim too
            self.tally.count("cow contest", "got the cell", float(real > 0), 1.0 - prob[0])
            self.tally.count("cow contest", "stayed", float(real == 0), prob[0])
            return
        for d in np.flatnonzero(prob > 0).tolist():
            self.tally.count("blocked draw", ALL_DIRECTIONS[d].value, float(real == d), prob[d])

    # --- scores -------------------------------------------------------------------------

    def _score(self, t: int) -> None:
        tr = self.trace
        self._restore(t, t)
        ours = self.world.cows_in_corrals()
        ok = tuple(int(s) for s in tr.scores[t]) == ours
        self.tally.score_lines += 1
        self.tally.score_agree += int(ok)
        if not ok:
            self.tally.note(f"{tr.name} step {t}: scores {tr.scores[t].tolist()}, ours {ours}")


@dataclass(frozen=True, slots=True)
class Chi2Result:
    statistic: float
    df: int
    p: float
    cells: tuple[tuple[str, str, float, float], ...]  # group, category, observed, expected


def chi_square(tally: Tally) -> Chi2Result:
    """Pearson's chi-square over the pooled categories of the random part."""
    stat, df, rows = 0.0, 0, []
    for group in sorted(tally.chi2):
        cats = tally.chi2[group]
        kept: list[tuple[str, Chi2Cell]] = []
        rare = Chi2Cell()
        for name in sorted(cats):
            cell = cats[name]
            if cell.expected >= _MIN_EXPECTED:
                kept.append((name, cell))
            else:
                rare.observed += cell.observed
                rare.expected += cell.expected
        if rare.expected > 0:
            kept.append(("(rare, pooled)", rare))
        if len(kept) < 2:
            continue
        for name, cell in kept:
            stat += (cell.observed - cell.expected) ** 2 / cell.expected
            rows.append((group, name, cell.observed, cell.expected))
        df += len(kept) - 1
    p = chi2_sf(stat, df) if df > 0 else 1.0
    return Chi2Result(stat, df, p, tuple(rows))


def _share(num: int, den: int) -> float:
    return num / den if den else 1.0


def summary(tally: Tally) -> dict[str, Any]:
    """The JSON-ready figures of one tally."""
    chi = chi_square(tally)
    return {
        "cow_decisions": tally.cow_decisions,
        "cow_agreement": _share(tally.cow_agree, tally.cow_decisions),
        "deterministic_decisions": tally.deterministic,
        "deterministic_agreement": _share(tally.deterministic_agree, tally.deterministic),
        "random_decisions": tally.random,
        "random_allowed": _share(tally.random_allowed, tally.random),
        "random_approximate": tally.approximate,
        "cow_move_rate": _share(tally.cow_moves, tally.cow_decisions),
        "phase_agreement": _share(tally.phase_agree, tally.phase_checks),
        "phases_inferred": tally.phases_inferred,
        "phases_unknown": tally.phases_unknown,
        "agent_decisions": tally.agent_decisions,
        "agent_agreement": _share(tally.agent_agree, tally.agent_decisions),
        "agent_deterministic_agreement": _share(
            tally.agent_deterministic_agree, tally.agent_deterministic
        ),
        "score_agreement": _share(tally.score_agree, tally.score_lines),
        "random_part_p": float(chi.p),
        "chi_square": {
            "statistic": chi.statistic,
            "df": chi.df,
            "cells": [
                {"group": g, "category": c, "observed": o, "expected": e}
                for g, c, o, e in chi.cells
            ],
        },
        "disagreements": list(tally.examples),
    }


def check_traces(
    paths: Iterable[str | Path], rules: RulesProfile = RulesProfile.MASSIM2011
) -> dict[str, Any]:
    """Replay every trace under ``rules``; the combined figures plus one entry per trace."""
    total = Tally()
    per_trace = []
    for path in paths:
        trace = load_trace(path)
        tally = TraceReplay(trace, rules).run()
        total.add(tally)
        per_trace.append({"trace": trace.name, **summary(tally)})
    return {"rules": rules.value, **summary(total), "traces": per_trace}


def format_report(report: dict[str, Any]) -> str:
    """A readable table: one row per trace, then all."""
    cols = (
        ("trace", 10, "s"),
        ("cow_decisions", 9, "d"),
        ("cow_agreement", 7, ".4f"),
        ("deterministic_agreement", 7, ".4f"),
        ("random_allowed", 7, ".4f"),
        ("cow_move_rate", 6, ".3f"),
        ("phase_agreement", 7, ".4f"),
        ("agent_agreement", 7, ".4f"),
        ("score_agreement", 6, ".3f"),
        ("random_part_p", 7, ".3f"),
    )
    heads = ("trace", "cows due", "agree", "determ.", "random", "moved", "phase", "agents",
             "score", "p(rand)")
    out = ["  ".join(h.rjust(w) if i else h.ljust(w)
                     for i, (h, (_, w, _)) in enumerate(zip(heads, cols, strict=True)))]
    rows = [*report["traces"], {"trace": "all", **report}]
    for row in rows:
        cells = []
        for i, (key, width, fmt) in enumerate(cols):
            text = format(row[key], fmt)
            cells.append(text.ljust(width) if i == 0 else text.rjust(width))
        out.append("  ".join(cells))
    chi = report["chi_square"]
    out.append("")
    out.append(f"rules: {report['rules']}")
    out.append(f"random part: chi-square {chi['statistic']:.2f} on {chi['df']} df,"
               f" p = {report['random_part_p']:.3f}")
    for cell in chi["cells"]:
        out.append(f"  {cell['group']:>14} {cell['category']:<18}"
                   f" observed {cell['observed']:9.0f}  expected {cell['expected']:11.1f}")
    if report["disagreements"]:
        out.append("")
        out.append("first disagreements:")
        out.extend(f"  {line}" for line in report["disagreements"])
    return "\n".join(out)


__all__ = [
    "Chi2Result",
    "Tally",
    "TraceReplay",
    "check_traces",
    "chi_square",
    "format_report",
    "infer_phases",
    "outcome_probabilities",
    "summary",
    "win_probabilities",
]
