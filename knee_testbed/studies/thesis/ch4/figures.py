"""Chapter 4's figures: Figs. 4.9-4.16 in simulation and neural_jitter.png."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from knee_testbed.plant.params import KneeParams
from knee_testbed.reports.style import save_figure as _save
from knee_testbed.studies.thesis.ch4.execute import describe_outcome
from knee_testbed.studies.thesis.ch4.runs import GAP_RATIOS, OPTIMAL_FIDELITY, optimal_key
from knee_testbed.studies.thesis.ch4.signals import FAST_FACTOR, START_S, welch


def _figure(rows: int, height: float = 3.2, sharex: bool = True):
    from matplotlib.figure import Figure

    figure = Figure(figsize=(10, 0.8 + height * rows), layout="constrained")
    axes = figure.subplots(rows, 1, sharex=sharex, squeeze=False)[:, 0]
    return figure, axes


def _caption(outcome: dict[str, Any]) -> str:
    if outcome["error"]:
        return f"run failed: {outcome['error']}"
    return describe_outcome(outcome)


def _mark(ax, outcome: dict[str, Any]) -> None:
    m = outcome.get("metrics") or {}
    if m.get("diverged"):
        ax.axvline(m["diverged_at"], color="red", lw=1.5, label="diverged")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8, ncols=3)


def _no_data(path: Path, title: str, outcome: dict[str, Any] | None) -> None:
    figure, axes = _figure(1)
    figure.suptitle(title)
    text = "not run (law not registered)" if outcome is None else _caption(outcome)
    axes[0].text(0.5, 0.5, text, ha="center", va="center", transform=axes[0].transAxes)
    _save(figure, path)


def plot_optimal(path: Path, title: str, outcome: dict[str, Any] | None) -> None:
    """Figs. 4.9-4.11: knee (solid), motor (dotted) and reference (dashed), degrees.

    Below the whole run, a 4 s close-up around the largest error after the start-up.

    Parameters
    ----------
    path : Path
        The PNG file written.
    title : str
        The figure's title.
    outcome : dict or None
        The run's outcome with its series; without one, a panel saying so.
    """
    if outcome is None or outcome.get("series") is None:
        _no_data(path, title, outcome)
        return
    s = outcome["series"]
    t = s["t"]
    figure, axes = _figure(2, height=3.4, sharex=False)
    figure.suptitle(f"{title}\n{_caption(outcome)}", fontsize=11)
    error = np.abs(s["reference"] - s["knee_angle"])
    later = np.flatnonzero(t >= START_S)
    centre = float(t[later[np.argmax(error[later])]]) if later.size else float(t[-1]) / 2
    zoom = (t >= centre - 2.0) & (t <= centre + 2.0)
    for ax, keep in ((axes[0], slice(None)), (axes[1], zoom)):
        ax.plot(
            t[keep], np.degrees(s["knee_angle"][keep]), "-", color="C0", lw=1.2, label="link (knee)"
        )
        ax.plot(t[keep], np.degrees(s["motor_angle"][keep]), ":", color="C1", lw=1.4, label="motor")
        ax.plot(
            t[keep], np.degrees(s["reference"][keep]), "--", color="k", lw=1.0, label="reference"
        )
        ax.set_ylabel("angle (deg)")
        _mark(ax, outcome)
    axes[0].set_title("(a) the whole run", fontsize=10, loc="left")
    axes[1].set_title(
        f"(b) close-up around the largest error after {START_S:g} s (t = {centre:.2f} s)",
        fontsize=10,
        loc="left",
    )
    axes[1].set_xlabel("time (s)")
    _save(figure, path)


def _series_figure(path: Path, title: str, outcome: dict[str, Any] | None):
    """Two panels of a run's timeseries, titled, the reference drawn in the first; None
    (and a no-data figure at ``path``) when the run kept no timeseries."""
    if outcome is None or outcome.get("series") is None:
        _no_data(path, title, outcome)
        return None
    s = outcome["series"]
    figure, axes = _figure(2)
    figure.suptitle(f"{title}\n{_caption(outcome)}", fontsize=11)
    axes[0].plot(s["t"], np.degrees(s["reference"]), "--", color="k", lw=1.0, label="reference")
    return figure, axes, s


def _motor_and_knee(ax, s: dict[str, Any], motor_label: str, knee_label: str) -> None:
    """The motor's angle (dash-dot) and the knee's (solid) in degrees, as the thesis draws them."""
    ax.plot(s["t"], np.degrees(s["motor_angle"]), "-.", color="C1", lw=1.0, label=motor_label)
    ax.plot(s["t"], np.degrees(s["knee_angle"]), "-", color="C0", lw=1.0, label=knee_label)


def plot_tracking(path: Path, title: str, outcome: dict[str, Any] | None) -> None:
    """Figs. 4.12-4.14 style: (a) reference and knee, (b) motor and knee, degrees.

    With the mount clamp's preload (right axis) and the jerks across the gap (red ticks).

    Parameters
    ----------
    path : Path
        The PNG file written.
    title : str
        The figure's title.
    outcome : dict or None
        The run's outcome with its series; without one, a panel saying so.
    """
    drawn = _series_figure(path, title, outcome)
    if drawn is None:
        return
    figure, axes, s = drawn
    t, deg = s["t"], np.degrees
    axes[0].plot(t, deg(s["knee_angle"]), "-", color="C0", lw=1.0, label="leg (knee)")
    axes[0].set_title("(a) reference and leg", fontsize=10, loc="left")
    _motor_and_knee(axes[1], s, "motor output", "leg (knee)")
    axes[1].set_title("(b) motor output and leg", fontsize=10, loc="left")
    jerks = (outcome.get("loosening") or {}).get("jerk_times") or []
    for i, start in enumerate(jerks):
        axes[1].axvline(start, color="red", lw=0.6, alpha=0.5, label="jerk" if i == 0 else None)
    for ax in axes:
        ax.set_ylabel("angle (deg)")
        _mark(ax, outcome)
    if "clamp_preload" in s:
        right = axes[1].twinx()
        right.plot(t, s["clamp_preload"], color="C2", lw=1.2, label="clamp preload")
        right.set_ylim(0.0, 1.05)
        right.set_ylabel("clamp preload (0-1)", color="C2")
        right.legend(loc="lower right", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    _save(figure, path)


def plot_simulation(path: Path, title: str, outcome: dict[str, Any] | None) -> None:
    """Figs. 4.15-4.16: (a) motor, system output and reference, degrees; (b) the command.

    Parameters
    ----------
    path : Path
        The PNG file written.
    title : str
        The figure's title.
    outcome : dict or None
        The run's outcome with its series; without one, a panel saying so.
    """
    drawn = _series_figure(path, title, outcome)
    if drawn is None:
        return
    figure, axes, s = drawn
    t = s["t"]
    _motor_and_knee(axes[0], s, "motor", "system output (knee)")
    axes[0].axhline(0.0, color="0.5", lw=0.6)
    axes[0].set_ylabel("angle (deg)")
    axes[0].set_title("(a) motor and system output", fontsize=10, loc="left")
    axes[1].plot(t, s["u"], "-", color="C4", lw=0.7, label="controller output u")
    for sign in (-1, 1):
        axes[1].axhline(sign, color="0.5", ls="--", lw=0.8)
    axes[1].set_ylabel("command (V)")
    axes[1].set_title("(b) controller output", fontsize=10, loc="left")
    for ax in axes:
        _mark(ax, outcome)
    axes[-1].set_xlabel("time (s)")
    _save(figure, path)


def plot_neural_jitter(
    path: Path, neural: dict[str, Any] | None, pid: dict[str, Any] | None, fs: float
) -> None:
    """The neural law's command and the motor's response on ``full``, against PID's.

    Parameters
    ----------
    path : Path
        The PNG file written.
    neural : dict or None
        The neural law's outcome with its series.
    pid : dict or None
        PID's outcome with its series.
    fs : float
        The control rate, Hz (for the spectra).
    """
    from matplotlib.figure import Figure

    if neural is None or neural.get("series") is None:
        _no_data(path, "neural controller on the full model", neural)
        return
    s = neural["series"]
    t = s["t"]
    pid_series = pid["series"] if pid is not None and pid.get("series") is not None else None
    figure = Figure(figsize=(12, 9), layout="constrained")
    axes = figure.subplots(2, 2)
    figure.suptitle(
        f"Neural controller on the full model: command and motor response\n{_caption(neural)}",
        fontsize=11,
    )
    ax = axes[0, 0]
    ax.plot(t, np.degrees(s["reference"]), "--", color="k", lw=1.0, label="reference")
    ax.plot(t, np.degrees(s["motor_angle"]), "-.", color="C1", lw=1.0, label="motor")
    ax.plot(t, np.degrees(s["knee_angle"]), "-", color="C0", lw=1.0, label="knee")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("angle (deg)")
    ax.set_title("(a) the whole run", fontsize=10, loc="left")
    _mark(ax, neural)

    end = float(t[-1]) if t.size else 0.0
    start = max(0.0, min(end / 2, end - 2.0))
    _plot_jitter_window(axes[0, 1], axes[1, 0], s, pid_series, start)
    _plot_jitter_spectra(axes[1, 1], s, pid_series, fs)
    _save(figure, path)


def _plot_jitter_window(
    command_ax: Any,
    motor_ax: Any,
    s: dict[str, np.ndarray],
    pid_series: dict[str, np.ndarray] | None,
    start: float,
) -> None:
    """Panels (b) and (c): the commands and the motor's velocity over 2 s from ``start``."""
    t = s["t"]
    window = (t >= start) & (t <= start + 2.0)
    ax = command_ax
    ax.plot(t[window], s["u"][window], color="C3", lw=0.8, label="neural u")
    if pid_series is not None:
        pw = (pid_series["t"] >= start) & (pid_series["t"] <= start + 2.0)
        ax.plot(
            pid_series["t"][pw],
            pid_series["u"][pw],
            color="0.55",
            lw=0.8,
            label="PID u (same run time)",
        )
    ax.set_xlabel("time (s)")
    ax.set_ylabel("command (V)")
    ax.set_title(f"(b) command, {start:.1f}-{start + 2:.1f} s", fontsize=10, loc="left")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)

    ax = motor_ax
    ax.plot(
        t[window],
        np.degrees(s["motor_velocity"][window]),
        color="C1",
        lw=0.8,
        label="motor velocity",
    )
    ax.set_xlabel("time (s)")
    ax.set_ylabel("motor velocity (deg/s)")
    ax.set_title("(c) the motor's response over the same window", fontsize=10, loc="left")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    twin = ax.twinx()
    twin.plot(t[window], s["u"][window], color="C3", lw=0.6, alpha=0.6)
    twin.set_ylabel("neural u (V)", color="C3")


