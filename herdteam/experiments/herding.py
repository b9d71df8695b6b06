"""The herding experiments of the paper (Tables 1-3, Figs 8-14), run in-process.

A *condition* is (scenario, state space, transfer, heuristics); a *job* is one seed of a
condition: one game on the scenario's map drawn with that seed, played by the same
learning team as live play (``herdteam.learning``) through
:func:`~herdteam.drivers.inprocess.play_inprocess`. Each finished job writes
``DIR/<condition>/seed<k>.csv`` (step, success in percent) and ``seed<k>.json`` (its
metrics and settings) atomically, so an interrupted run resumes where it stopped and the
results do not depend on ``--jobs`` or ``--executor``.
"""

from __future__ import annotations

import json
import time
import tomllib
import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any, Generic, Protocol, TypeVar

import numpy as np
import numpy.typing as npt

from herdteam.errors import ConfigError, ResultsError
from herdteam.experiments.executor import SERIAL, Executor
from herdteam.experiments.jobs import JobProgress, Sink
from herdteam.experiments.metrics import curve_metrics, estimate
from herdteam.files import atomic_write

STATE_SPACES = {1: (10, 5), 2: (20, 10)}  # Table 2: (d, a)
RESULTS = "results.json"
KIND = "herding"
#: The learning team's corral (scenario_config): the scenarios' south-west one, or the
#: north-east one (the corners swap owners), where the real server's cows do not freeze.
CORRALS = ("sw", "ne")


@dataclass(frozen=True, slots=True)
class Condition:
    scenario: int
    state_space: int
    transfer: bool
    heuristics: bool = True

    @property
    def key(self) -> str:
        t = "transfer" if self.transfer else "notransfer"
        h = "heur" if self.heuristics else "noheur"
        return f"s{self.scenario}-ss{self.state_space}-{t}-{h}"

    @property
    def d_a(self) -> tuple[int, int]:
        return STATE_SPACES[self.state_space]

    def policy_table(self, variant: str) -> dict[str, Any]:
        """The learning team's ``[policy]`` keys for this condition in ``variant``."""
        d, a = self.d_a
        return {
            **VARIANTS[variant],
            "d": d,
            "a": a,
            "transfer": self.transfer,
            "heuristics": self.heuristics,
        }

    def label(self) -> str:
        t = "with transfer" if self.transfer else "no transfer"
        h = "" if self.heuristics else ", no heuristics"
        return f"scenario {self.scenario}, state space {self.state_space}, {t}{h}"

    @classmethod
    def from_key(cls, key: str) -> Condition:
        try:
            s, ss, t, h = key.split("-")
            return cls(int(s[1:]), int(ss[2:]), t == "transfer", h == "heur")
        except (ValueError, IndexError):
            raise ResultsError(f"{key!r} is not a condition folder name") from None


#: Table 3's eight conditions, plus the two Fig. 14 needs (heuristics on/off).
TABLE3 = tuple(
    Condition(s, ss, t) for t in (True, False) for s, ss in ((1, 1), (1, 2), (2, 2), (3, 2))
)
FIG14 = (Condition(1, 2, True, False), Condition(1, 2, False, False))


#: Learning settings per variant. "paper": the paper's reward as printed (every agent is
#: credited with the team's capture gain, no shaping, gamma 0.9); "tuned": the package
#: defaults (own-herd credit, potential-based shaping, gamma 0.95; docs/learning.md).
VARIANTS: dict[str, dict[str, Any]] = {
    "paper": {"credit": "team", "shaping": False, "gamma": 0.9},
    "tuned": {},
}


@dataclass(frozen=True, slots=True)
class Job:
    condition: Condition
    seed: int
    steps: int
    scoring: str | None = None  # None: the scenario file's
    variant: str = "paper"
    corral: str = "sw"  # scenario_config's

    @property
    def stem(self) -> str:
        return f"seed{self.seed}"

    @property
    def folder(self) -> str:
        return self.condition.key

    def game(self) -> tuple[Any, dict[str, Any], int]:
        """The world, the learning team's ``[policy]`` keys and the team's seed."""
        table = self.condition.policy_table(self.variant)
        scenario = self.condition.scenario
        config = scenario_config(scenario, self.seed, self.steps, self.scoring, corral=self.corral)
        return config, table, self.seed

    def settings(self) -> dict[str, Any]:
        d, a = self.condition.d_a
        return {
            "condition": self.condition.key,
            "scenario": self.condition.scenario,
            "state_space": self.condition.state_space,
            "d": d,
            "a": a,
            "transfer": self.condition.transfer,
            "heuristics": self.condition.heuristics,
            "seed": self.seed,
            "steps": self.steps,
            "scoring": self.scoring,
            "variant": self.variant,
            # only when not the default: the games from before the option stay valid
            **({} if self.corral == "sw" else {"corral": self.corral}),
        }


