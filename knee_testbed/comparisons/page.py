"""report.html of a comparison, one file that opens offline: the metrics table, the plots
embedded as base64 data URIs, the videos referenced relatively (H.264 mp4 beside the page),
the configuration and the versions."""

from __future__ import annotations

import html
import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from knee_testbed.comparisons.columns import column
from knee_testbed.comparisons.verdict import criteria_sentence, may_be_best
from knee_testbed.reports.style import PAGE_CSS, data_uri
from knee_testbed.runs.metrics import LOWER_IS_BETTER, TIMING_KEYS


def format_metric(key: str, value: Any) -> str:
    """A metric for the HTML table, in the unit its column's header gives.

    Parameters
    ----------
    key : str
        The metric's name (angle metrics, ``ANGLE_METRICS``, are in rad).
    value : Any
        Its value: None, bool, int, float or anything else.

    Returns
    -------
    str
        HTML: a dash for None, ``yes``/``no``, an int as is, a float in its column's
        unit (``knee_testbed.comparisons.columns.column``) to 3 significant digits, else
        the escaped text.
    """
    if value is None:
        return "&ndash;"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return f"{column(key).value(value):.3g}"
    return html.escape(str(value))


def _head(keys: Sequence[str], leading: Sequence[str]) -> str:
    """Two header rows: the metrics' names, which may wrap at their underscores, above
    their units; the ``leading`` columns span both."""
    first = "".join(f'<th rowspan="2">{html.escape(name)}</th>' for name in leading)
    names = "".join(
        f"<th>{'_<wbr>'.join(html.escape(part) for part in key.split('_'))}</th>" for key in keys
    )
    units = "".join(f'<th class="unit">{html.escape(column(key).unit)}</th>' for key in keys)
    return f"<thead><tr>{first}{names}</tr><tr>{units}</tr></thead>"


TABLE_CSS = """
table { font-size: 0.85em; } th, td { padding: 0.25em 0.4em; }
th { white-space: normal; vertical-align: bottom; } th.unit { font-weight: normal; }
td.verdict { white-space: normal; text-align: left; min-width: 10em; max-width: 14em; }
"""
"""The metrics tables' additions to ``PAGE_CSS``: tighter cells, headers that wrap at their
underscores and a verdict that wraps, so that a step task's table (14 metrics) fits a
1400 px page."""

TIMING = frozenset({*TIMING_KEYS, "render_time", "video_frames"})
"""Columns about the computer, not the control: shown in a table of their own."""


def _table(
    results: Sequence[Any],
    keys: Sequence[str],
    verdicts: Mapping[str, tuple[str, str]],
    *,
    verdict_column: bool = True,
) -> str:
    def competes(result: Any) -> bool:
        label = verdicts.get(result.controller, (None, ""))[0]
        return not result.diverged and may_be_best(result.controller, result.metrics, label)

    best: dict[str, float] = {}
    for key in keys:
        values = [r.metrics.get(key) for r in results if competes(r)]
        numbers = [v for v in values if isinstance(v, (int, float)) and not isinstance(v, bool)]
        if len(numbers) > 1 and key in LOWER_IS_BETTER:
            best[key] = min(numbers, key=abs if key == "steady_state_error" else float)
    rows = []
    for result in results:
        cells = []
        for key in keys:
            value = result.metrics.get(key)
            marked = competes(result) and key in best and value == best[key]
            mark = ' class="best"' if marked else ""
            cells.append(f"<td{mark}>{format_metric(key, value)}</td>")
        label, reason = verdicts.get(result.controller, ("", ""))
        status = (
            f'<td class="verdict">{html.escape(label)} <small>({html.escape(reason)})</small></td>'
        )
        row_class = ' class="diverged"' if result.diverged else ""
        rows.append(
            f"<tr{row_class}><td>{html.escape(result.controller)}</td>"
            f"{status if verdict_column else ''}{''.join(cells)}</tr>"
        )
    leading = ["controller", "verdict"] if verdict_column else ["controller"]
    return f"<table>{_head(keys, leading)}<tbody>{''.join(rows)}</tbody></table>"


SPREAD_KEYS = ("rms_error", "max_abs_error", "oscillation_rms", "mean_abs_u", "gap_fraction")
"""The metrics shown as mean +- standard deviation across seeds."""


