"""A sweep's analysis: plots of a metric over the swept axes, per controller, and the
robustness table (mean, worst case, failure rate per controller).

``write_sweep_report(folder)`` reads ``sweep.json`` and ``results.csv`` (a sweep still
running or stopped midway is fine: the missing runs are counted) and writes, in
``<folder>/report/`` (complete or absent):

- ``robustness.csv`` and ``robustness.md``: per controller (and task and fidelity when
  they vary) and metric: runs, ok, diverged, error, failure rate, mean, standard
  deviation, median, best and worst case over the completed runs, and where the worst
  case is (its axis values and run folder);
- ``lines_<metric>.png``: the metric against each swept axis (mean over the other axes
  and the seeds, a band from best to worst), one line per controller; a random sample
  gives scatter plots instead;
- ``heatmap_<metric>.png``: for a grid over two or more axes, the mean over the rest
  on a pair of axes, one panel per controller, a shared colour scale, cells with
  failed runs marked;
- ``report.html``: all of it in one page that opens offline, like the compare report.

Angle metrics (rad) are shown in degrees.
"""

from __future__ import annotations

import csv
import datetime
import html
import io
import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from knee_testbed.sweep.results import RESULTS_FILE, SPEC_FILE, WALL_COLUMNS, read_results

REPORT_DIR = "report"

_ANGLE_FALLBACK = frozenset(
    {"rms_error", "max_abs_error", "steady_state_error", "limit_cycle_amplitude"}
)
_LOWER_FALLBACK = frozenset(
    {"rms_error", "max_abs_error", "mean_abs_u", "saturation_fraction", "max_impact_speed",
     "overshoot_pct", "rise_time", "settling_time", "limit_cycle_amplitude", "gap_crossings"}
)  # fmt: skip

_NOT_METRICS = frozenset(
    {"run_id", "index", "status", "error", "controller", "task", "fidelity", "duration", "seed"}
    | {"run_dir", "diverged_at", "sim_time", *WALL_COLUMNS}
)


def _report_module() -> Any:
    try:
        from knee_testbed import report
    except ImportError:  # pragma: no cover - shipped together
        return None
    return report


def angle_metrics() -> frozenset[str]:
    return getattr(_report_module(), "ANGLE_METRICS", _ANGLE_FALLBACK)


def lower_is_better() -> frozenset[str]:
    return getattr(_report_module(), "LOWER_IS_BETTER", _LOWER_FALLBACK)


def _scale(metric: str) -> tuple[float, str]:
    """(factor, unit) for display: radians as degrees."""
    if metric in angle_metrics():
        return math.degrees(1.0), "deg"
    units = {"mean_abs_u": "V", "max_impact_speed": "rad/s", "rise_time": "s"}
    units.update(settling_time="s", overshoot_pct="%")
    return 1.0, units.get(metric, "")


def _number(text: str) -> float | None:
    if text in ("", None):
        return None
    try:
        value = float(text)
    except ValueError:
        return None
    return value if math.isfinite(value) else None


class SweepData:
    """A sweep folder read back: its spec, its rows, the swept axes and the groups."""

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        spec_path = self.folder / SPEC_FILE
        if not spec_path.is_file():
            raise ValueError(f"{folder}: no {SPEC_FILE}; not a sweep folder")
        try:
            self.meta = json.loads(spec_path.read_text())
        except (OSError, ValueError) as error:
            raise ValueError(f"{spec_path}: unreadable ({error})") from None
        if not (self.folder / RESULTS_FILE).is_file():
            raise ValueError(f"{folder}: no {RESULTS_FILE} yet")
        self.spec: dict[str, Any] = self.meta["spec"]
        self.columns, self.rows = read_results(self.folder)
        self.rows.sort(key=lambda row: int(row["index"]))
        self.n_runs = int(self.meta.get("n_runs", len(self.rows)))
        self.sampled = self.spec.get("sample") is not None
        # Axis columns, in the spec's order; only those that take several values here.
        axis_columns: list[str] = []
        for item in self.spec.get("axes", []):
            name = item["name"]
            head, dot, tail = name.partition(".")
            column = name if not dot else ("task." + tail if head == "task" else "gain." + tail)
            if column in self.columns and column not in axis_columns:
                axis_columns.append(column)
        self.axes = [c for c in axis_columns if len(self.values(c)) > 1]
        self.seeds = sorted({int(row["seed"]) for row in self.rows})
        self.group_keys = [
            key for key in ("task", "fidelity") if len({row[key] for row in self.rows}) > 1
        ]

    def values(self, column: str) -> list[float]:
        return sorted({v for row in self.rows if (v := _number(row.get(column, ""))) is not None})

    def group_of(self, row: Mapping[str, str]) -> str:
        return " / ".join([row["controller"], *(row[key] for key in self.group_keys)])

    def groups(self) -> list[str]:
        order: list[str] = []
        for row in self.rows:
            label = self.group_of(row)
            if label not in order:
                order.append(label)
        return order

    def metrics(self) -> list[str]:
        """Numeric metric columns present in results.csv."""
        return [c for c in self.columns if c not in _NOT_METRICS and c in _known_metrics()]


