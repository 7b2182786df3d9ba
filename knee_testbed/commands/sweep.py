"""``knee-testbed sweep``: many runs over a grid or a random sample, resumable, local or Dask.

Examples::

    knee-testbed sweep --controller pid,robust --grid mesh_gap_deg=1.5:3.0:7 \\
        --grid leg_length=0.35:0.45:5 --seeds 3
    knee-testbed sweep study.toml --workers 2
    knee-testbed sweep study.toml --scheduler tcp://head:8786

Every input is checked (names, ranges, every run's parameters and gains, the output
folder, the scheduler) before any run starts. The same command again resumes: the
default folder, ``renders/sweep-<hash of the spec>``, is the same for the same spec.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from typing import Any

from knee_testbed.commands.arguments import (
    add_executor_arguments,
    add_options,
    assignment_options,
    positive_number,
    text_assignments,
)
from knee_testbed.plant.params import FIDELITIES
from knee_testbed.runs.timeseries import FORMATS
from knee_testbed.studies.sweeps.expand import DEFAULT_MAX_RUNS
from knee_testbed.tasks import TASKS

# What a command runs is imported inside its functions (start-up time): the CLI imports
# every command's module to build its parser, and `knee-testbed --help` takes 0.44 CPU s
# with them there against 1.07 s with them at the top.


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``SPEC.toml`` and the options that override it, in two groups: what to run (the
    controllers, tasks, fidelities, seeds, fixed and swept values) and where and how (the
    folder, the local workers or Dask scheduler, resuming, ``--dry-run``, ``--max-runs``).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The sub-command's parser, filled in place.
    """
    parser.add_argument(
        "spec",
        nargs="?",
        default=None,
        metavar="SPEC.toml",
        help="a TOML file describing the sweep (options below override it)",
    )
    what = parser.add_argument_group("what to run")
    _add_what_to_run(what)
    _add_swept_values(what)
    _add_where_and_how(parser.add_argument_group("where and how"))


def _add_what_to_run(what: argparse._ArgumentGroup) -> None:
    """The sweep's runs: controllers, tasks, fidelities, seeds and fixed values."""
    what.add_argument(
        "--controller",
        "--controllers",
        dest="controllers",
        default=None,
        metavar="A,B",
        help="registry names, package.module:name of your own, or 'all' (default pid)",
    )
    what.add_argument(
        "--task",
        "--tasks",
        dest="tasks",
        default=None,
        metavar="A,B",
        help=f"of {', '.join(TASKS)} (default track_sine)",
    )
    what.add_argument(
        "--fidelity",
        dest="fidelities",
        default=None,
        metavar="A,B",
        help=f"of {', '.join(FIDELITIES)} (default full)",
    )
    what.add_argument(
        "--duration", type=float, default=None, help="simulated seconds (default: the task's)"
    )
    what.add_argument(
        "--seeds", default=None, metavar="N|A,B|A:B", help="N seeds 0..N-1, a list or a range"
    )
    add_options(
        what,
        assignment_options(
            set_help="fix a model parameter (repeatable)",
            gain_help="fix a gain for every controller that has it, or for one (repeatable)",
            gain_metavar="[CTRL.]GAIN=VALUE",
            task_help="fix a task argument",
        ),
    )


def _add_swept_values(what: argparse._ArgumentGroup) -> None:
    """The sweep's axes: grids of parameters and gains, or random samples of them."""
    what.add_argument(
        "--grid",
        action="append",
        metavar="NAME=START:STOP:COUNT",
        help="sweep a parameter (or gain.NAME, CTRL.NAME, task.NAME): start:stop:count"
        " (:log for geometric), or a list a,b,c (repeatable)",
    )
    what.add_argument(
        "--grid-gain",
        action="append",
        metavar="[CTRL.]GAIN=START:STOP:COUNT",
        help="sweep a gain (same syntax as --grid)",
    )
    what.add_argument(
        "--sample",
        type=int,
        default=None,
        metavar="N",
        help="N random points instead of the grid: ranges uniform (log-uniform with :log),"
        " lists picked from",
    )
    what.add_argument("--sample-seed", type=int, default=None, help="seed of --sample (default 0)")
    what.add_argument(
        "--controller-params",
        choices=("nominal", "plant"),
        default=None,
        help="what the controllers are designed for: the nominal parameters (default) or the"
        " swept plant's",
    )
    what.add_argument(
        "--video", action="store_true", default=None, help="record each run's video (slow)"
    )
    what.add_argument(
        "--timeseries",
        choices=FORMATS,
        default=None,
        help="each run's timeseries file: npz (default for a new sweep; float64, exact),"
        " csv (text, exact; 0.15 CPU s more a 20 s run) or parquet (needs the [analysis]"
        " extra); a resumed sweep keeps the format it started with",
    )
    what.add_argument(
        "--run-plots",
        action="store_true",
        help="write each run's plot.png (0.4 CPU s a run; the report draws its own plots)",
    )


