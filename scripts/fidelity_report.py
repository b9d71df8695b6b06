"""Regenerate the measured blocks of docs/fidelity.md.

    python scripts/fidelity_report.py [--traces ../shared/world-traces] [--seeds 20]
        [--stat-seeds 6] [--out runs/fidelity]

1. ``fake-massim fidelity`` over every shared world trace, under the real server's rules
   (``massim2011``) and the documents' (``protocol2008``): the rule-by-rule evidence.
2. The outcome check: our baseline (participant side, south-west corral) against random
   movers on the 2008 map, 700 steps, ``--seeds`` seeds, under both profiles, beside the
   real-server games.
3. Trace statistics side by side: each real trace's pairing replayed in fake_massim over
   ``--stat-seeds`` seeds (cows moving per turn, directions of cow moves, corral counts
   over time), real and fake in one table.

Everything goes to ``--out`` as JSON too; docs/fidelity.md keeps its hand-written text and
only the marked blocks are replaced.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _docs import replace_block
from _machine import machine

from fake_massim.fidelity import check_traces
from fake_massim.rules import RulesProfile, phase_of_world_step
from fake_massim.tomlconfig import load_config
from fake_massim.traces import load_trace
from herdteam.drivers.inprocess import play_inprocess
from herdteam.policies import make_policy
from herdteam.protocol.messages import ALL_DIRECTIONS

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "fidelity.md"
MAP = ROOT / "configs" / "map2008.toml"
STEPS = 700
CHECKPOINTS = (100, 200, 300, 400, 500, 600, 700)
WESTWARD = [i for i, d in enumerate(ALL_DIRECTIONS) if "WEST" in d.name]
EASTWARD = [i for i, d in enumerate(ALL_DIRECTIONS) if "EAST" in d.name]
#: The policies of each traced pairing (participant side first), from the traces' README.
PAIRINGS = {
    "rr": ("random", "random"),
    "br": ("baseline", "random"),
    "lb": ("learning", "baseline"),
    "lr": ("learning", "random"),
}
#: Real-server games of the baseline against random movers (issue 10: the three br traces
#: and two earlier games recorded without world traces).
REAL_BASELINE_VS_RANDOM = (9, 23, 26, 10, 19)


# --- statistics of one game, real or fake -------------------------------------------------


def game_stats(cow_pos: np.ndarray, due: np.ndarray, scores: np.ndarray) -> dict[str, Any]:
    """Cow move rate on turn, direction shares, corral counts (arrays over steps 0..T)."""
    step = cow_pos[1:] - cow_pos[:-1]  # (T, C, 2)
    moved = np.any(step != 0, axis=2)
    on_turn = due[1:]
    dirs = (step[..., 0] + 1) * 3 + (step[..., 1] + 1)  # 0..8 code of the offset
    code_to_dir = {(dx + 1) * 3 + (dy + 1): i for i, (dx, dy) in enumerate(
        d.offset for d in ALL_DIRECTIONS)}
    counts = np.zeros(len(ALL_DIRECTIONS))
    for code, n in zip(*np.unique(dirs[moved], return_counts=True), strict=True):
        counts[code_to_dir[int(code)]] += n
    total_moves = max(1.0, counts.sum())
    return {
        "move_rate_on_turn": float(moved[on_turn].mean()) if on_turn.any() else 0.0,
        "moves_off_turn": int((moved & ~on_turn).sum()),
        "westward_share": float(counts[WESTWARD].sum() / total_moves),
        "eastward_share": float(counts[EASTWARD].sum() / total_moves),
        "scores_at": {str(k): scores[k].tolist() for k in CHECKPOINTS if k < len(scores)},
        "final": scores[-1].tolist(),
    }


def trace_stats(path: Path) -> dict[str, Any]:
    tr = load_trace(path)
    lines = np.arange(tr.n_lines)
    turns = tr.cow_turn.copy()
    # Cows hidden at the start have no phase in the trace: read it off their moves.
    moved = np.any(tr.cow_pos[1:] != tr.cow_pos[:-1], axis=2)
    for cow in np.flatnonzero(turns < 0).tolist():
        residues = np.unique(lines[1:][moved[:, cow]] % 3)
        turns[cow] = residues[0] if len(residues) else -1
    due = (lines[:, None] % 3) == turns[None, :]
    return {"trace": tr.name, **game_stats(tr.cow_pos, due, tr.scores)}


def fake_game(pairing: str, seed: int, rules: RulesProfile) -> dict[str, Any]:
    cfg = load_config(MAP).with_changes(steps=STEPS, seed=seed, rules=rules)
    positions: list[np.ndarray] = []
    due: list[np.ndarray] = []
    scores: list[tuple[int, int]] = []

    def record(step: int, world: Any) -> None:
        positions.append(world.cow_pos.copy())
        scores.append(world.scores)
        phase = phase_of_world_step(step, cfg.cow_period, rules)
        due.append(world.cow_phase == phase)

    positions.append(np.array(cfg.cows))  # the initial state, before the first step
    due.append(np.zeros(len(cfg.cows), dtype=bool))
    scores.append((0, 0))
    policies = [make_policy(name) for name in PAIRINGS[pairing]]
    play_inprocess(cfg, policies, seeds=[seed, seed + 1000], on_step=record)
    return {
        "pairing": pairing,
        "seed": seed,
        **game_stats(np.array(positions), np.array(due), np.array(scores)),
    }


# --- the blocks ----------------------------------------------------------------------------


def fidelity_block(real: dict[str, Any], docs: dict[str, Any]) -> str:
    keys = (
        ("cow_decisions", "cows due to move (decisions)", "d"),
        ("deterministic_decisions", "of them deterministic", "d"),
        ("deterministic_agreement", "deterministic agreement", ".4f"),
        ("random_allowed", "random cases our rule allows", ".4f"),
        ("cow_agreement", "cow agreement", ".4f"),
        ("phase_agreement", "phase rule (cows not due stay)", ".4f"),
        ("agent_agreement", "agent agreement", ".4f"),
        ("score_agreement", "score agreement", ".4f"),
        ("random_part_p", "chi-square p of the random part", ".3g"),
    )
    rows = ["| figure (all 8 traces) | massim2011 (real server) | protocol2008 (documents) |",
            "|---|---|---|"]
    for key, label, fmt in keys:
        rows.append(f"| {label} | {format(real[key], fmt)} | {format(docs[key], fmt)} |")
    rows.append("")
    rows.append("| trace | deterministic | random allowed | agents | scores | p (random part) |")
    rows.append("|---|---|---|---|---|---|")
    for t in real["traces"]:
        rows.append(
            f"| {t['trace']} | {t['deterministic_agreement']:.4f} | {t['random_allowed']:.4f} "
            f"| {t['agent_agreement']:.4f} | {t['score_agreement']:.3f} "
            f"| {t['random_part_p']:.3f} |"
        )
    rows.append("")
    rows.append("Chi-square cells of the random part: what the real cows did, and what each "
                "rule expects of the same cases (under protocol2008 the random cases differ "
                "a little, so a category's observed count is that rule's):")
    rows.append("")
    rows.append("| group | category | observed | expected (massim2011) | expected (protocol2008) |")
    rows.append("|---|---|---|---|---|")
    other = {(c["group"], c["category"]): c for c in docs["chi_square"]["cells"]}
    for c in real["chi_square"]["cells"]:
        alt = other.get((c["group"], c["category"]))
        alt_text = f"{alt['expected']:.1f}" if alt is not None else "-"
        rows.append(f"| {c['group']} | {c['category']} | {c['observed']:.0f} "
                    f"| {c['expected']:.1f} | {alt_text} |")
    for (g, cat), c in other.items():
        if not any(r["group"] == g and r["category"] == cat for r in real["chi_square"]["cells"]):
            # a category only the documents' rule expects: what the real cows did instead
            rows.append(f"| {g} | {cat} | {c['observed']:.0f} | 0 | {c['expected']:.1f} |")
    chi = real["chi_square"]
    rows.append("")
    rows.append(f"massim2011: chi-square {chi['statistic']:.2f} on {chi['df']} degrees of "
                f"freedom, p = {real['random_part_p']:.3f}; protocol2008: chi-square "
                f"{docs['chi_square']['statistic']:.0f} on {docs['chi_square']['df']}, "
                f"p = {docs['random_part_p']:.3g}.")
    return "\n".join(rows)


def _mean_sd(values: list[float]) -> str:
    return f"{np.mean(values):.1f} ± {np.std(values, ddof=1):.1f}" if len(values) > 1 else "-"


def outcome_block(games: dict[str, list[dict[str, Any]]]) -> str:
    rows = ["| world | games | baseline cows (mean ± sd) | range | random movers' cows |",
            "|---|---|---|---|---|"]
    real = list(REAL_BASELINE_VS_RANDOM)
    rows.append(f"| real MASSIM server | {len(real)} | {_mean_sd(real)} "
                f"| {min(real)}-{max(real)} | 6, 13, 7, 7, 13 |")
    for rules, results in games.items():
        ours = [g["final"][0] for g in results]
        theirs = [g["final"][1] for g in results]
        rows.append(f"| fake_massim, {rules} | {len(results)} | {_mean_sd(ours)} "
                    f"| {min(ours)}-{max(ours)} | {_mean_sd(theirs)} |")
    return "\n".join(rows)


def stats_block(real: list[dict[str, Any]], fake: dict[str, list[dict[str, Any]]]) -> str:
    rows = [
        "| pairing (participant - bot) | world | games | cows moving on their turn "
        "| westward share of cow moves | eastward share | mean score at 100 / 300 / 500 / 700 "
        "(participant - bot) |",
        "|---|---|---|---|---|---|---|",
    ]
    for pairing, (a, b) in PAIRINGS.items():
        groups = [("real server", [t for t in real if t["trace"].startswith(pairing)])]
        groups += [(f"fake_massim {r}", [g for g in games if g["pairing"] == pairing])
                   for r, games in fake.items()]
        for world, items in groups:
            if not items:
                continue
            at = " / ".join(
                "{:.1f} - {:.1f}".format(*np.mean([g["scores_at"][str(k)] for g in items], axis=0))
                for k in (100, 300, 500, 700)
            )
            rows.append(
                f"| {a} - {b} | {world} | {len(items)} "
                f"| {np.mean([g['move_rate_on_turn'] for g in items]):.3f} "
                f"| {np.mean([g['westward_share'] for g in items]):.3f} "
                f"| {np.mean([g['eastward_share'] for g in items]):.3f} | {at} |"
            )
    return "\n".join(rows)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--traces", type=Path, default=ROOT.parent / "shared" / "world-traces")
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--stat-seeds", type=int, default=6)
    ap.add_argument("--out", type=Path, default=ROOT / "runs" / "fidelity")
    ap.add_argument("--no-doc", action="store_true", help="write JSON only")
    ap.add_argument(
        "--reuse", action="store_true", help="rewrite the doc from --out's JSON, run nothing"
    )
    args = ap.parse_args()
    paths = sorted(args.traces.glob("*.jsonl.gz"))
    if not paths:
        raise SystemExit(f"no world traces in {args.traces}")
    args.out.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    if args.reuse:
        data = json.loads((args.out / "fidelity.json").read_text())
        write_doc(data, args, data.get("seconds", 0.0))
        return 0
    real = check_traces(paths, RulesProfile.MASSIM2011)
    docs = check_traces(paths, RulesProfile.PROTOCOL2008)
    print(f"fidelity: {time.time() - t0:.0f} s", file=sys.stderr)
    outcome = {
        r.value: [fake_game("br", s, r) for s in range(1, args.seeds + 1)] for r in RulesProfile
    }
    print(f"outcome check: {time.time() - t0:.0f} s", file=sys.stderr)
    real_stats = [trace_stats(p) for p in paths]
    fake_stats = {
        r.value: [fake_game(p, 100 + s, r) for p in PAIRINGS for s in range(args.stat_seeds)]
        for r in RulesProfile
    }
    print(f"statistics: {time.time() - t0:.0f} s", file=sys.stderr)
    data = {"fidelity": {"massim2011": real, "protocol2008": docs}, "outcome": outcome,
            "trace_stats": real_stats, "fake_stats": fake_stats, "machine": machine(),
            "seconds": time.time() - t0}
    (args.out / "fidelity.json").write_text(json.dumps(data, indent=1))
    if not args.no_doc:
        write_doc(data, args, time.time() - t0)
    return 0


def write_doc(data: dict[str, Any], args: argparse.Namespace, seconds: float) -> None:
    real, docs = data["fidelity"]["massim2011"], data["fidelity"]["protocol2008"]
    text = DOC.read_text(encoding="utf-8")
    text = replace_block(text, "fidelity-check", fidelity_block(real, docs), "docs/fidelity.md")
    text = replace_block(
        text, "fidelity-outcome", outcome_block(data["outcome"]), "docs/fidelity.md"
    )
    text = replace_block(
        text, "fidelity-stats", stats_block(data["trace_stats"], data["fake_stats"]),
        "docs/fidelity.md",
    )
    seeds = len(data["outcome"]["massim2011"])
    stat_seeds = len(data["fake_stats"]["massim2011"]) // len(PAIRINGS)
    text = replace_block(
        text, "fidelity-run",
        f"Generated by `python scripts/fidelity_report.py --seeds {seeds} --stat-seeds "
        f"{stat_seeds}` in {seconds:.0f} s on {data['machine']}.",
        "docs/fidelity.md",
    )
    DOC.write_text(text, encoding="utf-8")
    print(f"wrote {DOC}", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
