"""``knee-testbed compare``: several controllers on one task, side by side, with a report.

Writes one folder (complete or absent): ``runs/<controller>/`` (a run folder each),
``summary.csv``, ``comparison.png``, ``comparison.mp4`` (a grid, one labelled panel per
controller, frame-synchronous), ``report.html`` (self-contained; the videos sit next to
it) and ``config.json``. Runs go to a pool of ``--jobs`` processes (spawned, one GL
context each).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import math
import os
import shlex
import threading
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from knee_testbed.commands.arguments import (
    add_common_arguments,
    parse_assignments,
    positive_number,
    video_settings,
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--controllers",
        default="all",
        metavar="A,B,C",
        help="comma-separated registry names, or 'all' (default: every registered controller)",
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


def resolve_controllers(text: str | None) -> list[str]:
    """Registry names from ``a,b,c`` or ``all``, with the zero baseline added last when it
    is not named; ValueError on unknown, repeated or empty names."""
    from knee_testbed.verdict import BASELINE

    names = _named_controllers(text)
    return names if BASELINE in names else [*names, BASELINE]


def _named_controllers(text: str | None) -> list[str]:
    import controllers

    if text is None or text.strip() == "all":
        return list(controllers.REGISTRY)
    names: list[str] = []
    for name in (part.strip() for part in text.split(",")):
        if not name:
            raise ValueError(f"--controllers: an empty name in {text!r}")
        if name == "all":
            names += [n for n in controllers.REGISTRY if n not in names]
            continue
        if name not in controllers.REGISTRY:
            raise ValueError(
                f"--controllers: unknown controller {name!r}; choose from {', '.join(controllers.REGISTRY)}"
            )
        if name in names:
            raise ValueError(f"--controllers: {name!r} is given twice")
        names.append(name)
    return names


def split_gains(gains: Mapping[str, float], names: Sequence[str]) -> dict[str, dict[str, float]]:
    """``controller.gain`` applies to one controller, a bare ``gain`` to every one that has it."""
    import controllers

    per: dict[str, dict[str, float]] = {name: {} for name in names}
    for key, value in gains.items():
        owner, dot, gain = key.rpartition(".")
        if dot:
            if owner not in per:
                raise ValueError(f"--gain {key}: {owner!r} is not among the compared controllers")
            per[owner][gain] = value
            continue
        takers = [name for name in names if key in controllers.REGISTRY[name].GAINS]
        if not takers:
            raise ValueError(
                f"--gain {key}: no compared controller has a gain {key!r} (use controller.gain=value)"
            )
        for name in takers:
            per[name][key] = value
    return per


def _run_one(kwargs: dict[str, Any]) -> Any:
    """One run of the comparison (in a pool worker: its own process, its own GL context),
    reporting its simulated time every simulated second."""
    from knee_testbed.executors import report_progress
    from knee_testbed.experiment import run_experiment

    label = f"{kwargs['controller']}/{kwargs['seed']}"
    return run_experiment(**kwargs, on_progress=lambda t: report_progress((label, t)))


def default_jobs(n_runs: int) -> int:
    return max(1, min(2, os.cpu_count() or 1, n_runs))


def run_all(jobs: list[dict[str, Any]], n_jobs: int, progress: bool) -> list[Any]:
    """Runs the experiments (on the testbed's process pool when n_jobs > 1), in input order."""
    from tqdm import tqdm

    from knee_testbed.executors import map_ordered

    total = round(sum(job["duration"] for job in jobs), 3)
    reached: dict[str, float] = {}
    finished: list[str] = []
    lock = threading.Lock()
    with tqdm(
        total=total, desc="runs (simulated s, video included)", unit="s", disable=not progress
    ) as bar:

        def advance(message: tuple[str, float]) -> None:
            label, t = message
            with lock:  # the pool's messages come on a thread of their own
                if t <= reached.get(label, 0.0):
                    return
                bar.update(round(t - reached.get(label, 0.0), 3))
                reached[label] = t
                bar.set_postfix_str(f"{len(finished)}/{len(jobs)} runs done, {label} at {t:.0f} s")

        def done(index: int, _: Any) -> None:
            job = jobs[index]
            label = f"{job['controller']}/{job['seed']}"
            finished.append(label)
            advance((label, float(job["duration"])))

        return map_ordered(
            _run_one, jobs, n_jobs, done=done, progress=advance if progress else None
        )


def write_summary(
    path: Path, results: Sequence[Any], verdicts: Mapping[str, tuple[str, str]]
) -> None:
    """summary.csv: one row per controller, its verdict, every metric (empty where undefined)."""
    from knee_testbed.reports.compare_page import metric_keys

    keys = ["diverged", "diverged_at", *metric_keys(results)]
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["controller", "verdict", "verdict_reason", *keys])
        for result in results:
            row = [result.controller, *verdicts[result.controller]]
            for key in keys:
                value = result.metrics.get(key)
                row.append(
                    "" if value is None else (repr(value) if isinstance(value, float) else value)
                )
            writer.writerow(row)