def _add_where_and_how(where: argparse._ArgumentGroup) -> None:
    """The sweep's folder, its workers or Dask scheduler, resuming and its limits."""
    where.add_argument(
        "--out", default=None, metavar="DIR", help="sweep folder (default renders/sweep-<hash>)"
    )
    add_executor_arguments(where)
    where.add_argument(
        "--connect-timeout",
        type=float,
        default=5.0,
        metavar="S",
        help="seconds to reach the scheduler and its workers (default 5)",
    )
    where.add_argument(
        "--retry-failed", action="store_true", help="run again the runs that raised or diverged"
    )
    where.add_argument(
        "--dry-run", action="store_true", help="check the spec and list the runs; run nothing"
    )
    where.add_argument(
        "--max-runs",
        type=positive_number(int, "--max-runs"),
        default=DEFAULT_MAX_RUNS,
        metavar="N",
        help=f"refuse a sweep of more runs than this (default {DEFAULT_MAX_RUNS})",
    )
    where.add_argument("--quiet", action="store_true", help="no progress bar")


def spec_from_args(args: argparse.Namespace) -> Any:
    """The SweepSpec of the TOML file (if any) overridden by the command-line options.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments of :func:`add_arguments`.

    Returns
    -------
    SweepSpec
        The sweep, checked: the file's options, each given option replacing its value
        (``--set``, ``--gain``, ``--task-arg`` and ``--grid`` adding to the file's names;
        ``--grid-gain NAME`` is ``--grid gain.NAME``).

    Raises
    ------
    UsageError
        If a ``NAME=VALUE`` option is malformed or gives a name twice.
    InvalidInputError
        If the file is unreadable or the spec is not a valid sweep.
    """
    from knee_testbed.studies.sweeps.toml_file import spec_from_options

    options = _options_from_args(args)
    return spec_from_options(options, options["grid"], max_runs=args.max_runs)


def _options_from_args(args: argparse.Namespace) -> dict[str, Any]:
    """The TOML file's options (if any), each given option replacing or adding to them;
    ``timeseries`` among them when the file or ``--timeseries`` names it."""
    from knee_testbed.studies.sweeps.toml_file import read_toml

    options: dict[str, Any] = read_toml(args.spec) if args.spec else {"grid": {}}
    for key in (
        "controllers",
        "tasks",
        "fidelities",
        "duration",
        "seeds",
        "controller_params",
        "timeseries",
    ):
        value = getattr(args, key)
        if value is not None:
            options[key] = value
    if args.video:
        options["video"] = True
    if args.sample is not None:
        options["sample"] = args.sample
    if args.sample_seed is not None:
        options["sample_seed"] = args.sample_seed
    for key, option, attr in (
        ("params", "--set", "set"),
        ("gains", "--gain", "gain"),
        ("task_kwargs", "--task-arg", "task_arg"),
    ):
        given = text_assignments(getattr(args, attr), option)
        if given:
            options[key] = {**options.get(key, {}), **given}
    grid = dict(options.get("grid", {}))
    for name, value in text_assignments(args.grid, "--grid").items():
        grid[name] = value
    for name, value in text_assignments(args.grid_gain, "--grid-gain").items():
        grid[name if "." in name else f"gain.{name}"] = value
    options["grid"] = grid
    return options


def run(args: argparse.Namespace) -> int:
    """Plans the sweep (with ``--dry-run``: prints its first 20 runs and stops), runs it, and
    prints its summary and its results file.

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
        If a ``NAME=VALUE`` option is malformed or gives a name twice.
    KneeTestbedError
        The library's refusals, shown as one line naming the flag (exit status 2):
        ``InvalidInputError`` on a bad spec, ``UnsafeOutputError`` when the folder holds
        another sweep or files that are not a sweep, ``InvalidRunFolderError`` when its
        results.csv cannot be read.
    KeyboardInterrupt
        Re-raised after saying where the finished runs are (the same command resumes).
    """
    from knee_testbed.runs.experiment import format_path
    from knee_testbed.studies.sweeps.study import plan_sweep, run_sweep
    from knee_testbed.studies.sweeps.toml_file import spec_from_options

    options = _options_from_args(args)
    plan = plan_sweep(
        spec_from_options(options, options["grid"], max_runs=args.max_runs),
        out=args.out,
        max_runs=args.max_runs,
        timeseries=options.get("timeseries"),
    )
    folder = plan.folder
    if args.dry_run:
        resuming = " (resuming)" if plan.resuming else ""
        print(f"{len(plan.runs)} runs into {format_path(folder)}{resuming}")
        for run in plan.runs[:20]:
            print(f"  {run.run_id}  {run.describe()}")
        if len(plan.runs) > 20:
            print(f"  ... and {len(plan.runs) - 20} more")
        return 0

    def announce(plan: Any, executor: str) -> None:
        if not args.quiet:
            state = "resuming" if plan.resuming else "new"
            print(
                f"sweep {plan.spec.spec_hash}: {len(plan.runs)} runs ({state}) on {executor}"
                f" -> {format_path(folder)}",
                flush=True,
            )

    try:
        summary = run_sweep(
            plan,
            workers=args.workers,
            scheduler=args.scheduler,
            dask_local=args.dask_local,
            connect_timeout=args.connect_timeout,
            retry_failed=args.retry_failed,
            progress=not args.quiet,
            on_start=announce,
            run_plots=args.run_plots,
        )
    except KeyboardInterrupt:
        print(
            f"sweep stopped; the finished runs are in {format_path(folder / 'results.csv')};"
            " the same command resumes",
            file=sys.stderr,
        )
        raise
    if summary.repaired_lines and not args.quiet:
        print(f"  dropped {summary.repaired_lines} incomplete line(s) of results.csv")
    print(summary.line())
    print(f"wrote {format_path(folder / 'results.csv')}")
    if not args.quiet:
        print(f"report: knee-testbed sweep-report {shlex.quote(format_path(folder))}")
    return 0