def _plot_jitter_spectra(
    ax: Any, s: dict[str, np.ndarray], pid_series: dict[str, np.ndarray] | None, fs: float
) -> None:
    """Panel (d): the power spectra of the commands and the motor velocity, the corners."""
    p = KneeParams()
    corner = 1.0 / (2 * math.pi * p.motor_time_constant)
    if s["t"].size >= 16:
        f, pu = welch(s["u"], fs)
        _, pv = welch(s["motor_velocity"], fs)
        keep = f > 0
        ax.loglog(f[keep], pu[keep], color="C3", lw=1.0, label="neural u (V^2/Hz)")
        ax.loglog(f[keep], pv[keep], color="C1", lw=1.0, label="motor velocity ((rad/s)^2/Hz)")
        if pid_series is not None:
            fp, pp = welch(pid_series["u"], fs)
            ax.loglog(fp[fp > 0], pp[fp > 0], color="0.55", lw=1.0, label="PID u (V^2/Hz)")
    ax.axvline(
        corner, color="k", ls="--", lw=1.0, label=f"motor corner 1/(2 pi T) = {corner:.2f} Hz"
    )
    ax.axvline(FAST_FACTOR * corner, color="k", ls=":", lw=1.0, label="fast band")
    ax.set_xlabel("frequency (Hz)")
    ax.set_title("(d) power spectra", fontsize=10, loc="left")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="lower left", fontsize=8)