def seed_range(config: Mapping[str, Any]) -> str:
    """The seeds of a comparison across seeds, for a heading.

    Parameters
    ----------
    config : Mapping
        The comparison's config: ``seeds`` (a list), else ``seed``.

    Returns
    -------
    str
        ``"<first>-<last> (<n> runs each)"``.
    """
    seeds = config.get("seeds") or [config.get("seed")]
    return f"{seeds[0]}-{seeds[-1]} ({len(seeds)} runs each)"


def _spread_table(
    spread: Mapping[str, Mapping[str, Any]], verdicts: Mapping[str, tuple[str, str]]
) -> str:
    rows = []
    for name, row in spread.items():
        cells = []
        for key in SPREAD_KEYS:
            mean, std = row.get(key, (None, None))
            scale = column(key).scale
            text = "&ndash;" if mean is None else f"{mean * scale:.3g}"
            if mean is not None and std is not None and math.isfinite(std):
                text += f" &plusmn; {std * scale:.2g}"
            cells.append(f"<td>{text}</td>")
        label, reason = verdicts.get(name, ("", ""))
        diverged = f", {row['diverged']} diverged" if row["diverged"] else ""
        rows.append(
            f'<tr><td>{html.escape(name)}</td><td class="verdict">{html.escape(label)} <small>'
            f"({html.escape(reason)}{diverged})</small></td>{''.join(cells)}</tr>"
        )
    return (
        f"<table>{_head(SPREAD_KEYS, ['controller', 'verdict'])}"
        f"<tbody>{''.join(rows)}</tbody></table>"
        '<p class="meta">mean &plusmn; sample standard deviation over the seeds; the seed draws'
        " the play hinges' starting positions inside their gaps and the mesh gap's drift.</p>"
    )


def _video_tag(src: str, label: str) -> str:
    return (
        f'<video controls muted loop playsinline preload="metadata" src="{html.escape(src)}"'
        f' title="{html.escape(label)}"></video>'
    )


def metric_keys(results: Sequence[Any]) -> list[str]:
    """Metric names in the order of the first run, then any others (no status keys).

    Parameters
    ----------
    results : Sequence
        Run results (each with a ``metrics`` mapping).

    Returns
    -------
    list of str
        The names, without ``diverged``, ``diverged_at`` and ``divergence``.
    """
    skip = {"diverged", "diverged_at", "divergence"}
    keys: list[str] = []
    for result in results:
        for key in result.metrics:
            if key not in skip and key not in keys:
                keys.append(key)
    return keys


def write_report(
    folder: str | Path,
    results: Sequence[Any],
    config: Mapping[str, Any],
    *,
    title: str = "knee-testbed comparison",
    comparison_png: str | None = "comparison.png",
    comparison_video: str | None = "comparison.mp4",
    verdicts: Mapping[str, tuple[str, str]] | None = None,
    plots: Mapping[str, Path] | None = None,
    spread: Mapping[str, Mapping[str, Any]] | None = None,
    missing_plots: str | None = None,
) -> Path:
    """Write a comparison's report.html in ``folder``.

    Paths of videos are relative to the folder; images are embedded as data URIs (each
    run's plot.png, or ``plots[controller]`` when given).

    Parameters
    ----------
    folder : str or Path
        The comparison's folder (existing); report.html is written into it.
    results : Sequence
        The runs' results (``controller``, ``metrics``, ``diverged``, ``path``, ``config``).
    config : Mapping
        The comparison's config (``task``, ``duration``, ``fidelity``, ``seed``, ``seeds``,
        ``created``), also shown whole.
    title : str
        The page's title and heading.
    comparison_png : str or None
        The comparison plot's file in ``folder``, embedded if it exists.
    comparison_video : str or None
        The side-by-side video's file in ``folder``, shown if it exists.
    verdicts : Mapping, optional
        ``{controller: (label, reason)}`` for the verdict column.
    plots : Mapping, optional
        ``{controller: path}`` of plots to embed instead of each run's plot.png.
    spread : Mapping, optional
        ``{controller: {metric: (mean, std), "diverged": n}}`` across seeds, shown in a
        table of its own.
    missing_plots : str, optional
        HTML shown under the runs when a run has no plot to embed: how to get them.

    Returns
    -------
    Path
        The report.html written.
    """
    folder = Path(folder)
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{html.escape(title)}</title><style>{PAGE_CSS}{TABLE_CSS}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
        f'<p class="meta">task <b>{html.escape(str(config.get("task")))}</b>, '
        f"{config.get('duration'):g} s, fidelity <b>{html.escape(str(config.get('fidelity')))}</b>, "
        f"seed {config.get('seed')}; created {html.escape(str(config.get('created', '')))}</p>",
    ]
    if comparison_video and (folder / comparison_video).is_file():
        parts += ["<h2>Videos side by side</h2>", _video_tag(comparison_video, "comparison")]
    parts += _metric_sections(results, config, verdicts or {}, spread)
    if comparison_png and (folder / comparison_png).is_file():
        parts += [
            "<h2>Tracking errors and metrics</h2>",
            f'<img alt="comparison plot" src="{data_uri(folder / comparison_png, "image/png")}">',
        ]
    cards, plotless = _run_cards(results, folder, plots or {})
    parts += ['<h2>Runs</h2><div class="runs">', *cards, "</div>"]
    if plotless and missing_plots:
        parts.append(f'<p class="meta">{missing_plots}</p>')
    parts += [
        "<h2>Configuration</h2>",
        f"<details open><summary>config.json</summary><pre>{html.escape(json.dumps(config, indent=2))}</pre></details>",
        "</body></html>",
    ]
    path = folder / "report.html"
    path.write_text("\n".join(parts), encoding="utf-8")
    return path