def scenario_config(
    scenario: int,
    seed: int,
    steps: int,
    scoring: str | None = None,
    agents: int | None = None,
    rules: str | None = None,
    corral: str = "sw",
) -> Any:
    """The scenario's world with its map drawn from ``seed`` (one map per seed);
    ``agents``: the team's herders (None: the scenario's six); ``rules``: the rules
    profile (None: the file's); ``corral``: the learning team's corral, ``"sw"`` (the
    scenarios' own, south-west) or ``"ne"`` (the two corner corrals swap owners; map,
    obstacles, cows and starts stay: scripts/corral_corner.py, docs/results.md)."""
    from fake_massim.configs import bundled_path
    from fake_massim.tomlconfig import parse_config

    if scenario not in (1, 2, 3):
        raise ConfigError(f"scenario {scenario}: no such scenario (scenarios are 1, 2, 3)")
    path = bundled_path(f"scenario{scenario}")
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    data["seed"] = seed
    data["steps"] = steps
    if scoring is not None:
        data["scoring"] = scoring
    if agents is not None:
        data["teams"][0]["agents"] = agents
    if rules is not None:
        data["rules"] = rules
    if corral not in CORRALS:
        raise ConfigError(f"corral {corral!r}: not one of {', '.join(CORRALS)}")
    config = parse_config(data, path.parent)
    if corral == "ne":
        own, other = config.corrals
        config = replace(config, corrals=(other, own))
    return config


class GameJob(Protocol):
    """What the files and :func:`run_all` need of a job: its folder, file stem, steps,
    settings and its game (a herding :class:`Job`, a transfer-study game)."""

    @property
    def folder(self) -> str: ...
    @property
    def stem(self) -> str: ...
    @property
    def steps(self) -> int: ...
    def settings(self) -> dict[str, Any]: ...
    def game(self) -> tuple[Any, dict[str, Any], int]: ...


G = TypeVar("G", bound=GameJob)


def run_job(job: Job, progress: Sink | None = None) -> dict[str, Any]:
    """Play one job; returns its summary (also the content of seed<k>.json)."""
    return run_batch(GameBatch((job,)), progress)[0]


def play_learning_game(
    config: Any, policy_table: dict[str, Any], seed: int, progress: Sink | None = None
) -> dict[str, Any]:
    """One game of the learning team (``[policy]`` keys ``policy_table``) on ``config``:
    the summary of a job's files without its settings (the curve under "curve")."""
    return play_learning_games([(config, policy_table, seed)], progress)[0]


def play_learning_games(
    games: Sequence[tuple[Any, dict[str, Any], int]], progress: Sink | None = None
) -> list[dict[str, Any]]:
    """Several games (world, ``[policy]`` keys, seed) of one policy table and world shape,
    played at once by the batch runner (:mod:`herdteam.experiments.batchplay`); each
    game's summary as :func:`play_learning_game`'s. A game plays the same alone or with
    others, so the files do not depend on the batch size."""
    from herdteam.experiments.batchplay import play_learning_batch
    from herdteam.learning.config import LearningConfig
    from herdteam.learning.state import state_space_for

    configs = [g[0] for g in games]
    config = configs[0]
    learning = LearningConfig.from_mapping({**games[0][1], "total_cows": len(config.cows)})
    n = len(games)

    def tick(step: int) -> None:
        if progress is not None and (step + 1) % 1000 == 0:
            progress.put(1000 * n)

    started = time.perf_counter()
    result = play_learning_batch(configs, learning, [g[2] for g in games], tick)
    seconds = (time.perf_counter() - started) / n
    if progress is not None:
        progress.put((config.steps % 1000) * n)
    space = state_space_for(learning.d, learning.a, config.width, config.height)
    out = []
    for g in range(n):
        curve = result.herded[:, g, 0].astype(np.float64) * 100.0
        out.append(
            {
                "commit": None,  # filled in where the files are written (a node may have no git)
                "metrics": asdict(curve_metrics(curve)),
                "state_space_size": int(space.size),
                "cows": len(configs[g].cows),
                "seconds": seconds,  # the batch's time over its games
                "steps_per_second": config.steps / seconds if seconds > 0 else None,
                "curve": curve,
            }
        )
    return out


