"""A comparison's files beside its run folders: ``summary.csv`` (and ``summary_seeds.csv``
with several seeds), ``comparison.png``, the grid video ``comparison.mp4``, ``config.json``
and ``report.html``.

``write_summary`` also serves ``knee-testbed report``, which judges runs read back from
their folders."""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from knee_testbed.comparisons.columns import LEADING, STATUS_KEYS, Column, chart_bars, column
from knee_testbed.comparisons.page import metric_keys, write_report
from knee_testbed.reports.run_plots import plot_comparison
from knee_testbed.runs.folders import write_json
from knee_testbed.runs.progress import progress_bar
from knee_testbed.video.grid import compose_grid

NO_RUN_PLOTS = (
    "The runs have no plot.png: a comparison draws them only when asked, with"
    " <code>knee-testbed compare ... --run-plots</code> (<code>compare(...,"
    " run_plots=True)</code>), 0.3 CPU s a 20 s run; <code>knee-testbed report DIR</code>"
    " draws them afterwards from this folder (DIR), without simulating."
)
"""What the report says under the runs when they have no plots to embed (HTML)."""

Verdicts = Mapping[str, tuple[str, str]]
"""Controller -> (verdict, the numbers behind it), as ``knee_testbed.comparisons.verdict.verdicts`` gives."""


def summary_columns(results: Sequence[Any]) -> list[Column]:
    """The metric columns of summary rows: the status keys, then every metric of the runs.

    Parameters
    ----------
    results : sequence of Result
        The runs, one per controller.

    Returns
    -------
    list of Column
        ``diverged``, ``diverged_at_s``, then each metric in the first run's order
        (``rms_error_deg``, ``mean_abs_u_V``, ...), each with its unit.
    """

    return [column(key) for key in (*STATUS_KEYS, *metric_keys(results))]


def summary_rows(results: Sequence[Any], verdicts: Verdicts) -> list[dict[str, Any]]:
    """One row per run: its controller, verdict and every metric, in the units a person
    reads, each column named with its unit (``knee_testbed.comparisons.columns``).

    Parameters
    ----------
    results : sequence of Result
        The runs, one per controller.
    verdicts : mapping
        Controller -> (verdict, reason).

    Returns
    -------
    list of dict
        The rows of ``summary.csv``, its columns in order: ``controller``, ``verdict``,
        ``verdict_reason``, then ``summary_columns`` (None where undefined).
    """
    shown = summary_columns(results)
    rows = []
    for result in results:
        label, reason = verdicts[result.controller]
        row: dict[str, Any] = dict(zip(LEADING, (result.controller, label, reason), strict=True))
        row.update({c.name: c.value(result.metrics.get(c.key)) for c in shown})
        rows.append(row)
    return rows


def _cell(value: Any) -> Any:
    """A CSV cell: empty for None, a float's shortest exact text (``repr``)."""
    if value is None:
        return ""
    return repr(value) if isinstance(value, float) else value


def write_summary(path: Path, results: Sequence[Any], verdicts: Verdicts) -> None:
    """summary.csv: one row per controller, its verdict, every metric (empty where
    undefined), each column named with its unit (``summary_rows``).

    Parameters
    ----------
    path : Path
        The file to write.
    results : sequence of Result
        The runs, one per controller.
    verdicts : mapping
        Controller -> (verdict, reason).
    """
    rows = summary_rows(results, verdicts)
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(list(rows[0]) if rows else list(LEADING))
        for row in rows:
            writer.writerow([_cell(v) for v in row.values()])


def write_spread(path: Path, across: Mapping[str, Mapping[str, Any]], verdicts: Verdicts) -> None:
    """summary_seeds.csv: per controller, runs, diverged, verdict, each metric's mean and std.

    Parameters
    ----------
    path : Path
        The file to write.
    across : mapping
        Controller -> {"runs", "diverged", metric: (mean, std)}
        (``knee_testbed.comparisons.spread.spread``); a metric's columns are
        ``<column>_mean`` and ``<column>_std`` in the unit its column names
        (``rms_error_deg_mean``), empty where undefined.
    verdicts : mapping
        Controller -> (verdict, reason).
    """
    keys: list[str] = []
    for row in across.values():
        keys += [k for k, v in row.items() if isinstance(v, tuple) and k not in keys]
    shown = [column(key) for key in keys]
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(
            ["controller", "runs", "diverged", "verdict", "verdict_reason"]
            + [f"{c.name}_{part}" for c in shown for part in ("mean", "std")]
        )
        for name, row in across.items():
            cells = []
            for c in shown:
                mean, std = row.get(c.key, (None, None))
                cells += [_cell(c.value(v)) for v in (mean, std)]
            writer.writerow([name, row["runs"], row["diverged"], *verdicts[name], *cells])


def grid_label(result: Any) -> str:
    """A run's panel label in the grid video: its RMS error, or when it diverged.

    Parameters
    ----------
    result : Result
        The run.

    Returns
    -------
    str
        ``"pid: RMS error 0.45 deg"``, ``"<controller>: diverged at <t> s"``, or the
        controller's name alone when the run has no RMS error.
    """
    if result.diverged:
        return f"{result.controller}: diverged at {result.metrics['diverged_at']:.2f} s"
    rms = result.metrics.get("rms_error")
    if rms is None:
        return result.controller
    return f"{result.controller}: RMS error {math.degrees(rms):.2f} deg"


def write_comparison_files(
    folder: Path,
    results: Sequence[Any],
    verdicts: Verdicts,
    config: Mapping[str, Any],
    *,
    spread: Mapping[str, Mapping[str, Any]] | None = None,
    video: bool = False,
    progress: bool = False,
) -> None:
    """Every file of a comparison folder besides its runs, into ``folder`` (its staging).

    Parameters
    ----------
    folder : Path
        The comparison folder being written; the runs are already under it.
    results : sequence of Result
        One run per controller (the first seed's), with their paths.
    verdicts : mapping
        Controller -> (verdict, reason).
    config : mapping
        The comparison's config.json.
    spread : mapping, optional
        With several seeds, ``knee_testbed.comparisons.spread.spread`` of every run.
    video : bool
        Whether the runs made videos, to be composed into ``comparison.mp4``.
    progress : bool
        Whether the grid's composition shows a progress bar.
    """

    if spread is not None:
        write_spread(folder / "summary_seeds.csv", spread, verdicts)
    write_summary(folder / "summary.csv", results, verdicts)
    plot_comparison(results, folder / "comparison.png", chart_bars())
    if video:
        frames = max(int(r.metrics.get("video_frames") or 0) for r in results)
        bar = progress_bar(frames, "comparison video", "frames", enabled=progress, leave=False)
        try:
            compose_grid(
                [result.path / "video.mp4" for result in results],
                [grid_label(result) for result in results],
                folder / "comparison.mp4",
                on_frame=bar.update,
            )
        finally:
            bar.close()
    write_json(folder / "config.json", config)
    write_report(
        folder,
        results,
        config,
        title=f"knee-testbed: {', '.join(config['controllers'])} on {config['task']}",
        comparison_video="comparison.mp4" if video else None,
        verdicts=verdicts,
        spread=spread,
        missing_plots=NO_RUN_PLOTS,
    )
