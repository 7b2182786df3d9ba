"""``knee-testbed compare``: several controllers on one task, side by side, with a report
(``knee_testbed.comparisons.comparison.compare``); prints the comparison as a table.

Writes one folder (complete or absent): ``runs/<controller>/`` (a run folder each),
``summary.csv``, ``comparison.png``, ``comparison.mp4`` (a grid, one labelled panel per
controller, frame-synchronous), ``report.html`` (self-contained; the videos sit next to
it) and ``config.json``. Runs go to a pool of ``--jobs`` processes (fresh interpreters,
one GL context each).
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Mapping, Sequence
from typing import Any

from knee_testbed.commands.arguments import (
    add_common_arguments,
    parse_assignments,
    positive_number,
    video_settings,
)
from knee_testbed.comparisons.lineup import DEFAULT_MAX_RUNS

# What a command runs is imported inside its functions (start-up time): the CLI imports
# every command's module to build its parser, and `knee-testbed --help` takes 0.44 CPU s
# with them there against 1.07 s with them at the top.


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``--controllers``, ``--jobs``, ``--seeds``, ``--max-runs`` and the options of ``run``
    (:func:`~knee_testbed.commands.arguments.add_common_arguments`).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The sub-command's parser, filled in place.
    """
    parser.add_argument(
        "--controllers",
        default="all",
        metavar="A,B,C",
        help="comma-separated registry names or package.module:name of your own, or 'all'"
        " (default: every registered controller)",
    )
    add_common_arguments(parser)
    parser.epilog = (
        "--gain name=value applies to every compared controller that has that gain;"
        " controller.name=value to one of them."
    )
    parser.add_argument(
        "--jobs",
        type=int,
        default=None,
        help="parallel runs (default: the number of cores, at most 2)",
    )
    parser.add_argument(
        "--seeds",
        type=positive_number(int, "--seeds"),
        default=1,
        metavar="N",
        help="run each controller with seeds --seed ... --seed + N - 1: mean and spread per"
        " controller (videos and plots of the first seed only)",
    )
    parser.add_argument(
        "--run-plots",
        action="store_true",
        help="write each run's plot.png, shown in the report (0.32 CPU s a 20 s run, whose"
        " physics takes about as much; `knee-testbed report DIR` draws them later)",
    )
    parser.add_argument(
        "--max-runs",
        type=positive_number(int, "--max-runs"),
        default=DEFAULT_MAX_RUNS,
        metavar="N",
        help=f"refuse a comparison of more runs (controllers x seeds; default {DEFAULT_MAX_RUNS})",
    )


TERMINAL_COLUMNS = (
    ("rms_error", "RMS err (deg)", math.degrees(1.0)),
    ("max_abs_error", "max err (deg)", math.degrees(1.0)),
    ("oscillation_rms", "osc (deg)", math.degrees(1.0)),
    ("mean_abs_u", "mean |u| (V)", 1.0),
    ("gap_fraction", "in gap (%)", 100.0),
)
"""(metric, header, scale) of the table ``compare`` prints: angles in degrees."""


def print_table(
    results: Sequence[Any],
    verdicts: Mapping[str, tuple[str, str]],
    across: Mapping[str, Mapping[str, Any]] | None = None,
) -> None:
    """Prints the comparison as a person reads it: degrees, units in the headers, the
    verdicts; with several seeds, each metric's mean (and the RMS error's standard
    deviation).

    Parameters
    ----------
    results : sequence of Result
        One run per controller, in the table's order.
    verdicts : mapping of str to tuple of str
        Controller -> (verdict, reason).
    across : mapping, optional
        With several seeds, controller -> {metric: (mean, std)}
        (``knee_testbed.comparisons.spread.spread``); the cells then show the means.
    """
    headers = "".join(f"{h:>15}" for _, h, _ in TERMINAL_COLUMNS)
    print(f"  {'controller':<17}{headers}  verdict")
    for result in results:
        cells = ""
        for key, _, scale in TERMINAL_COLUMNS:
            if across is None:
                value, std = result.metrics.get(key), None
            else:
                value, std = across[result.controller].get(key, (None, None))
            text = "-" if value is None else f"{value * scale:.3g}"
            if key == "rms_error" and std is not None and math.isfinite(std):
                text += f"+-{std * scale:.1g}"
            cells += f"{text:>15}"
        label, reason = verdicts[result.controller]
        print(f"  {result.controller:<17}{cells}  {label} ({reason})")


def run_count(controllers: int, seeds: int) -> str:
    """How many runs a comparison made, as its first line says it.

    Parameters
    ----------
    controllers : int
        The compared controllers.
    seeds : int
        The seeds each ran with.

    Returns
    -------
    str
        ``"<n> runs"``, with ``(<controllers> controllers x <seeds> seeds)`` for several
        seeds.

    Examples
    --------
    >>> run_count(3, 1), run_count(3, 3)
    ('3 runs', '9 runs (3 controllers x 3 seeds)')
    """
    total = f"{controllers * seeds} run{'s' if controllers * seeds != 1 else ''}"
    return total if seeds == 1 else f"{total} ({controllers} controllers x {seeds} seeds)"


def run(args: argparse.Namespace) -> int:
    """Runs the comparison into ``--out`` (default ``renders/compare-<task>-<time>``) and
    prints its table (unless ``--quiet``) and its report's path.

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
    UsageError
        If a ``--set``, ``--gain`` or ``--task-arg`` value is malformed.
    KneeTestbedError
        The library's refusals, shown as one line naming the flag (exit status 2):
        ``InvalidInputError`` on bad input, ``UnsafeOutputError`` when ``--out`` may not
        be written.
    """
    from knee_testbed.comparisons.comparison import compare
    from knee_testbed.runs.experiment import format_path
    from knee_testbed.runs.inputs import default_out

    start = time.perf_counter()
    comparison = compare(
        args.controllers,
        args.task,
        seeds=args.seeds,
        seed=args.seed,
        duration=args.duration,
        fidelity=args.fidelity,
        params=parse_assignments(args.set, "--set"),
        gains=parse_assignments(args.gain, "--gain"),
        task_kwargs=parse_assignments(args.task_arg, "--task-arg"),
        video=video_settings(args),
        timeseries=args.timeseries,
        run_plots=args.run_plots,
        out=args.out if args.out is not None else default_out("compare", args.task),
        jobs=args.jobs,
        progress=not args.quiet,
        max_runs=args.max_runs,
        law_timeout=args.law_timeout,
    )
    target = comparison.path
    if not args.quiet:
        config = comparison.config
        print(
            f"{run_count(len(comparison.results), len(config['seeds']))} of"
            f" {config['duration']:g} s on {args.task} in {time.perf_counter() - start:.1f} s"
        )
        print_table(comparison.results, comparison.verdicts, comparison.spread)
        print(f"wrote {format_path(target)}")
    print(f"report: {format_path(target / 'report.html')}")
    return 0