@dataclass(frozen=True, slots=True)
class GameBatch(Generic[G]):
    """Games played at once by one worker (``--batch``): same policy table and world shape."""

    jobs: tuple[G, ...]

    @property
    def steps(self) -> int:
        return sum(j.steps for j in self.jobs)


def run_batch(batch: GameBatch[Any], progress: Sink | None = None) -> list[dict[str, Any]]:
    """Play a batch of jobs; their summaries (the content of each seed<k>.json)."""
    games = [j.game() for j in batch.jobs]
    summaries = play_learning_games(games, progress)
    return [{"settings": j.settings(), **s} for j, s in zip(batch.jobs, summaries, strict=True)]


def batch_key(job: GameJob) -> str:
    """Jobs of one key may share a batch: the same policy table and world shape."""
    from fake_massim.batch import batch_shape

    config, table, _ = job.game()
    # the world batch's own rule (team sizes, cows, rules, ...): a key never mixes shapes
    shape = {k: str(v) for k, v in batch_shape(config).items()}
    return json.dumps([table, shape], sort_keys=True, default=str)


def batches(jobs: Sequence[G], size: int) -> list[GameBatch[G]]:
    """``jobs`` in batches of up to ``size`` of one :func:`batch_key`, in job order (a
    batch starts where its first job stood)."""
    groups: dict[str, list[G]] = {}
    for j in jobs:
        groups.setdefault(batch_key(j), []).append(j)
    out: list[tuple[int, GameBatch[G]]] = []
    first = {id(j): i for i, j in enumerate(jobs)}
    for members in groups.values():
        for k in range(0, len(members), size):
            chunk = tuple(members[k : k + size])
            out.append((first[id(chunk[0])], GameBatch(chunk)))
    return [b for _, b in sorted(out, key=lambda item: item[0])]


def _commit() -> str | None:
    """The code version of this checkout (recorded with each job, not part of its
    settings; the executor checks that every node runs the same code)."""
    from herdteam.experiments.provenance import code_version

    return code_version().short()


# --- files -----------------------------------------------------------------------------




def save_job(out: Path, job: GameJob, summary: dict[str, Any]) -> None:
    folder = out / job.folder
    folder.mkdir(parents=True, exist_ok=True)
    curve: npt.NDArray[np.float64] = summary.pop("curve")
    lines = ["step,success"] + [f"{i},{v:.4f}" for i, v in enumerate(curve.tolist())]
    atomic_write(folder / f"{job.stem}.csv", ("\n".join(lines) + "\n").encode())
    # the json last: its presence marks the job done (the csv is already in place)
    atomic_write(folder / f"{job.stem}.json", json.dumps(summary, indent=1).encode())


def load_job(out: Path, job: GameJob) -> dict[str, Any] | None:
    """A finished job's summary, or None if it must (re)run."""
    path = out / job.folder / f"{job.stem}.json"
    if not path.exists() or not (out / job.folder / f"{job.stem}.csv").exists():
        return None
    try:
        summary: dict[str, Any] = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    settings = summary.get("settings")
    if isinstance(settings, dict):
        settings.setdefault("variant", "paper")  # files from before variants existed
    return summary if settings == job.settings() else None


def load_curve(out: Path, condition: Condition | str, seed: int) -> npt.NDArray[np.float64]:
    """A game's success curve; ``condition``: a herding condition or a job's folder name."""
    folder = condition.key if isinstance(condition, Condition) else condition
    path = out / folder / f"seed{seed}.csv"
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # an empty file: refused just below instead
            data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except (OSError, ValueError) as exc:
        raise ResultsError(f"{path}: unreadable success curve ({exc})") from None
    if data.ndim != 2 or data.shape[0] == 0 or data.shape[1] != 2:
        raise ResultsError(f"{path}: damaged success curve (not lines of step,success)")
    return np.asarray(data[:, 1], dtype=np.float64)


# --- running many jobs -----------------------------------------------------------------