TERMINAL_COLUMNS = (
    ("rms_error", "RMS err (deg)", math.degrees(1.0)),
    ("max_abs_error", "max err (deg)", math.degrees(1.0)),
    ("oscillation_rms", "osc (deg)", math.degrees(1.0)),
    ("mean_abs_u", "mean |u| (V)", 1.0),
    ("gap_fraction", "in gap (%)", 100.0),
)
"""(metric, header, scale) of the table ``compare`` prints: angles in degrees."""


def write_spread(
    path: Path, across: Mapping[str, Mapping[str, Any]], verdicts: Mapping[str, tuple[str, str]]
) -> None:
    """summary_seeds.csv: per controller, runs, diverged, verdict, each metric's mean and std."""
    keys = []
    for row in across.values():
        keys += [k for k, v in row.items() if isinstance(v, tuple) and k not in keys]
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(
            ["controller", "runs", "diverged", "verdict", "verdict_reason"]
            + [f"{k}_{part}" for k in keys for part in ("mean", "std")]
        )
        for name, row in across.items():
            cells = []
            for key in keys:
                mean, std = row.get(key, (None, None))
                cells += ["" if v is None else repr(v) for v in (mean, std)]
            writer.writerow([name, row["runs"], row["diverged"], *verdicts[name], *cells])


def print_table(
    results: Sequence[Any],
    verdicts: Mapping[str, tuple[str, str]],
    across: Mapping[str, Mapping[str, Any]] | None = None,
) -> None:
    """The comparison as a person reads it: degrees, units in the headers, the verdicts;
    with several seeds, each metric's mean (and the RMS error's standard deviation)."""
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


def _label(result: Any) -> str:
    if result.diverged:
        return f"{result.controller}: diverged at {result.metrics['diverged_at']:.2f} s"
    rms = result.metrics.get("rms_error")
    return (
        f"{result.controller}: RMS error {math.degrees(rms):.2f} deg"
        if rms is not None
        else result.controller
    )


def compare_command(args: argparse.Namespace, names: Sequence[str]) -> str:
    words = ["knee-testbed", "compare", "--controllers", ",".join(names), "--task", args.task]
    if args.duration is not None:
        words += ["--duration", repr(args.duration)]
    words += ["--fidelity", args.fidelity, "--seed", str(args.seed)]
    for item in args.set or ():
        words += ["--set", item]
    for item in args.gain or ():
        words += ["--gain", item]
    for item in args.task_arg or ():
        words += ["--task-arg", item]
    if args.timeseries != "csv":
        words += ["--timeseries", args.timeseries]
    if args.seeds != 1:
        words += ["--seeds", str(args.seeds)]
    if args.no_video:
        words.append("--no-video")
    return shlex.join(words)