def write_figures(folder: Path, outcomes: dict[str, dict[str, Any]], fs: float) -> list[str]:
    """Every figure of the chapter into ``folder``.

    Parameters
    ----------
    folder : Path
        The (staging) output folder.
    outcomes : dict of str to dict
        The runs' outcomes, by key.
    fs : float
        The control rate, Hz.

    Returns
    -------
    list of str
        The file names written.
    """

    def get(key: str | None) -> dict[str, Any] | None:
        return outcomes.get(key) if key else None

    names: list[str] = []
    captions = {
        1.0: "Fig. 4.9: optimal control, C/c = 1",
        1.05: "Fig. 4.10: optimal control, C/c = 1.05",
        1.1: "Fig. 4.11: optimal control, C/c = 1.1",
    }
    for number, ratio in zip((9, 10, 11), GAP_RATIOS, strict=True):
        name = f"fig4_{number}.png"
        title = f"{captions[ratio]} ({OPTIMAL_FIDELITY} model)"
        plot_optimal(folder / name, title, get(optimal_key(ratio)))
        names.append(name)
    for number, law in ((12, "pid"), (13, "robust"), (14, "adaptive")):
        name = f"fig4_{number}.png"
        plot_tracking(
            folder / name, f"Fig. 4.{number}: {law} on the full model", get(f"{law}/full")
        )
        names.append(name)
    for number, law in ((15, "robust"), (16, "adaptive")):
        name = f"fig4_{number}.png"
        plot_simulation(
            folder / name,
            f"Fig. 4.{number}: {law} control simulation on the sandwiched model",
            get(f"{law}/sandwiched"),
        )
        names.append(name)
    plot_neural_jitter(folder / "neural_jitter.png", get("neural/full"), get("pid/full"), fs)
    names.append("neural_jitter.png")
    return names
