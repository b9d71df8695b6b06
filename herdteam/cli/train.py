"""Wiring for ``herdteam train``: the plan, the output folder, the code version, the summary.

The trained file records the command in its canonical form: the flags that decide the
tables (``--plan``, ``--games``), not those that do not (``--out``, ``--jobs``,
``--resume``, ``--quiet``), so a run with other jobs or a resumed one writes the same bytes.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from herdteam.errors import ConfigError

DEFAULT_PLAN = "train-contest"


def canonical_command(args: argparse.Namespace) -> str:
    parts = ["herdteam", "train", "--plan", str(args.plan)]
    if args.games is not None:
        parts += ["--games", str(args.games)]
    return " ".join(parts)


def _cmd_train(args: argparse.Namespace) -> int:
    import os

    from herdteam import __version__
    from herdteam.experiments.provenance import code_version
    from herdteam.experiments.training.plan import load_plan
    from herdteam.experiments.training.state import CHECKPOINT
    from herdteam.experiments.training.trainer import TrainOptions, train

    if args.jobs is not None and args.jobs < 1:
        raise ConfigError(f"--jobs {args.jobs}: at least one")
    if args.games is not None and args.games < 1:
        raise ConfigError(f"--games {args.games}: at least one")
    plan = load_plan(args.plan)
    if args.games is not None:
        plan = plan.with_games(args.games)
    out = Path(args.out or f"runs/train-{Path(str(args.plan)).stem}")
    if args.resume and not (out / CHECKPOINT).exists():
        print(f"herdteam: note: {out}: no checkpoint to resume; training from the start",
              file=sys.stderr)
    version = code_version()
    options = TrainOptions(
        out=out,
        jobs=args.jobs or os.cpu_count() or 1,
        resume=args.resume,
        show_progress=not args.quiet,
        provenance={
            "saved_by": "herdteam train",
            "command": canonical_command(args),
            "git_commit": version.commit,
            "git_dirty": version.dirty,
            "herdteam_version": __version__,
        },
    )
    summary = train(plan, options)
    for p in summary.last_evaluation:
        print(f"after {p.games} games against {p.brief()}")
    print(
        f"{summary.games} training games ({summary.played} played now); tables in "
        f"{summary.tables}; {summary.plot_note}"
    )
    return 0


def _cmd_tables(args: argparse.Namespace) -> int:
    import json

    from herdteam.errors import QTableFileError
    from herdteam.learning import crews
    from herdteam.learning import knowledge as knowledge_io
    from herdteam.learning.shipped import shipped_path

    path = Path(args.file) if args.file else shipped_path()
    if path is None:
        raise QTableFileError("this installation has no shipped Q-tables")
    k = knowledge_io.load(path)
    info = {"file": str(path), **k.summary(), "provenance": k.provenance}
    if args.json:
        print(json.dumps(info))
        return 0
    prov = k.provenance
    crew = " and the contest layer's crew table" if info["crew_table"] else ""
    print(f"{path}: {len(k.entries)} table set(s) (grid sides "
          f"{', '.join(map(str, info['grid_sides'])) or 'none'}{crew}), {info['visited_cells']} "
          f"visited cells, {k.trained_steps} steps learned, contest epsilon "
          f"{k.contest_epsilon if k.contest_epsilon is not None else 'none'}")
    for key, tables in k.entries.items():
        if key.behaviours == (crews.CREW_TABLE,) and key.n_states == crews.N_STATES:
            print("\n".join(crews.summary(tables.q[0, 0], tables.m[0, 0])))
    if prov:
        dirty = " (with uncommitted changes)" if prov.get("git_dirty") else ""
        print(f"made by: {prov.get('command')} at commit {prov.get('git_commit')}{dirty}")
        played = prov.get(knowledge_io.PLAYED_TO)
        if played is not None:
            print(f"then learned on in play (saved by the team) to step {played}")
        for e in prov.get("evaluation", []):
            print(f"  after {prov.get('games')} games against {e['opponent']}: won "
                  f"{e['win_rate']:.0%} of {e['games']}, cows {e['cows_mean']:.1f}-"
                  f"{e['conceded_mean']:.1f}")
    return 0


def add_train_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "train",
        help="train the learning team in process against a pool of opponents",
        description="Plays the training plan's games in process (the team core of live "
        "play), evaluates the tables on held-out seeds every few games, checkpoints, and "
        "writes OUT/qtables.npz (the shipped format), the games and the learning curve "
        "(OUT/curve.csv, curve.png). docs/learning.md describes the plan.",
    )
    p.add_argument(
        "--plan",
        default=DEFAULT_PLAN,
        metavar="FILE",
        help="training plan (TOML, or a bundled plan's name; default %(default)s)",
    )
    p.add_argument("--out", metavar="DIR", help="output folder (default runs/train-<plan>)")
    p.add_argument("--games", type=int, help="training games (overrides the plan's)")
    p.add_argument(
        "--jobs",
        type=int,
        default=None,
        help="processes for a round's learners and the evaluation games (default: the cores)",
    )
    p.add_argument(
        "--resume", action="store_true", help="continue from OUT's checkpoint, exactly"
    )
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.set_defaults(func=_cmd_train)
    t = sub.add_parser(
        "tables", help="what a Q-table file holds and how it was made (default: the shipped)"
    )
    t.add_argument("file", nargs="?", help="a Q-table file (default: the shipped tables)")
    t.add_argument("--json", action="store_true", help="print one JSON object")
    t.set_defaults(func=_cmd_tables)
