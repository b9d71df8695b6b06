"""``herdteam experiment transfer-study``: the parser and the handler (wiring only)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from herdteam.cli.executor import add_batch_argument, add_executor_arguments, executor_spec
from herdteam.errors import ConfigError

if TYPE_CHECKING:
    from herdteam.experiments.transfer.design import Design

__all__ = ["add_transfer_study_parser"]

MARKER = "design.json"  # the design a folder's games were played for


def add_transfer_study_parser(experiment_subparsers: Any) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = experiment_subparsers.add_parser(
        "transfer-study",
        help="where Eq. 5 sharing helps, hurts or does nothing (docs/transfer.md)",
        description="One factor at a time around a base point; each cell played with "
        "sharing off, with Eq. 5 and with gated Eq. 5 on the same seeds; Welch's t-test, "
        "Hedges' g and Holm's correction per cell. JSON and Markdown in --out.",
    )
    p.add_argument(
        "--design",
        type=Path,
        default=None,
        help="design file (TOML; default: the bundled configs/transfer-study.toml)",
    )
    p.add_argument("--seeds", type=int, default=None, help="seeds per arm and cell")
    p.add_argument(
        "--steps",
        type=int,
        default=None,
        help="the base point's training budget (the budget factor's values scale with it)",
    )
    add_executor_arguments(p, jobs_help="processes (default: the cores)")
    add_batch_argument(p)
    p.add_argument("--out", type=Path, default=Path("runs/transfer-study"))
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the study in --out (its finished games are kept)",
    )
    p.add_argument("--no-plots", action="store_true", help="no figures (no matplotlib needed)")
    p.add_argument(
        "--report-only",
        action="store_true",
        help="play nothing: results, tables and figures from the games in --out so far",
    )
    p.set_defaults(func=_cmd_transfer_study)
    return p


def _cmd_transfer_study(args: argparse.Namespace) -> int:
    from herdteam.experiments.batchplay import MAX_STEPS
    from herdteam.experiments.executor import open_executor
    from herdteam.experiments.transfer.design import load_design
    from herdteam.experiments.transfer.report import plot_study, study_markdown
    from herdteam.experiments.transfer.study import (
        StudyGame,
        aggregate,
        games,
        run_study,
        timing,
        write_results,
    )
    from herdteam.files import atomic_write

    if args.seeds is not None and args.seeds < 2:
        raise ConfigError(f"--seeds {args.seeds}: at least 2 (a t-test needs two per arm)")
    if args.steps is not None and not 10 <= args.steps <= MAX_STEPS:
        raise ConfigError(f"--steps {args.steps}: from 10 to {MAX_STEPS:,}")
    out: Path = args.out
    if args.report_only:
        design = _saved_design(out, args)
    else:
        design = load_design(args.design).with_overrides(args.seeds, args.steps)
    spec = executor_spec(args)  # before any file is written: a bad option fails fast
    if not args.report_only:
        _claim(out, design.to_json(), args.resume)
    todo = [] if args.report_only else games(design)

    def refresh(_game: StudyGame | None = None) -> None:
        write_results(out, aggregate(design, out))

    if todo:
        with open_executor(spec, len(todo)) as executor:
            run_study(design, out, executor, on_done=refresh, batch=args.batch)
    results = aggregate(design, out)
    write_results(out, results)
    atomic_write(out / "transfer.md", study_markdown(results).encode())
    atomic_write(out / "timing.json", json.dumps(timing(design, out), indent=1).encode())
    written = [] if args.no_plots else plot_study(results, out)
    played = "" if todo else " (report only: none played now)"
    print(
        f"{len(games(design))} games in the design{played}; results in "
        f"{out / 'results.json'} and transfer.md"
    )
    for path in written:
        print(path)
    return 0


def _saved_design(out: Path, args: argparse.Namespace) -> Design:
    """--report-only: the design the study in ``out`` was played for (its design.json),
    with --seeds if given; a --design or --steps that gives another one is refused (its
    report would be of games never played)."""
    from herdteam.experiments.transfer.design import design_from_json, load_design

    marker = out / MARKER
    if not marker.exists():
        raise ConfigError(f"{out}: no transfer study here to report on")
    try:
        data = json.loads(marker.read_text())
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{marker}: unreadable ({exc})") from None
    saved = design_from_json(data, str(marker))
    if args.design is not None or args.steps is not None:
        asked = load_design(args.design) if args.design is not None else saved
        _same_design(out, data, asked.with_overrides(args.seeds, args.steps).to_json())
    return saved.with_overrides(args.seeds)


def _same_design(out: Path, old: Any, design: dict[str, Any]) -> None:
    """More or fewer seeds are the same design: a game's files do not depend on how many
    there are."""
    if not isinstance(old, dict) or {**old, "seeds": 0} != {**design, "seeds": 0}:
        raise ConfigError(f"{out}: holds a study of another design (or --steps); use another --out")


def _claim(out: Path, design: dict[str, Any], resume: bool) -> None:
    """Mark ``out`` as this design's folder; an existing study continues only with
    --resume, and only the same design. A folder of another kind of run, or one not
    empty without a study, is refused, with --resume too."""
    from herdteam.experiments.folders import TRANSFER_STUDY, claim_folder
    from herdteam.files import atomic_write, make_out_folder

    claim_folder(out, TRANSFER_STUDY)
    marker = out / MARKER
    if marker.exists():
        if not resume:
            raise ConfigError(f"{out}: holds a transfer study already; --resume continues it")
        try:
            old = json.loads(marker.read_text())
        except (OSError, ValueError):
            old = None
        _same_design(out, old, design)
        atomic_write(marker, json.dumps(design, indent=1).encode())
        return
    make_out_folder(out)
    if any(out.iterdir()):
        raise ConfigError(f"{out}: not empty and holds no transfer study; use a new folder")
    atomic_write(marker, json.dumps(design, indent=1).encode())