def run_all(
    jobs: Sequence[G],
    out: Path,
    executor: Executor = SERIAL,
    on_done: Callable[[G], None] | None = None,
    batch: int = 1,
) -> None:
    """Run the jobs not done yet on ``executor`` (local processes or a Ray cluster), in
    batches of up to ``batch`` games per worker (:func:`batches`).

    ``on_done(job)`` is called after each job's files are written (the CLI refreshes
    results.json there, so an interrupted run still has up-to-date results).
    """
    todo = [j for j in jobs if load_job(out, j) is None]
    if not todo:
        return
    progress = JobProgress(sum(j.steps for j in todo), len(jobs) - len(todo), len(jobs))
    commit = _commit()

    def done(group: GameBatch[G], summaries: list[dict[str, Any]]) -> None:
        for job, summary in zip(group.jobs, summaries, strict=True):
            save_job(out, job, {**summary, "commit": commit})
            if on_done is not None:
                on_done(job)

    executor.run(batches(todo, max(1, batch)), run_batch, done, progress)


# --- aggregation ---------------------------------------------------------------------


def aggregate(
    out: Path,
    conditions: Iterable[Condition],
    seeds: Sequence[int],
    steps: int,
    scoring: str | None = None,
    variant: str = "paper",
    corral: str = "sw",
) -> dict[str, Any]:
    """results.json: per condition, the metrics over seeds (mean and 95% CI)."""
    table: dict[str, Any] = {}
    for cond in conditions:
        jobs = [Job(cond, s, steps, scoring, variant, corral) for s in seeds]
        summaries = [load_job(out, job) for job in jobs]
        done = [s for s in summaries if s is not None]
        if not done:
            continue
        metric = {k: estimate([s["metrics"][k] for s in done]) for k in done[0]["metrics"]}
        rates = [s["steps_per_second"] for s in done if s.get("steps_per_second")]
        table[cond.key] = {
            "label": cond.label(),
            "scenario": cond.scenario,
            "state_space": cond.state_space,
            "d_a": list(cond.d_a),
            "transfer": cond.transfer,
            "heuristics": cond.heuristics,
            "seeds": [s["settings"]["seed"] for s in done],
            "state_space_size": done[0]["state_space_size"],
            "final_success": metric["final"].to_json(),
            "convergence_iteration": metric["convergence"].to_json(),
            "auc": metric["auc"].to_json(),
            "jumpstart": metric["jumpstart"].to_json(),
            "peak": metric["peak"].to_json(),
            "steps_per_second_median": float(np.median(rates)) if rates else None,
        }
    return {
        "kind": KIND,
        "steps": steps,
        "scoring": scoring,
        "variant": variant,
        "corral": corral,
        "conditions": table,
    }


def run_words(steps: int, scoring: str | None, variant: str, corral: str) -> str:
    """A herding run's settings as the flags that give them."""
    words = f"--steps {steps} --variant {variant} --corral {corral}"
    return words + (f" --scoring {scoring}" if scoring is not None else "")


def claim_results_folder(
    out: Path, steps: int, scoring: str | None, variant: str, corral: str
) -> None:
    """Refuse ``out`` if it holds another kind of run, or herding results of other
    settings: their games have the same file names (a condition's seed<k>) and would be
    replaced one by one."""
    from herdteam.experiments.folders import HERDING, claim_folder

    claim_folder(out, HERDING)  # reads results.json, if any: unreadable is refused there
    path = out / RESULTS
    if not path.exists():
        return
    old = json.loads(path.read_text())
    theirs = run_words(
        old.get("steps"), old.get("scoring"), old.get("variant", "paper"), old.get("corral", "sw")
    )
    mine = run_words(steps, scoring, variant, corral)
    if theirs != mine:
        raise ResultsError(
            f"--out {out}: holds herding results of {theirs}, not {mine}; use another --out"
        )


def write_results(out: Path, results: dict[str, Any]) -> Path:
    path = out / RESULTS
    old: dict[str, Any] = {}
    if path.exists():
        try:
            old = json.loads(path.read_text())
        except ValueError:
            old = {}
    same_run = old.get("steps") == results["steps"]
    same_run &= old.get("variant", "paper") == results["variant"]
    same_run &= old.get("corral", "sw") == results["corral"]
    if old.get("kind") == KIND and same_run:
        merged = dict(old.get("conditions", {}))
        merged.update(results["conditions"])
        results = {**results, "conditions": merged}
    atomic_write(path, json.dumps(results, indent=1).encode())
    return path
