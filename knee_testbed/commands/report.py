"""``knee-testbed report DIR...``: plots and a report page redrawn from existing run,
compare and sweep folders, without simulating (after a change of style, or to put side by
side runs made on different days).

Writes ``--out`` (default ``renders/report-<time>``): ``report.html`` (the runs' verdicts,
metrics and redrawn plots, their videos linked where they are), ``summary.csv``,
``comparison.png``, ``plots/<run>.png``, and for each sweep folder its heat maps and
robustness table under ``sweeps/<name>/``. The folders read are never written.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("folders", nargs="+", metavar="DIR", help="run, compare or sweep folders")
    parser.add_argument("--out", default=None, metavar="DIR", help="the report folder")
    parser.add_argument(
        "--metric",
        action="append",
        default=None,
        help="sweeps: the metric of the heat maps (repeatable; default rms_error)",
    )


def kind_of(folder: Path) -> str:
    """``run``, ``compare`` or ``sweep``; ValueError for anything else."""
    from knee_testbed.sweep.results import SPEC_FILE

    if (folder / SPEC_FILE).is_file():
        return "sweep"
    try:
        config = json.loads((folder / "config.json").read_text())
    except (OSError, ValueError):
        raise ValueError(f"{folder}: not a run, compare or sweep folder of the testbed") from None
    kind = config.get("kind", "run") if isinstance(config, dict) else None
    if kind not in ("run", "compare"):
        raise ValueError(
            f"{folder}: a {kind!r} folder; report reads run, compare and sweep folders"
        )
    return kind


def collect(folders: Sequence[Path]) -> tuple[list[tuple[str, list[Any]]], list[Path]]:
    """([(source name, its runs as Results)], sweep folders), every folder checked first."""
    from knee_testbed.experiment import load_result

    groups: list[tuple[str, list[Any]]] = []
    sweeps: list[Path] = []
    for folder in folders:
        if not folder.is_dir():
            raise ValueError(f"{folder}: no such folder")
        kind = kind_of(folder)
        if kind == "sweep":
            sweeps.append(folder)
        elif kind == "compare":
            runs = sorted(p for p in (folder / "runs").iterdir() if p.is_dir())
            groups.append((folder.name, [load_result(run) for run in runs]))
        else:
            groups.append((folder.name, [load_result(folder)]))
    return groups, sweeps


def labelled(groups: list[tuple[str, list[Any]]]) -> list[Any]:
    """Every run once, its controller renamed ``name [source]`` where names repeat."""
    counts: dict[str, int] = {}
    for _, results in groups:
        for result in results:
            counts[result.controller] = counts.get(result.controller, 0) + 1
    out = []
    for source, results in groups:
        for result in results:
            if counts[result.controller] > 1:
                config = {**result.config, "controller": f"{result.controller} [{source}]"}
                result = dataclasses.replace(result, config=config)
            out.append(result)
    return out


def run(args: argparse.Namespace) -> int:
    from knee_testbed.commands.compare import write_summary
    from knee_testbed.experiment import format_path
    from knee_testbed.output import provenance, staged_folder, write_json
    from knee_testbed.reports.compare_page import write_report
    from knee_testbed.reports.run_plots import plot_comparison, plot_run
    from knee_testbed.reports.sweep_page import write_sweep_report
    from knee_testbed.run_inputs import default_out
    from knee_testbed.verdict import verdicts

    folders = [Path(folder) for folder in args.folders]
    groups, sweeps = collect(folders)
    out = args.out if args.out is not None else default_out("report")
    with staged_folder(out) as staging:
        # Each source is judged against its own zero-command run (if it has one).
        in_order = [verdicts(group)[r.controller] for _, group in groups for r in group]
        results = labelled(groups)
        judged = {r.controller: v for r, v in zip(results, in_order, strict=True)}
        plots: dict[str, Path] = {}
        if results:
            (staging / "plots").mkdir()
            for index, result in enumerate(results):
                path = staging / "plots" / f"{index:02d}-{Path(result.path).name}.png"
                plot_run(result, path)
                plots[result.controller] = path
            write_summary(staging / "summary.csv", results, judged)
            plot_comparison(results, staging / "comparison.png")
        for folder in sweeps:
            write_sweep_report(
                folder,
                metrics=tuple(args.metric or ("rms_error",)),
                out=staging / "sweeps" / folder.name,
            )
        config = {
            **provenance("report"),
            "sources": [str(folder.resolve()) for folder in folders],
            "runs": [result.controller for result in results],
            "task": ", ".join(sorted({r.config.get("task", "?") for r in results})) or "-",
            "duration": max((float(r.config.get("duration", 0)) for r in results), default=0.0),
            "fidelity": ", ".join(sorted({r.config.get("fidelity", "?") for r in results})) or "-",
            "seed": ", ".join(sorted({str(r.config.get("seed")) for r in results})) or "-",
        }
        write_json(staging / "config.json", config)
        if results:
            write_report(
                staging,
                results,
                config,
                title=f"knee-testbed report of {len(folders)} folder(s)",
                comparison_video=None,
                verdicts=judged,
                plots=plots,
            )
    target = Path(out).absolute()
    print(f"wrote {format_path(target)}")
    for folder in sweeps:
        print(f"sweep report: {format_path(target / 'sweeps' / folder.name / 'report.html')}")
    if results:
        print(f"report: {format_path(target / 'report.html')}")
    return 0