def _known_metrics() -> frozenset[str]:
    from knee_testbed.metrics import STEP_KEYS, TRACKING_KEYS

    return frozenset((*TRACKING_KEYS, *STEP_KEYS))


# ---------------------------------------------------------------------------
# The robustness table.


def _where(data: SweepData, row: Mapping[str, str]) -> str:
    parts = [f"{axis}={row[axis]}" for axis in data.axes if row.get(axis, "") != ""]
    if len(data.seeds) > 1:
        parts.append(f"seed={row['seed']}")
    return ", ".join(parts)


def robustness(data: SweepData, metrics: Sequence[str]) -> list[dict[str, Any]]:
    """One entry per group and metric: counts, failure rate and the metric's statistics
    over the completed runs (display units), and where the worst case is."""
    table: list[dict[str, Any]] = []
    lower = lower_is_better()
    groups = data.groups()
    for metric in metrics:
        factor, unit = _scale(metric)
        for group in groups:
            rows = [row for row in data.rows if data.group_of(row) == group]
            counts = {
                s: sum(row["status"] == s for row in rows) for s in ("ok", "diverged", "error")
            }
            done = [(row, _number(row.get(metric, ""))) for row in rows if row["status"] == "ok"]
            done = [(row, value) for row, value in done if value is not None]
            entry: dict[str, Any] = {
                "group": group,
                "metric": metric,
                "unit": unit,
                "runs": len(rows),
                **counts,
                "failure_rate": (counts["diverged"] + counts["error"]) / len(rows)
                if rows
                else None,
            }
            if done:
                values = np.array([value for _, value in done]) * factor
                key = np.abs(values) if metric == "steady_state_error" else values
                worst_index = int(np.argmax(key) if metric in lower else np.argmin(key))
                best_index = int(np.argmin(key) if metric in lower else np.argmax(key))
                worst_row = done[worst_index][0]
                entry.update(
                    mean=float(values.mean()),
                    std=float(values.std(ddof=1)) if values.size > 1 else 0.0,
                    median=float(np.median(values)),
                    best=float(values[best_index]),
                    worst=float(values[worst_index]),
                    worst_at=_where(data, worst_row),
                    worst_run=worst_row.get("run_dir", ""),
                )
            else:
                entry.update(mean=None, std=None, median=None, best=None, worst=None)
                entry.update(worst_at="", worst_run="")
            table.append(entry)
    return table


TABLE_COLUMNS = (
    "group", "metric", "unit", "runs", "ok", "diverged", "error", "failure_rate",
    "mean", "std", "median", "best", "worst", "worst_at", "worst_run",
)  # fmt: skip


def _fmt(value: Any, digits: int = 4) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return str(value)


def robustness_csv(table: Sequence[Mapping[str, Any]]) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(TABLE_COLUMNS)
    for entry in table:
        cells = []
        for key in TABLE_COLUMNS:
            value = entry.get(key)
            cells.append(
                "" if value is None else (repr(value) if isinstance(value, float) else value)
            )
        writer.writerow(cells)
    return buffer.getvalue()


