"""The sensitivity study end to end: the sweep (resumable), the verdicts, the files."""

from __future__ import annotations

import sys
from pathlib import Path

from knee_testbed.output import provenance, staged_folder, write_json
from knee_testbed.thesis.ch4.sensitivity import (
    fractions,
    judge,
    sensitivity_spec,
)
from knee_testbed.thesis.ch4.sensitivity_plan import PLAUSIBLE_RANGES, SAMPLE_SEED
from knee_testbed.thesis.ch4.sensitivity_report import figure, markdown

KIND = "thesis_ch4_sensitivity"

RESULTS_FOLDER = "sensitivity"
"""The study's files go into this folder inside the sweep folder."""


def study(
    out: str | Path, *, points: int, seeds: int, duration: float, workers: int, quiet: bool = False
) -> Path:
    """Runs (or resumes) the sensitivity sweep into ``out`` and writes ``out/sensitivity/``.

    Parameters
    ----------
    out : str or Path
        The sweep folder: new, or this study's earlier folder (the finished runs are kept).
    points, seeds : int
        Plants sampled, and seeds per plant.
    duration : float
        Seconds of ``track_sine`` per run.
    workers : int
        Simulation processes.
    quiet : bool
        No progress lines.

    Returns
    -------
    Path
        The folder of the study's files.

    Raises
    ------
    ValueError
        If ``out`` holds another sweep or files the testbed did not write.
    """
    from knee_testbed.executors import InlineExecutor, make_executor
    from knee_testbed.sweep.runner import prepare, run_sweep

    spec = sensitivity_spec(points, seeds, duration)
    prepared = prepare(spec, out)
    folder = prepared[0]
    # One worker runs here, as the chapter's runs do (no process to spawn).
    with InlineExecutor() if workers <= 1 else make_executor(workers=workers) as executor:
        if not quiet:
            print(f"thesis sensitivity: {len(prepared[1])} runs -> {folder}", file=sys.stderr)
        summary = run_sweep(spec, folder, executor, progress=not quiet, prepared=prepared)
    if not quiet:
        print(f"thesis sensitivity: {summary.line()}", file=sys.stderr)
    judged = judge(folder)
    config = {
        **provenance(KIND),
        "duration": duration,
        "points": points,
        "seeds": seeds,
        "sample_seed": SAMPLE_SEED,
        "ranges": [vars(r) for r in PLAUSIBLE_RANGES],
    }
    with staged_folder(folder / RESULTS_FOLDER) as tmp:
        write_json(tmp / "sensitivity.json", {"cells": judged, "fractions": fractions(judged)})
        (tmp / "sensitivity.md").write_text(markdown(judged, config))
        figure(judged, tmp / "sensitivity.png")
        write_json(tmp / "config.json", config)
    return folder / RESULTS_FOLDER