def run(args: argparse.Namespace) -> int:
    import controllers
    from knee_testbed.experiment import format_path
    from knee_testbed.output import check_out, provenance, staged_folder, write_json
    from knee_testbed.params import validate_fidelity
    from knee_testbed.reports.compare_page import write_report
    from knee_testbed.reports.run_plots import plot_comparison
    from knee_testbed.run_inputs import (
        default_out,
        resolve_duration,
        resolve_params,
        resolve_task_kwargs,
        validate_seed,
    )
    from knee_testbed.spread import spread
    from knee_testbed.tasks import validate_task
    from knee_testbed.verdict import verdicts
    from knee_testbed.video.grid import compose_grid, panel_settings

    # Every input is checked here, before any process is spawned or any file written.
    names = resolve_controllers(args.controllers)
    validate_task(args.task)
    task_kwargs = resolve_task_kwargs(args.task, parse_assignments(args.task_arg, "--task-arg"))
    validate_fidelity(args.fidelity)
    params = resolve_params(parse_assignments(args.set, "--set"))
    duration = resolve_duration(args.task, args.duration, params.control_period)
    seed = validate_seed(args.seed)
    seeds = [validate_seed(seed + k, "--seeds") for k in range(args.seeds)]
    gains = split_gains(parse_assignments(args.gain, "--gain"), names)
    for name in names:
        controllers.make(name, params, **gains[name])
    video = video_settings(args)
    if video:  # labels and gauge sized for the grid panel each run's video becomes
        video = panel_settings(video, len(names))
    n_jobs = args.jobs if args.jobs is not None else default_jobs(len(names))
    if n_jobs < 1:
        raise ValueError(f"--jobs: must be at least 1, got {n_jobs}")
    out = args.out if args.out is not None else default_out("compare", args.task)
    target = check_out(out)
    progress = not args.quiet
    start = time.perf_counter()

    with staged_folder(target) as staging:
        runs_dir = staging / "runs"
        runs_dir.mkdir()
        if len(seeds) > 1:  # each controller's folder of seeds, before the runs race to make it
            for name in names:
                (runs_dir / name).mkdir()
        jobs = [
            dict(
                controller=name,
                task=args.task,
                duration=duration,
                fidelity=args.fidelity,
                params=params,
                seed=run_seed,
                gains=gains[name],
                out=runs_dir / name if len(seeds) == 1 else runs_dir / name / f"seed{run_seed}",
                video=video if run_seed == seed else False,
                timeseries=args.timeseries,
                task_kwargs=task_kwargs,
            )
            for name in names
            for run_seed in seeds
        ]
        every_run = run_all(jobs, min(n_jobs, len(jobs)), progress)
        results = [r for r in every_run if r.config["seed"] == seed]  # plots and videos
        judged = verdicts(results)
        across = None
        if len(seeds) > 1:
            across = spread(every_run)
            judged = verdicts(results, across)
            write_spread(staging / "summary_seeds.csv", across, judged)
        write_summary(staging / "summary.csv", results, judged)
        plot_comparison(results, staging / "comparison.png")
        if video:
            compose_grid(
                [result.path / "video.mp4" for result in results],
                [_label(result) for result in results],
                staging / "comparison.mp4",
                progress=progress,
                n_frames=max(int(r.metrics.get("video_frames") or 0) for r in results),
            )
        config = {
            **provenance("compare"),
            "controllers": names,
            "task": args.task,
            "duration": duration,
            "fidelity": args.fidelity,
            "seed": seed,
            "seeds": seeds,
            "params": dataclasses.asdict(params),
            "gain_overrides": {name: g for name, g in gains.items() if g},
            "video": video.to_dict() if video else None,
            "runs": {r.controller: r.path.relative_to(staging).as_posix() for r in results},
            "command": compare_command(args, names),
        }
        write_json(staging / "config.json", config)
        write_report(
            staging,
            results,
            config,
            title=f"knee-testbed: {', '.join(names)} on {args.task}",
            comparison_video="comparison.mp4" if video else None,
            verdicts=judged,
            spread=across,
        )
    for result in results:
        result.path = target / config["runs"][result.controller]
    if not args.quiet:
        print(
            f"{len(results)} runs of {duration:g} s on {args.task} in {time.perf_counter() - start:.1f} s"
        )
        print_table(results, judged, across)
        print(f"wrote {format_path(target)}")
    print(f"report: {format_path(target / 'report.html')}")
    return 0