def robustness_markdown(table: Sequence[Mapping[str, Any]], data: SweepData) -> str:
    """The table as Markdown, one section per metric."""
    lines: list[str] = []
    for metric in dict.fromkeys(entry["metric"] for entry in table):
        entries = [e for e in table if e["metric"] == metric]
        unit = entries[0]["unit"]
        label = f"{metric} ({unit})" if unit else metric
        lines += [
            f"**{label}** over {_axes_text(data)}:",
            "",
            "| controller | runs | mean | std | worst | worst at | failures |",
            "| --- | ---: | ---: | ---: | ---: | --- | ---: |",
        ]
        for e in entries:
            failures = e["diverged"] + e["error"]
            rate = f"{failures}/{e['runs']} ({100 * e['failure_rate']:.0f}%)" if e["runs"] else "-"
            lines.append(
                f"| {e['group']} | {e['runs']} | {_fmt(e['mean'], 3)} | {_fmt(e['std'], 2)} |"
                f" {_fmt(e['worst'], 3)} | {e['worst_at'] or '-'} | {rate} |"
            )
        lines.append("")
    return "\n".join(lines)


def _axes_text(data: SweepData) -> str:
    parts = []
    for axis in data.axes:
        values = data.values(axis)
        parts.append(f"{axis} {values[0]:g}-{values[-1]:g} ({len(values)} values)")
    if len(data.seeds) > 1:
        parts.append(f"{len(data.seeds)} seeds")
    return ", ".join(parts) or "one point"


# ---------------------------------------------------------------------------
# Plots.


def _save(figure: Figure, path: Path) -> None:
    FigureCanvasAgg(figure)
    figure.savefig(path, dpi=100)


def _mean_by(rows: Sequence[Mapping[str, str]], keys: Sequence[str], metric: str):
    """{tuple of axis values: (mean, min, max, n_ok, n_failed)} over the other axes and seeds."""
    cells: dict[tuple[float, ...], list[Any]] = {}
    for row in rows:
        point = tuple(_number(row.get(key, "")) for key in keys)
        if any(v is None for v in point):
            continue
        cell = cells.setdefault(point, [[], 0])
        value = _number(row.get(metric, ""))
        if row["status"] == "ok" and value is not None:
            cell[0].append(value)
        elif row["status"] != "ok":
            cell[1] += 1
    out = {}
    for point, (values, failed) in cells.items():
        if values:
            out[point] = (float(np.mean(values)), min(values), max(values), len(values), failed)
        else:
            out[point] = (math.nan, math.nan, math.nan, 0, failed)
    return out


def plot_lines(data: SweepData, metric: str, path: Path) -> bool:
    """The metric against each swept axis, one line (or scatter) per group."""
    if not data.axes:
        return plot_bars(data, metric, path)
    factor, unit = _scale(metric)
    n = len(data.axes)
    columns = min(n, 3)
    rows_n = math.ceil(n / columns)
    figure = Figure(figsize=(5.2 * columns, 3.8 * rows_n + 0.6), layout="constrained")
    axes = np.atleast_1d(figure.subplots(rows_n, columns, squeeze=False)).ravel()
    label = f"{metric} ({unit})" if unit else metric
    for ax, axis in zip(axes, data.axes, strict=False):
        for index, group in enumerate(data.groups()):
            colour = f"C{index % 10}"
            rows = [row for row in data.rows if data.group_of(row) == group]
            if data.sampled:
                ok = [
                    (_number(r[axis]), _number(r.get(metric, "")))
                    for r in rows
                    if r["status"] == "ok"
                ]
                ok = [(x, y) for x, y in ok if x is not None and y is not None]
                if ok:
                    xs, ys = zip(*ok, strict=True)
                    ax.scatter(xs, np.array(ys) * factor, s=14, color=colour, label=group)
                bad = [_number(r[axis]) for r in rows if r["status"] != "ok"]
                if bad:
                    ax.scatter(bad, [0] * len(bad), marker="x", color=colour)
                continue
            cells = _mean_by(rows, [axis], metric)
            xs = sorted(cells)
            x = np.array([p[0] for p in xs])
            mean = np.array([cells[p][0] for p in xs]) * factor
            low = np.array([cells[p][1] for p in xs]) * factor
            high = np.array([cells[p][2] for p in xs]) * factor
            ax.plot(x, mean, "o-", color=colour, lw=1.5, ms=4, label=group)
            if np.any(high > low):
                ax.fill_between(x, low, high, color=colour, alpha=0.15, lw=0)
            failed = [p[0] for p in xs if cells[p][4]]
            if failed:
                ax.plot(failed, [0.0] * len(failed), "x", color=colour, ms=8, mew=2)
        ax.set_xlabel(axis)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    for ax in axes[n:]:
        ax.set_visible(False)
    handles, labels = axes[0].get_legend_handles_labels()
    if handles:
        figure.legend(handles, labels, loc="outside lower center", ncols=min(5, len(labels)))
    how = (
        "each point a run"
        if data.sampled
        else "mean over the other axes and seeds; band: best to worst"
    )
    figure.suptitle(f"{label} ({how}; x at 0: failed runs)", fontsize=11)
    _save(figure, path)
    return True


