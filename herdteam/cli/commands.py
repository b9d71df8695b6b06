"""Registration of the subcommands beyond ``replay``: run, match, experiment, plot.

Kept apart from :mod:`herdteam.cli` so each layer's command code lives with its layer;
handlers import their layer lazily, which keeps ``herdteam --help`` fast and lets the
optional extras (matplotlib) be missing until used.
"""

from __future__ import annotations

import argparse
import asyncio
import json
from pathlib import Path

from herdteam.cli.executor import add_batch_argument, add_executor_arguments
from herdteam.learning.config import add_cli_arguments, cli_table
from herdteam.policies import POLICIES

POLICY_HELP = (
    f"a policy: {', '.join(POLICIES)}, a name an installed package registers "
    "(entry points herdteam.policies), an import path module:Name, or a policy file "
    "(TOML: policy = NAME and an [options] table)"
)


def _record_dir(args: argparse.Namespace) -> Path | None:
    return None if args.no_record else Path(args.record_dir)


def _cmd_run(args: argparse.Namespace) -> int:
    from herdteam.cli.play import RunRequest, run_team, stats_json

    req = RunRequest(
        team_file=Path(args.team),
        host=args.host,
        port=args.port,
        policy=args.policy,
        policy_options=tuple(cli_table(args).items()),
        seed=args.seed,
        record=_record_dir(args),
        quiet=args.json,
    )
    stats = asyncio.run(run_team(req))  # Ctrl-C: cli.main prints one line, exit 130
    if args.json:
        print(json.dumps(stats_json(stats)))
    else:
        for s in stats.simulations:
            print(
                f"simulation {s.sim_id} vs {s.opponent or '(no opponent)'}: "
                f"{s.result or 'unfinished'}, "
                f"score {s.score}"
            )
        print(
            f"final: {stats.steps} steps, {len(stats.simulations)} simulation(s), "
            f"{stats.fallbacks} fallbacks, {stats.reconnects} reconnects"
        )
    return 0


def _cmd_match(args: argparse.Namespace) -> int:
    if args.view:
        from herdteam.view.cli import match_with_view

        return match_with_view(args, _cmd_match)
    from herdteam.cli.play import MatchRequest, play_match

    req = MatchRequest(
        configs=tuple(args.config or ()),
        simulations=args.simulations,
        steps=args.steps,
        seed=args.seed,
        policy=args.policy or "learning",
        opponent=args.opponent,
        policy_options=tuple(cli_table(args).items()),
        record=_record_dir(args),
        quiet=args.json,
        world_log=getattr(args, "world_log", None),
        pacing=args.pacing,
    )
    out = asyncio.run(play_match(req))
    if args.json:
        print(json.dumps(out))
    else:
        if args.simulations > 1:
            from herdteam.cli.matches import match_lines

            print("\n".join(match_lines(out)))
        s = out["score"]
        print(
            f"match on {out['config']}: ours ({out['teams']['ours']}, {out['policy']}) "
            f"{s['ours']} - {s['theirs']} theirs ({out['teams']['theirs']}, "
            f"{out['opponent']}); winner: {out['winner']}"
        )
        print(
            f"{out['steps']} steps at {out['steps_per_second']} steps/s, "
            f"{out['missed_deadlines']} missed deadlines, {out['reconnects']} reconnects"
        )
        if out["tables"] is not None:
            t = out["tables"]
            which = "shipped" if t["shipped"] else t["file"] or "empty"
            print(f"ours' Q-tables ({which}): {t['note']}")
    return 0


def _cmd_check_policy(args: argparse.Namespace) -> int:
    from herdteam.testing import check_policy

    print(check_policy(args.policy, config=args.config, steps=args.steps, seed=args.seed))
    return 0


def _add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--policy", metavar="POLICY", help=f"our team's policy: {POLICY_HELP}")
    p.add_argument("--seed", type=int, default=0, help="seed of the team's random streams")
    p.add_argument("--json", action="store_true", help="print one JSON object at the end")
    p.add_argument("--record-dir", default="runs", help="where session recordings go")
    p.add_argument("--no-record", action="store_true", help="do not record the sessions")
    add_cli_arguments(p)  # the learning policy's options, the team file's [policy] keys


