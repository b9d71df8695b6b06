"""What kind of run an output folder holds, so no experiment writes over another's files.

Every experiment marks its ``--out`` folder with a file of its own (the names below; each
module defines its constant, these are the same names, kept here as text so this module
imports none of them: they import it). Before a run writes anything, it asks
:func:`claim_folder`, which refuses a folder that holds another kind of run.
"""

from __future__ import annotations

import json
from pathlib import Path

from herdteam.errors import ResultsError

HERDING = "herding results"
TRANSFER_STUDY = "a transfer study"
GOAL_SEARCH = "goal-search results"
GOAL_SEARCH_SWEEP = "a goal-search sweep"
TRAINING = "a training run"
TOURNAMENT = "a tournament league"

#: Marker files (herding.RESULTS is told apart by its "kind"): file name -> kind.
MARKERS = {
    "design.json": TRANSFER_STUDY,  # cli/transfer.py MARKER
    "goalsearch.json": GOAL_SEARCH,  # goalsearch.runner.MARKER
    "sweep.json": GOAL_SEARCH_SWEEP,  # goalsearch.sweep.SWEEP_MARKER
    "checkpoint.npz": TRAINING,  # training.state.CHECKPOINT
    "league.json": TOURNAMENT,  # tournament.league.LEAGUE_JSON
}
RESULTS = "results.json"
RESULTS_KINDS = {"herding": HERDING, "transfer-study": TRANSFER_STUDY}


def folder_kind(out: Path) -> str | None:
    """The kind of run whose files ``out`` holds (the words above); None: none known.
    A results.json that cannot be read is a ResultsError: it is not ours to replace."""
    for name, kind in MARKERS.items():
        if (out / name).exists():
            return kind
    path = out / RESULTS
    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ResultsError(
            f"{path}: unreadable ({exc}); not overwritten: use another --out"
        ) from None
    found = data.get("kind") if isinstance(data, dict) else None
    if found not in RESULTS_KINDS:
        raise ResultsError(f"{path}: not results of a known kind; not overwritten: another --out")
    return RESULTS_KINDS[found]


def claim_folder(out: Path, kind: str) -> None:
    """Refuse ``out`` if it holds a run of another kind than ``kind`` (nothing written)."""
    if not out.is_dir():
        return
    found = folder_kind(out)
    if found is not None and found != kind:
        raise ResultsError(f"--out {out}: holds {found}, not {kind}; use another --out")