def plot_bars(data: SweepData, metric: str, path: Path) -> bool:
    """No swept axis: one bar per group (mean over seeds, worst case as an error bar)."""
    factor, unit = _scale(metric)
    groups = data.groups()
    figure = Figure(figsize=(max(5.0, 1.1 * len(groups) + 2), 4), layout="constrained")
    ax = figure.subplots()
    for index, group in enumerate(groups):
        values = [
            v * factor
            for r in data.rows
            if data.group_of(r) == group
            and r["status"] == "ok"
            and (v := _number(r.get(metric, ""))) is not None
        ]
        if values:
            mean = float(np.mean(values))
            ax.bar(index, mean, color=f"C{index % 10}")
            ax.errorbar(index, mean, yerr=[[mean - min(values)], [max(values) - mean]], color="k")
    ax.set_xticks(range(len(groups)), groups, rotation=30, ha="right")
    ax.set_ylabel(f"{metric} ({unit})" if unit else metric)
    ax.grid(True, axis="y", alpha=0.3)
    _save(figure, path)
    return True


def plot_heatmaps(data: SweepData, metric: str, path: Path, pair: Sequence[str]) -> bool:
    """One heat map per group of the metric on two axes (mean over the rest and seeds)."""
    x_axis, y_axis = pair
    factor, unit = _scale(metric)
    # Only the groups (e.g. tasks) that the two axes both apply to.
    groups = [
        group
        for group in data.groups()
        if any(
            data.group_of(row) == group and row.get(x_axis, "") != "" and row.get(y_axis, "") != ""
            for row in data.rows
        )
    ]
    if not groups:
        return False
    xs, ys = data.values(x_axis), data.values(y_axis)
    grids = {}
    fails = {}
    for group in groups:
        rows = [row for row in data.rows if data.group_of(row) == group]
        cells = _mean_by(rows, [x_axis, y_axis], metric)
        grid = np.full((len(ys), len(xs)), np.nan)
        failed = np.zeros((len(ys), len(xs)), dtype=int)
        for (x, y), (mean, _, _, _, n_failed) in cells.items():
            grid[ys.index(y), xs.index(x)] = mean * factor
            failed[ys.index(y), xs.index(x)] = n_failed
        grids[group], fails[group] = grid, failed
    finite = np.concatenate([g[np.isfinite(g)] for g in grids.values()] or [np.zeros(0)])
    vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    if vmin == vmax:
        vmax = vmin + 1e-12
    columns = min(len(groups), 4)
    rows_n = math.ceil(len(groups) / columns)
    figure = Figure(figsize=(4.3 * columns + 1.2, 3.6 * rows_n + 0.5), layout="constrained")
    axes = np.atleast_1d(figure.subplots(rows_n, columns, squeeze=False)).ravel()
    image = None
    annotate = len(xs) * len(ys) <= 64
    import matplotlib

    cmap = matplotlib.colormaps["viridis"].with_extremes(bad="0.85")
    for ax, group in zip(axes, groups, strict=False):
        grid, failed = grids[group], fails[group]
        image = ax.imshow(grid, origin="lower", aspect="auto", cmap=cmap, vmin=vmin, vmax=vmax)
        ax.set_xticks(range(len(xs)), [f"{v:g}" for v in xs], fontsize=8)
        ax.set_yticks(range(len(ys)), [f"{v:g}" for v in ys], fontsize=8)
        ax.set_xlabel(x_axis)
        ax.set_ylabel(y_axis)
        ax.set_title(group, fontsize=10)
        for j in range(len(ys)):
            for i in range(len(xs)):
                value, n_failed = grid[j, i], failed[j, i]
                if annotate and math.isfinite(value):
                    shade = (value - vmin) / (vmax - vmin)
                    ax.text(i, j, f"{value:.3g}", ha="center", va="center", fontsize=7,
                            color="k" if shade > 0.6 else "w")  # fmt: skip
                if n_failed and math.isfinite(value):
                    ax.text(i, j, f"\n\n{n_failed} failed", ha="center", va="center",
                            fontsize=7, color="red")  # fmt: skip
                elif n_failed:
                    ax.text(i, j, "all\nfailed", ha="center", va="center", fontsize=8,
                            color="red", weight="bold")  # fmt: skip
    for ax in axes[len(groups) :]:
        ax.set_visible(False)
    if image is not None:
        figure.colorbar(image, ax=axes[: len(groups)].tolist(), label=f"{metric} ({unit})")
    others = [a for a in data.axes if a not in pair]
    over = ", ".join([*others, "seeds"] if len(data.seeds) > 1 else others)
    what = f"mean over {over}" if over else "one run per cell"
    figure.suptitle(f"{metric} ({unit}): {what} (red: failed runs)", fontsize=11)
    _save(figure, path)
    return True