def add_parsers(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    run = sub.add_parser("run", help="play against a MASSIM 2008 server")
    run.add_argument("--team", required=True, help="team file (TOML), e.g. configs/team-2008.toml")
    run.add_argument("--host", help="server host (default: the team file's, else 127.0.0.1)")
    run.add_argument("--port", type=int, help="server port (default: the team file's)")
    _add_common(run)
    run.set_defaults(func=_cmd_run)

    match = sub.add_parser(
        "match", help="a local match against the bundled fake server and an opponent team"
    )
    match.add_argument(
        "--config",
        action="append",
        metavar="FILE",
        help="world config (TOML or MASSIM XML, or a bundled name); default: the 2008 map; "
        "repeatable with --simulations: simulation k plays the k-th (from the first again "
        "when fewer; default map2008, contest70, contest100)",
    )
    match.add_argument(
        "--simulations",
        type=int,
        default=1,
        metavar="N",
        help="a contest match: N simulations back to back against the same opponent on the "
        "same connections, the learning team learning on through them (default 1)",
    )
    match.add_argument("--steps", type=int, help="override the number of steps")
    match.add_argument(
        "--opponent",
        metavar="POLICY",
        default="baseline",
        help="the opponent team's policy (default: baseline; any POLICY as --policy)",
    )
    match.add_argument(
        "--view", metavar="PAGE", help="write the game as an HTML page (herdteam view)"
    )
    match.add_argument(
        "--pacing",
        metavar="real|FILE",
        help="the server spreads each team's perceptions of a step as a real server does "
        "('real': the recorded spread of a real MASSIM server)",
    )
    _add_common(match)
    match.set_defaults(func=_cmd_match, policy=None)

    check = sub.add_parser(
        "check-policy",
        help="play short seeded games in process and check a policy (herdteam.testing)",
    )
    check.add_argument("policy", metavar="POLICY", help=POLICY_HELP)
    check.add_argument("--config", default="map2008", help="world config (default: map2008)")
    check.add_argument("--steps", type=int, default=40, help="steps per simulation")
    check.add_argument("--seed", type=int, default=0)
    check.set_defaults(func=_cmd_check_policy)

    _add_experiment(sub)
    from herdteam.cli.tournament import add_tournament_parser
    from herdteam.cli.train import add_train_parser

    add_tournament_parser(sub)
    add_train_parser(sub)
    plot = sub.add_parser("plot", help="figures from experiment results (needs matplotlib)")
    plot.add_argument("dir", help="an experiment's --out folder")
    plot.set_defaults(func=_cmd_plot)


def _cmd_herding(args: argparse.Namespace) -> int:
    from herdteam.cli.executor import executor_spec
    from herdteam.errors import ConfigError
    from herdteam.experiments.batchplay import MAX_STEPS
    from herdteam.experiments.executor import open_executor
    from herdteam.experiments.herding import (
        FIG14,
        TABLE3,
        Condition,
        Job,
        aggregate,
        claim_results_folder,
        run_all,
        write_results,
    )
    from herdteam.files import make_out_folder

    if args.seeds < 1:
        raise ConfigError(f"--seeds {args.seeds}: at least one game per condition")
    if not 1 <= args.steps <= MAX_STEPS:
        raise ConfigError(f"--steps {args.steps}: from 1 to {MAX_STEPS:,} steps a game")
    transfers = [args.transfer] if args.transfer is not None else [True, False]
    heuristics = [args.heuristics] if args.heuristics is not None else [True]
    if args.preset == "table3":
        conditions = [*TABLE3, *FIG14]
    else:
        conditions = [
            Condition(s, ss, t, h)
            for s in args.scenario
            for ss in args.state_space
            for t in transfers
            for h in heuristics
        ]
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    # seed-major order: an interrupted run has about as many seeds for every condition
    jobs = [
        Job(c, seed, args.steps, args.scoring, args.variant, args.corral)
        for seed in seeds
        for c in conditions
    ]
    spec = executor_spec(args)  # before any file is written: a bad option fails fast
    out = Path(args.out)
    claim_results_folder(out, args.steps, args.scoring, args.variant, args.corral)
    make_out_folder(out)

    def refresh(_job: Job | None = None) -> None:
        write_results(
            out,
            aggregate(out, conditions, seeds, args.steps, args.scoring, args.variant, args.corral),
        )

    with open_executor(spec, -(-len(jobs) // args.batch)) as executor:
        run_all(jobs, out, executor, on_done=refresh, batch=args.batch)
    refresh()
    path = out / "results.json"
    print(f"{len(jobs)} games in {out}; results in {path}")
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from herdteam.experiments.compare import compare

    text, path = compare(Path(args.dir))
    print(text, end="")
    print(f"(written to {path})")
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    from herdteam.errors import ResultsError

    folder = Path(args.dir)
    if not folder.is_dir():
        raise ResultsError(f"{folder}: no such results folder")
    from herdteam.experiments.goalsearch.plots import plot_goal_search
    from herdteam.experiments.goalsearch.runner import is_goal_search_dir

    if is_goal_search_dir(folder):
        written = plot_goal_search(folder)
    else:
        from herdteam.experiments.plots import plot_herding

        written = plot_herding(folder)
    for path in written:
        print(path)
    return 0


def _add_experiment(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from herdteam.experiments.herding import CORRALS

    exp = sub.add_parser("experiment", help="run the paper's experiments (in-process, no TCP)")
    kinds = exp.add_subparsers(dest="experiment", metavar="EXPERIMENT")
    kinds.required = True
    h = kinds.add_parser("herding", help="Table 3 / Figs 8-14: knowledge transfer in herding")
    h.add_argument(
        "--scenario",
        type=int,
        nargs="+",
        choices=(1, 2, 3),
        default=[1],
        help="Table 1 scenario(s)",
    )
    h.add_argument(
        "--state-space",
        type=int,
        nargs="+",
        choices=(1, 2),
        default=[2],
        help="Table 2 state space(s): 1 = d10/a5, 2 = d20/a10",
    )
    h.add_argument(
        "--transfer",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="with (--transfer) or without (--no-transfer); default both",
    )
    h.add_argument(
        "--heuristics",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="exploration heuristics of Section 3.4 (default on)",
    )
    h.add_argument(
        "--preset",
        choices=("table3",),
        default=None,
        help="table3: Table 3's eight conditions plus Fig. 14's two without "
        "heuristics (overrides --scenario/--state-space/--transfer/--heuristics)",
    )
    h.add_argument(
        "--steps", type=int, default=50000, help="steps per game (paper: 50,000; at most 1,000,000)"
    )
    h.add_argument("--seeds", type=int, default=10, help="games (seeds) per condition (>= 1)")
    h.add_argument("--first-seed", type=int, default=0)
    h.add_argument(
        "--scoring",
        choices=("massim2011", "protocol2008"),
        default=None,
        help="override the scenario's scoring profile",
    )
    h.add_argument(
        "--variant",
        choices=("paper", "tuned"),
        default="paper",
        help="paper: the paper's reward as printed (team credit, no shaping, "
        "gamma 0.9); tuned: the package defaults (own-herd credit, shaping, "
        "gamma 0.95; docs/learning.md)",
    )
    h.add_argument(
        "--corral",
        choices=CORRALS,
        default="sw",
        help="the learning team's corral: sw, the scenarios' own (default), or ne "
        "(the corner corrals swap owners; docs/results.md, the corral's corner)",
    )
    add_executor_arguments(h, jobs_help="processes (default: the cores)")
    add_batch_argument(h)
    h.add_argument(
        "--out",
        required=True,
        help="results folder (resumable; refused if it holds another kind of run or herding "
        "results of other --steps, --variant, --corral or --scoring)",
    )
    h.set_defaults(func=_cmd_herding)
    c = kinds.add_parser("compare", help="Table 3, jumpstart and transfer rate (Eq. 6)")
    c.add_argument("dir", help="a herding --out folder")
    c.set_defaults(func=_cmd_compare)
    from herdteam.cli.goalsearch import add_goal_search_parser
    from herdteam.cli.transfer import add_transfer_study_parser

    add_goal_search_parser(kinds)
    add_transfer_study_parser(kinds)
