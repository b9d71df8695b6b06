"""``herdteam experiment compare DIR``: Table 3, jumpstart and the transfer rate (Eq. 6)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from herdteam.errors import ResultsError
from herdteam.experiments.herding import RESULTS, TABLE3, Condition
from herdteam.experiments.metrics import transfer_rate

#: The paper's Table 3 and its text (success %, convergence iteration; transfer rates).
PAPER_TABLE3 = {
    (True, 1, 1): (90.83, 49913),
    (True, 1, 2): (96.18, 29726),
    (True, 2, 2): (92.11, 48278),
    (True, 3, 2): (82.26, 46764),
    (False, 1, 1): (59.54, 49958),
    (False, 1, 2): (75.57, 49458),
    (False, 2, 2): (58.37, 32574),
    (False, 3, 2): (60.59, 45553),
}
PAPER_RATES = {1: 0.414, 2: 0.598, 3: 0.312}  # Eq. 6 per scenario (state space 2)
PAPER_JUMPSTART = {1: (29, 14), 2: (66, 24), 3: (42, 24)}  # % with / without transfer
WORDS = {1: "One", 2: "Two", 3: "Three"}


def load_results(out: Path) -> dict[str, Any]:
    path = out / RESULTS
    try:
        data: dict[str, Any] = json.loads(path.read_text())
    except FileNotFoundError:
        raise ResultsError(f"{path}: not found; run 'herdteam experiment herding' first") from None
    except (OSError, ValueError) as exc:
        raise ResultsError(f"{path}: unreadable ({exc})") from None
    if not isinstance(data, dict) or data.get("kind") != "herding":
        raise ResultsError(f"{path}: not herding experiment results")
    problem = _damage(data)
    if problem is not None:
        raise ResultsError(f"{path}: damaged herding results ({problem})")
    return data


_ESTIMATES = ("final_success", "convergence_iteration", "auc", "jumpstart")


def _damage(data: dict[str, Any]) -> str | None:
    """What is wrong with the parts of results.json the tables and figures read, if any
    (a file edited by hand, or cut short by a full disk)."""
    if not isinstance(data.get("steps"), int):
        return "no steps"
    conds = data.get("conditions")
    if not isinstance(conds, dict):
        return "no conditions"
    for key, entry in conds.items():
        try:
            Condition.from_key(key)
        except ResultsError:
            return f"{key!r} is not a condition"
        if not isinstance(entry, dict) or not isinstance(entry.get("label"), str):
            return f"{key}: not a condition's results"
        seeds = entry.get("seeds")
        if not isinstance(seeds, list) or not all(type(s) is int for s in seeds):
            return f"{key}: seeds is not a list of seeds"
        for name in _ESTIMATES:
            est = entry.get(name)
            if not isinstance(est, dict) or not all(
                _number_or_none(est.get(k)) for k in ("mean", "ci95")
            ):
                return f"{key}: {name} is not an estimate"
        if any(entry[name]["mean"] is None for name in ("auc", "jumpstart")):
            return f"{key}: no mean AUC or jumpstart"
    return None


def _number_or_none(value: Any) -> bool:
    return value is None or (isinstance(value, int | float) and not isinstance(value, bool))


def _fmt(est: dict[str, Any] | None, digits: int = 2) -> str:
    if not est or est.get("mean") is None:
        return "-"
    ci = est.get("ci95")
    text = f"{est['mean']:.{digits}f}"
    return text if ci is None else f"{text} ± {ci:.{digits}f}"


def comparisons(data: dict[str, Any]) -> list[dict[str, Any]]:
    """Per (scenario, state space, heuristics) with both arms: jumpstart and Eq. 6."""
    conds = data["conditions"]
    rows = []
    for key, entry in sorted(conds.items()):
        c = Condition.from_key(key)
        if not c.transfer:
            continue
        other = conds.get(Condition(c.scenario, c.state_space, False, c.heuristics).key)
        if other is None:
            continue
        auc_w, auc_wo = entry["auc"]["mean"], other["auc"]["mean"]
        rows.append(
            {
                "scenario": c.scenario,
                "state_space": c.state_space,
                "heuristics": c.heuristics,
                "jumpstart_with": entry["jumpstart"]["mean"],
                "jumpstart_without": other["jumpstart"]["mean"],
                "jumpstart_gain": entry["jumpstart"]["mean"] - other["jumpstart"]["mean"],
                "auc_with": auc_w,
                "auc_without": auc_wo,
                "transfer_rate": transfer_rate(auc_w, auc_wo),
                "paper_transfer_rate": PAPER_RATES.get(c.scenario) if c.state_space == 2 else None,
                "paper_jumpstart": PAPER_JUMPSTART.get(c.scenario) if c.state_space == 2 else None,
            }
        )
    return rows


def table3_markdown(data: dict[str, Any]) -> str:
    conds = data["conditions"]
    # a run with the corral swapped says so: its figures are not the paper's set-up
    corral = " the team's corral north-east;" if data.get("corral", "sw") == "ne" else ""
    lines = [
        f"Table 3 layout; {data['steps']} steps per game;{corral} mean ± 95% CI over seeds "
        "(paper's value in brackets).",
        "",
        "| Condition | Scenario | State space | Success (%) | Convergence iteration | "
        "AUC (%) | seeds |",
        "|---|---|---|---|---|---|---|",
    ]
    for c in TABLE3:
        entry = conds.get(c.key)
        paper = PAPER_TABLE3[(c.transfer, c.scenario, c.state_space)]
        cond = "With transfer" if c.transfer else "No transfer"
        if entry is None:
            lines.append(
                f"| {cond} | {WORDS[c.scenario]} | {c.state_space} | not run "
                f"[{paper[0]}] | [{paper[1]}] | - | 0 |"
            )
            continue
        lines.append(
            f"| {cond} | {WORDS[c.scenario]} | {c.state_space} "
            f"| {_fmt(entry['final_success'])} [{paper[0]}] "
            f"| {_fmt(entry['convergence_iteration'], 0)} [{paper[1]}] "
            f"| {_fmt(entry['auc'])} | {len(entry['seeds'])} |"
        )
    others = [(k, e) for k, e in sorted(conds.items()) if Condition.from_key(k) not in TABLE3]
    if others:
        lines += [
            "",
            "Other conditions (Fig. 14: without the Section 3.4 heuristics):",
            "",
            "| Condition | Success (%) | Convergence iteration | AUC (%) | Jumpstart (%) | seeds |",
            "|---|---|---|---|---|---|",
        ]
        for _key, e in others:
            lines.append(
                f"| {e['label']} | {_fmt(e['final_success'])} "
                f"| {_fmt(e['convergence_iteration'], 0)} | {_fmt(e['auc'])} "
                f"| {_fmt(e['jumpstart'])} | {len(e['seeds'])} |"
            )
    rows = comparisons(data)
    if rows:
        lines += [
            "",
            "| Scenario | State space | Heuristics | Jumpstart with / without (%) | "
            "paper | Transfer rate (Eq. 6) | paper |",
            "|---|---|---|---|---|---|---|",
        ]
        for r in rows:
            pj = r["paper_jumpstart"]
            lines.append(
                f"| {r['scenario']} | {r['state_space']} | {'on' if r['heuristics'] else 'off'} "
                f"| {r['jumpstart_with']:.2f} / {r['jumpstart_without']:.2f} "
                f"| {f'{pj[0]} / {pj[1]}' if pj else '-'} "
                f"| {r['transfer_rate']:.3f} "
                f"| {r['paper_transfer_rate'] if r['paper_transfer_rate'] is not None else '-'} |"
            )
    return "\n".join(lines) + "\n"


def compare(out: Path) -> tuple[str, Path]:
    data = load_results(out)
    text = table3_markdown(data)
    path = out / "table3.md"
    path.write_text(text, encoding="utf-8")
    (out / "comparisons.json").write_text(json.dumps(comparisons(data), indent=1))
    return text, path