# ---------------------------------------------------------------------------
# The page.


def _data_uri(path: Path) -> str:
    import base64

    return "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def _html_table(table: Sequence[Mapping[str, Any]], folder: Path, sweep_dir: Path) -> str:
    head = (
        "<tr><th>controller</th><th>metric</th><th>runs</th><th>ok</th><th>diverged</th>"
        "<th>error</th><th>failure rate</th><th>mean</th><th>std</th><th>median</th>"
        "<th>best</th><th>worst</th><th>worst at</th></tr>"
    )
    body = []
    means = {}
    for e in table:
        if e["mean"] is not None:
            means.setdefault(e["metric"], []).append(e["mean"])
    for e in table:
        unit = f" {e['unit']}" if e["unit"] else ""
        best_mean = e["mean"] is not None and e["mean"] == min(means.get(e["metric"], [math.inf]))
        rate = "-" if e["failure_rate"] is None else f"{100 * e['failure_rate']:.0f}%"
        worst_at = html.escape(e["worst_at"] or "-")
        if e.get("worst_run"):
            rel = os.path.relpath(sweep_dir / e["worst_run"], folder)
            worst_at = f'<a href="{html.escape(Path(rel).as_posix())}/plot.png">{worst_at}</a>'
        row_class = ' class="diverged"' if e["failure_rate"] else ""
        cells = [
            html.escape(e["group"]),
            html.escape(e["metric"] + (f" ({e['unit']})" if e["unit"] else "")),
            str(e["runs"]),
            str(e["ok"]),
            str(e["diverged"]),
            str(e["error"]),
            rate,
        ]
        stats = [
            _fmt(e[k]) + (unit if e[k] is not None else "")
            for k in ("mean", "std", "median", "best", "worst")
        ]
        tds = "".join(f"<td>{c}</td>" for c in cells)
        tds += "".join(
            f"<td{' class=best' if k == 'mean' and best_mean else ''}>{html.escape(s)}</td>"
            for k, s in zip(("mean", "std", "median", "best", "worst"), stats, strict=True)
        )
        tds += f"<td>{worst_at}</td>"
        body.append(f"<tr{row_class}>{tds}</tr>")
    return f"<table><thead>{head}</thead><tbody>{''.join(body)}</tbody></table>"


def _failures_table(data: SweepData, folder: Path) -> str:
    failed = [row for row in data.rows if row["status"] != "ok"]
    if not failed:
        return "<p>No run raised or diverged.</p>"
    shown = failed[:200]
    head = "<tr><th>index</th><th>controller</th><th>status</th><th>where</th><th>message</th></tr>"
    body = "".join(
        f"<tr><td>{row['index']}</td><td>{html.escape(row['controller'])}</td>"
        f"<td>{html.escape(row['status'])}</td><td>{html.escape(_where(data, row))}</td>"
        f"<td>{html.escape(row['error'])}</td></tr>"
        for row in shown
    )
    more = (
        f"<p>... and {len(failed) - len(shown)} more in results.csv.</p>"
        if len(failed) > 200
        else ""
    )
    return f"<table><thead>{head}</thead><tbody>{body}</tbody></table>{more}"