def _metric_sections(
    results: Sequence[Any],
    config: Mapping[str, Any],
    verdicts: Mapping[str, tuple[str, str]],
    spread: Mapping[str, Mapping[str, Any]] | None,
) -> list[str]:
    """The spread across seeds, the metrics with their units and verdicts, the timing."""
    parts: list[str] = []
    keys = metric_keys(results)
    control = [k for k in keys if k not in TIMING]
    timing = [k for k in keys if k in TIMING]
    if spread:
        parts += [
            f"<h2>Across seeds {html.escape(seed_range(config))}</h2>",
            _spread_table(spread, verdicts),
        ]
    title = (
        "Metrics"
        if not spread
        else f"Metrics of seed {config.get('seed')} (plots and videos below)"
    )
    parts += [f"<h2>{title}</h2>", _table(results, control, verdicts)]
    parts.append(
        '<p class="meta">Angles in degrees, angular speeds in deg/s, shares in %, times in'
        " seconds, command in volts, as in summary.csv and the charts below (metrics.json"
        " keeps SI units and radians). In bold, the best value of each column among the laws"
        " that control the knee (verdict works or poor tracking: not the zero command, nor a"
        f" law that diverges, oscillates or does no better than 0 V). {html.escape(criteria_sentence())}</p>"
    )
    if timing:
        parts += ["<h2>Timing</h2>", _table(results, timing, {}, verdict_column=False)]
        parts.append(
            '<p class="meta">wall_time is the simulation\'s own time (controller and physics),'
            " realtime_factor = sim_time / wall_time; render_time is the video's.</p>"
        )
    return parts


def _run_cards(
    results: Sequence[Any], folder: Path, plots: Mapping[str, Path]
) -> tuple[list[str], int]:
    """Each run's card (its video, its plot embedded, its folder, rerun command and gains),
    and how many runs had no plot to embed."""
    parts: list[str] = []
    plotless = 0
    for result in results:
        run_dir = Path(result.path) if result.path is not None else None
        rel = Path(os.path.relpath(run_dir, folder)) if run_dir is not None else None
        parts.append(f'<div class="run"><h3>{html.escape(result.controller)}</h3>')
        if rel is not None and (run_dir / "video.mp4").is_file():
            parts.append(_video_tag((rel / "video.mp4").as_posix(), result.controller))
        plot = plots.get(result.controller) or (run_dir / "plot.png" if run_dir else None)
        if plot is not None and plot.is_file():
            uri = data_uri(plot, "image/png")
            parts.append(f'<img alt="{html.escape(result.controller)} plot" src="{uri}">')
        else:
            plotless += 1
        if rel is not None:
            parts.append(
                f'<p class="meta">folder <code>{html.escape(rel.as_posix())}</code>; rerun: '
                f"<code>{html.escape(result.config.get('command') or result.config.get('rerun', ''))}</code></p>"
            )
        gains = json.dumps(result.config.get("gains", {}), indent=1)
        parts.append(
            f"<details><summary>gains</summary><pre>{html.escape(gains)}</pre></details></div>"
        )
    return parts, plotless
