"""``knee-testbed benchmark``: a controller's score card on a benchmark suite.

Examples::

    knee-testbed benchmark --controller mylaws:proportional --suite quick
    knee-testbed benchmark --controller dual_loop --suite v1 --out renders/benchmark/dual_loop
    knee-testbed benchmark --controller all --suite v1   # every registered law's card
    knee-testbed benchmark --controller all --out renders/benchmark --leaderboard docs/benchmark.md

The controller and the two baselines (0 V and the Table 4.4 PID) run on every cell of
the suite; the card (card.json, card.md, card.html, card.png) is written complete or not
at all. The same command again resumes an interrupted run (the cells folder).
"""

from __future__ import annotations

import argparse

from knee_testbed.commands.arguments import add_executor_arguments
from knee_testbed.studies.benchmark.suite import SUITES

# What a command runs is imported inside its functions (start-up time): the CLI imports
# every command's module to build its parser, and `knee-testbed --help` takes 0.44 CPU s
# with them there against 1.07 s with them at the top.


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The controller, the suite, the folders and where the cells run.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The sub-command's parser, filled in place.
    """
    parser.add_argument(
        "--controller",
        required=True,
        metavar="NAME",
        help="a registry name, package.module:name of your own, or 'all' (every registered law)",
    )
    parser.add_argument(
        "--suite",
        default="v1",
        metavar="NAME|FILE",
        help=f"one of {', '.join(SUITES)}, or a suite's .json file (default v1)",
    )
    parser.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help="the card's folder (default renders/benchmark/<controller>; with all, the folder"
        " of the cards)",
    )
    parser.add_argument(
        "--cells",
        default=None,
        metavar="DIR",
        help="the resumable cells folder (default renders/benchmark-cells/<suite>-<hash>)",
    )
    parser.add_argument(
        "--leaderboard",
        default=None,
        metavar="FILE",
        help="then rank the current cards beside this one (the folder of the cards) in FILE's"
        " table between its leaderboard markers (docs/benchmark.md)",
    )
    parser.add_argument(
        "--about", default=None, help="a note for the card (e.g. a training budget)"
    )
    add_executor_arguments(parser)
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    """Runs the benchmark and prints each card's score and folder.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments of :func:`add_arguments`.

    Returns
    -------
    int
        The exit status: 0.

    Raises
    ------
    KneeTestbedError
        The library's refusals (an unknown suite or controller, a folder it may not
        write, a controller that raised), shown as one line (exit status 2).
    """
    import controllers as registry
    from knee_testbed.studies.benchmark.api import card_folders, run_benchmark
    from knee_testbed.studies.benchmark.board import check_guide, update_leaderboard

    if args.leaderboard:
        check_guide(args.leaderboard)
    laws = list(registry.REGISTRY) if args.controller.strip() == "all" else [args.controller]
    cards = run_benchmark(
        laws,
        args.suite,
        out=args.out,
        cells=args.cells,
        workers=args.workers,
        scheduler=args.scheduler,
        dask_local=args.dask_local,
        progress=not args.quiet,
        about={laws[0]: args.about} if args.about else None,
    )
    folders = card_folders(list(cards), args.out)
    for label, card in cards.items():
        score = "diverged" if card["score"] is None else f"{card['score']:.3f}"
        print(f"{label}: score {score} on {card['suite']['name']}; card in {folders[label]}")
    if args.leaderboard:
        label, card = next(iter(cards.items()))
        ranked, stale = update_leaderboard(args.leaderboard, folders[label].absolute().parent, card)
        left_out = f"; left out, not current: {', '.join(stale)}" if stale else ""
        print(f"leaderboard of {len(ranked)} cards in {args.leaderboard}{left_out}")
    return 0
