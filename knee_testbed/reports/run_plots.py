"""A run's plot.png (reference and knee; motor and knee; command; the mount play angle
with its gap ends) and a comparison's comparison.png (overlaid errors; a bar chart per metric)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from knee_testbed.reports.style import envelope, save_figure

BAR_METRICS: tuple[tuple[str, str, float], ...] = (
    ("rms_error", "RMS error (deg)", math.degrees(1.0)),
    ("max_abs_error", "max |error| (deg)", math.degrees(1.0)),
    ("mean_abs_u", "mean |u| (V)", 1.0),
    ("saturation_fraction", "saturated (%)", 100.0),
    ("gap_fraction", "in mount gap (%)", 100.0),
    ("max_impact_speed", "max impact speed (rad/s)", 1.0),
)
"""(metric, axis label, scale) for comparison.png's bar charts."""


def plot_run(result: Any, path: str | Path) -> None:
    """plot.png of a run (a ``Result``): four panels sharing the time axis, angles in degrees."""
    series = result.timeseries
    t = series["t"]
    deg = np.degrees
    figure = Figure(figsize=(10, 9), layout="constrained")
    axes = figure.subplots(4, 1, sharex=True)
    config, metrics = result.config, result.metrics
    title = f"{config['controller']} on {config['task']} ({config['fidelity']} fidelity, seed {config['seed']})"
    if result.diverged:
        title += f": diverged at t = {metrics['diverged_at']:.3f} s"
    elif metrics.get("rms_error") is not None:
        title += f": RMS error {math.degrees(metrics['rms_error']):.2f} deg"
    figure.suptitle(title)

    axes[0].plot(
        *envelope(t, deg(series["reference"])), color="tab:green", lw=1.2, label="reference"
    )
    axes[0].plot(*envelope(t, deg(series["knee_angle"])), color="tab:blue", lw=1.0, label="knee")
    axes[0].set_ylabel("angle (deg)")
    axes[0].set_title("reference and knee", fontsize=10, loc="left")

    axes[1].plot(
        *envelope(t, deg(series["motor_angle"])),
        color="tab:orange",
        lw=1.0,
        label="motor (gearhead output)",
    )
    axes[1].plot(*envelope(t, deg(series["knee_angle"])), color="tab:blue", lw=1.0, label="knee")
    axes[1].set_ylabel("angle (deg)")
    axes[1].set_title("motor and knee", fontsize=10, loc="left")

    limit = 1.0
    axes[2].plot(*envelope(t, series["u"]), color="tab:purple", lw=0.8, label="command u")
    for sign in (-1, 1):
        axes[2].axhline(sign * limit, color="0.5", ls="--", lw=0.8)
    axes[2].set_ylabel("command (V)")
    axes[2].set_title("command", fontsize=10, loc="left")

    low, high = result.gap_ends
    axes[3].plot(
        *envelope(t, deg(series["play_angle"])), color="tab:brown", lw=1.0, label="mount play angle"
    )
    for value, name in ((low, "lower gap end"), (high, "upper gap end")):
        axes[3].axhline(deg(value), color="tab:red", ls="--", lw=1.0, label=name)
    axes[3].set_ylabel("angle (deg)")
    axes[3].set_xlabel("time (s)")
    axes[3].set_title("mount play angle and the gap ends", fontsize=10, loc="left")

    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=8, ncols=3)
        if result.diverged:
            ax.axvline(metrics["diverged_at"], color="red", lw=1.5)
    if t.size:
        axes[3].set_xlim(0.0, max(float(config["duration"]), float(t[-1])))
    save_figure(figure, Path(path))


def plot_comparison(results: Sequence[Any], path: str | Path) -> None:
    """comparison.png: overlaid tracking errors, and one bar chart per metric."""
    figure = Figure(figsize=(12, 9), layout="constrained")
    grid = figure.add_gridspec(3, 3, height_ratios=[1.4, 1, 1])
    errors = figure.add_subplot(grid[0, :])
    colours = [f"C{i % 10}" for i in range(len(results))]
    for result, colour in zip(results, colours, strict=True):
        series = result.timeseries
        label = result.controller + (" (diverged)" if result.diverged else "")
        errors.plot(
            *envelope(series["t"], np.degrees(series["reference"] - series["knee_angle"])),
            lw=0.9,
            color=colour,
            label=label,
        )
        if result.diverged:
            errors.axvline(result.metrics["diverged_at"], color=colour, ls=":", lw=1.2)
    errors.set_xlabel("time (s)")
    errors.set_ylabel("reference - knee (deg)")
    errors.set_title("tracking error", loc="left")
    errors.grid(True, alpha=0.3)
    errors.legend(fontsize=8, ncols=min(4, len(results)), loc="upper right")
    names = [result.controller for result in results]
    for index, (key, label, scale) in enumerate(BAR_METRICS):
        ax = figure.add_subplot(grid[1 + index // 3, index % 3])
        values = [result.metrics.get(key) for result in results]
        heights = [0.0 if v is None else v * scale for v in values]
        bars = ax.bar(range(len(results)), heights, color=colours)
        for bar, value, result in zip(bars, values, results, strict=True):
            if value is None:
                text = "diverged" if result.diverged else "n/a"
                ax.annotate(text, (bar.get_x() + bar.get_width() / 2, 0), ha="center", va="bottom",
                            rotation=90, fontsize=8, color="red")  # fmt: skip
        ax.set_xticks(range(len(results)), names, rotation=30, ha="right", fontsize=8)
        ax.set_title(label, fontsize=10)
        ax.grid(True, axis="y", alpha=0.3)
    save_figure(figure, Path(path))