def write_sweep_report(
    folder: str | Path,
    *,
    metrics: Sequence[str] = ("rms_error",),
    axes: Sequence[str] | None = None,
    out: str | Path | None = None,
) -> Path:
    """Writes the report of the sweep in ``folder``; returns the report folder."""
    from knee_testbed.output import staged_folder, write_json

    data = SweepData(folder)
    available = data.metrics()
    for metric in metrics:
        if metric not in available:
            raise ValueError(
                f"--metric: {metric!r} is not in results.csv; choose from {', '.join(available)}"
            )
    if axes is not None:
        for axis in axes:
            if axis not in data.axes:
                raise ValueError(
                    f"--axes: {axis!r} is not a swept axis here; swept: {', '.join(data.axes) or 'none'}"
                )
        if len(axes) != 2 or axes[0] == axes[1]:
            raise ValueError("--axes: give two different swept axes, X,Y")
    pair = list(axes) if axes else data.axes[:2]
    target = Path(out) if out is not None else data.folder / REPORT_DIR
    table = robustness(data, metrics)
    with staged_folder(target) as staging:
        images: list[tuple[str, str]] = []
        for metric in metrics:
            if data.rows:
                name = f"lines_{metric}.png"
                plot_lines(data, metric, staging / name)
                images.append((name, f"{metric} over the swept axes"))
                name = f"heatmap_{metric}.png"
                if (
                    len(pair) == 2
                    and not data.sampled
                    and plot_heatmaps(data, metric, staging / name, pair)
                ):
                    images.append((name, f"{metric} on {pair[0]} x {pair[1]}"))
        (staging / "robustness.csv").write_text(robustness_csv(table))
        markdown = robustness_markdown(table, data)
        (staging / "robustness.md").write_text(markdown)
        config = {
            "kind": "sweep-report",
            "sweep": str(data.folder.absolute()),
            "metrics": list(metrics),
            "axes": pair,
            "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        }
        write_json(staging / "config.json", config)
        final = target.expanduser().absolute()
        _write_html(staging, final, data, table, images)
    return target.expanduser().absolute()


def _write_html(
    staging: Path,
    final: Path,
    data: SweepData,
    table: Sequence[Mapping[str, Any]],
    images: Sequence[tuple[str, str]],
) -> None:
    css = getattr(_report_module(), "_CSS", "")
    spec = data.spec
    done = len(data.rows)
    counts = {s: sum(row["status"] == s for row in data.rows) for s in ("ok", "diverged", "error")}
    title = f"knee-testbed sweep: {', '.join(spec.get('controllers', []))}"
    results_rel = Path(os.path.relpath(data.folder / RESULTS_FILE, final)).as_posix()
    duration = spec.get("duration")
    mode = (
        f"random sample of {spec['sample']} points (seed {spec.get('sample_seed', 0)})"
        if data.sampled
        else "grid"
    )
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{html.escape(title)}</title><style>{css}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
        f'<p class="meta">{done} of {data.n_runs} runs in <a href="{html.escape(results_rel)}">results.csv</a>'
        f" ({counts['ok']} ok, {counts['diverged']} diverged, {counts['error']} error); {mode} over "
        f"{html.escape(_axes_text(data))}; tasks {html.escape(', '.join(spec.get('tasks', [])))}, "
        f"fidelity {html.escape(', '.join(spec.get('fidelities', [])))}, "
        f"{'the task default duration' if duration is None else f'{duration:g} s'} per run; "
        f"controllers designed for the {html.escape(spec.get('controller_params', 'nominal'))} parameters.</p>",
    ]
    if done < data.n_runs:
        parts.append(
            f'<p class="meta"><b>Incomplete:</b> {data.n_runs - done} runs not yet done; '
            "rerun the sweep command to finish them.</p>"
        )
    parts += [
        "<h2>Robustness</h2>",
        _html_table(table, final, data.folder),
        '<p class="meta">Statistics over the runs that completed (status ok); the failure rate counts '
        "runs that diverged or raised. Worst at: the axis values of the worst run (links to its plot). "
        "Also as robustness.csv and robustness.md beside this page.</p>",
    ]
    for name, caption in images:
        parts += [
            f"<h2>{html.escape(caption)}</h2>",
            f'<img alt="{html.escape(caption)}" src="{_data_uri(staging / name)}">',
        ]
    parts += ["<h2>Failed runs</h2>", _failures_table(data, final)]
    parts += [
        "<h2>Sweep</h2>",
        f"<p>command: <code>{html.escape(data.meta.get('command') or '-')}</code></p>",
        f"<details><summary>sweep.json spec</summary><pre>{html.escape(json.dumps(spec, indent=2))}</pre></details>",
        "</body></html>",
    ]
    (staging / "report.html").write_text("\n".join(parts), encoding="utf-8")


__all__ = ["SweepData", "robustness", "robustness_markdown", "write_sweep_report"]
