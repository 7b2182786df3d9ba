"""``knee-testbed thesis ch4``: thesis chapter 4's controller evaluation, in simulation.

Hu (2005), sec. 4.3-4.5, Table 4.4, Figs. 4.9-4.16, on the MuJoCo knee
(``knee_testbed.tasks``, ``models/README.md``): every registered law (read from
``controllers.REGISTRY`` at run time, each with its defaults, i.e. Table 4.4's gains
where the thesis gives them) on 100 s of ``track_sine`` (30 deg, 60 s period) at every
fidelity level, seed 0, no video; plus the runs behind the findings:

- the optimal law's gap estimate C/c = 1, 1.05, 1.1 (Figs. 4.9-4.11) on the
  ``sandwiched`` model: the thesis simulated "a link with motor dynamics" (eq. 4.1) with
  a sandwiched backlash and no friction, which is that level (one lumped gap, the total
  of the three stages, so c = 13 deg here against the thesis's c = 1);
- PID on ``full`` without the mount's dry friction (``mount_friction = 0``) and with a
  friction that carries the hanging shank over the whole stroke (1.25 m g l sin A), to
  isolate friction's role in sec. 4.4.2's explanation;
- ``inverse`` on ``ideal`` with ``branch_by_load = 1`` (the remedy its docstring gives
  for the classical branch rule; not a thesis law).

Each finding is a thesis conclusion with a numeric criterion stated beside it (the
constants below); the verdict (reproduced / partly / not reproduced) follows from the
runs, and the mechanism text from the numbers.

Runs go through a process pool ('forkserver' context, ``--workers``, default 2).
Output folder (``--out``, default renders/thesis_ch4; written to a temporary sibling and
renamed at the end; an existing folder is replaced only if it is empty or an earlier
output of this command): table.csv and table.md (controller x fidelity), fig4_9.png ...
fig4_16.png, neural_jitter.png, metrics.json (every run's metrics and signal statistics,
keyed ``controller/fidelity[/overrides]``, and the findings), findings.md (each of the
thesis's conclusions against the measured numbers, with its criterion and verdict),
config.json.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import dataclasses
import datetime
import math
import multiprocessing
import os
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from knee_testbed.cli import positive_number
from knee_testbed.output import check_out, staged_folder, write_json

DEFAULT_OUT = Path("renders") / "thesis_ch4"
KIND = "thesis_ch4"
"""config.json's ``kind``: what produced the folder."""

TASK = "track_sine"
SEED = 0
DEFAULT_DURATION = 100.0
FIDELITIES: tuple[str, ...] = ("ideal", "sandwiched", "full")
GAP_RATIOS: tuple[float, ...] = (1.0, 1.05, 1.1)
"""The optimal law's gap estimate C/c of Figs. 4.9, 4.10 and 4.11."""

OPTIMAL_FIDELITY = "sandwiched"
"""The thesis's Figs. 4.9-4.11 simulated a link with motor dynamics and a sandwiched gap."""

TABLE_COLUMNS: tuple[str, ...] = (
    "controller",
    "fidelity",
    "rms_error",
    "max_abs_error",
    "mean_abs_u",
    "saturation_fraction",
    "gap_fraction",
    "diverged",
)

# Criteria of the findings (stated in findings.md).
ACCEPTABLE_RMS_DEG = 3.0
"""A law "works" (the output is acceptable) below this RMS error: 10 % of the 30 deg amplitude."""

SEVERE_OSCILLATION_DEG = 1.0
"""... and with no severe oscillation: the knee angle's RMS above OSCILLATION_CUTOFF_HZ below this."""

FRICTION_EFFECT = 1.25
"""Friction "helps" if removing it raises the RMS error by at least this factor."""

COUPLING_MARGIN = 1.25
"""The coupling friction: this times the gravity torque at the reference's amplitude."""

JITTER_MOTOR_DEG = 1.0
"""The motor "jitters" if its angle's RMS above OSCILLATION_CUTOFF_HZ is at least this ..."""

JITTER_RATIO = 3.0
"""... and at least this many times the knee's (the shank does not follow)."""

TRACKING_FAILURE = 1.5
"""The neural law "fails" if its RMS error is this much above PID's (or above ACCEPTABLE_RMS_DEG)."""

FAST_FACTOR = 10.0
"""The command's "fast" band (reported) starts at this multiple of the motor's corner 1/(2 pi T)."""

START_S = 2.0
"""The start-up (the shank hanging, the motor somewhere in the gap) that the spike measure skips, s."""

SPIKE_RATIO = 2.0
"""Fig. 4.10: a "big spike" is a max |error| after START_S at C/c = 1.05 this much above C/c = 1's."""

INSTABILITY_RATIO = 5.0
"""Fig. 4.11: "unstable" is divergence, or RMS error or gap crossings this much above C/c = 1's."""

DU_EPSILON = 1.0e-9
"""A sample-to-sample change of the command below this (V) is no change (held at a limit)."""

OSCILLATION_CUTOFF_HZ = 0.5
"""High-pass corner separating oscillation from tracking (30 x the 1/60 Hz reference)."""

OSCILLATION_WINDOW_S = 0.5
OSCILLATION_COMMAND_V = 0.05
"""A window of the command "oscillates" if its high-passed RMS is above this (V)."""

ZERO_BAND_DEG = 5.0
"""Figs. 4.15-4.16: "when the output crosses the zero line" means |knee| below this."""

VAGUE_OSCILLATION_DEG = 0.1
"""An oscillation (RMS of the high-passed knee angle near zero) counts as present above this."""


# ----------------------------------------------------------------------------- the runs


@dataclasses.dataclass(frozen=True)
class RunSpec:
    """One simulation: a law with gain and parameter overrides on a fidelity level."""

    controller: str
    fidelity: str
    duration: float
    gains: tuple[tuple[str, float], ...] = ()
    params: tuple[tuple[str, float], ...] = ()
    keep_series: bool = False

    @property
    def key(self) -> str:
        parts = [self.controller, self.fidelity]
        parts += [f"{k}={v:g}" for k, v in (*self.gains, *self.params)]
        return "/".join(parts)


def gap_gain_name() -> str | None:
    """The optimal law's gap-estimate gain (e.g. ``gap_estimate_ratio``), if registered."""
    import controllers

    law = controllers.REGISTRY.get("optimal")
    if law is None:
        return None
    names = [k for k in law.GAINS if "gap_estimate" in k]
    return names[0] if names else None


def coupling_friction() -> float:
    """Mount friction (N m) that carries the shank at the reference's full amplitude."""
    from knee_testbed.params import KneeParams

    p = KneeParams()
    amplitude = math.radians(30.0)  # track_sine's default amplitude
    return COUPLING_MARGIN * p.shank_mass * p.gravity * p.leg_length * math.sin(amplitude)


FIGURE_RUNS: tuple[tuple[str, str], ...] = (
    ("pid", "full"),
    ("robust", "full"),
    ("adaptive", "full"),
    ("robust", "sandwiched"),
    ("adaptive", "sandwiched"),
    ("neural", "full"),
)
"""(controller, fidelity) of the table runs whose timeseries the figures need."""


def run_list(duration: float) -> list[RunSpec]:
    """Every run of the chapter, without duplicates, in the table's order first."""
    import controllers

    specs: dict[str, RunSpec] = {}

    def add(spec: RunSpec) -> None:
        if spec.key in specs:
            if spec.keep_series and not specs[spec.key].keep_series:
                specs[spec.key] = spec
            return
        specs[spec.key] = spec

    for name in controllers.REGISTRY:
        for fidelity in FIDELITIES:
            add(RunSpec(name, fidelity, duration, keep_series=(name, fidelity) in FIGURE_RUNS))
    gain = gap_gain_name()
    if gain is not None:
        default = controllers.REGISTRY["optimal"].GAINS[gain].default
        for ratio in GAP_RATIOS:
            gains = () if ratio == default else ((gain, ratio),)
            add(RunSpec("optimal", OPTIMAL_FIDELITY, duration, gains=gains, keep_series=True))
    inverse = controllers.REGISTRY.get("inverse")
    if inverse is not None and "branch_by_load" in inverse.GAINS:
        add(RunSpec("inverse", "ideal", duration, gains=(("branch_by_load", 1.0),)))
    if "pid" in controllers.REGISTRY:
        for friction in (0.0, round(coupling_friction(), 2)):
            add(RunSpec("pid", "full", duration, params=(("mount_friction", friction),)))
    return list(specs.values())


def optimal_key(ratio: float) -> str | None:
    """The metrics key of the optimal run with gap estimate ``ratio`` (None: not registered)."""
    import controllers

    gain = gap_gain_name()
    if gain is None:
        return None
    default = controllers.REGISTRY["optimal"].GAINS[gain].default
    gains = () if ratio == default else ((gain, ratio),)
    return RunSpec("optimal", OPTIMAL_FIDELITY, 1.0, gains=gains).key


# ------------------------------------------------------------------- signal statistics


def _welch(x: np.ndarray, fs: float) -> tuple[np.ndarray, np.ndarray]:
    import scipy.signal

    n = x.size
    nperseg = int(min(n, 8192))
    return scipy.signal.welch(x - x.mean(), fs=fs, nperseg=nperseg, detrend="linear")


def _highpass(x: np.ndarray, fs: float, cutoff: float) -> np.ndarray:
    import scipy.signal

    if x.size < 16 or cutoff >= fs / 2:
        return np.zeros_like(x)
    sos = scipy.signal.butter(2, cutoff, "highpass", fs=fs, output="sos")
    return scipy.signal.sosfiltfilt(sos, x)


SIGNAL_KEYS: tuple[str, ...] = (
    "du_rms",
    "du_sign_change_fraction",
    "u_fast_share",
    "u_peak_hz",
    "u_osc_negative_share",
    "u_osc_time_share",
    "knee_osc_rms_deg",
    "knee_osc_rms_zero_deg",
    "motor_osc_rms_deg",
    "max_abs_error_after_start",
)


def signal_stats(series: Mapping[str, np.ndarray], fs: float) -> dict[str, float | None]:
    """What the findings need beyond DESIGN.md's metrics, from one run's timeseries.

    - ``du_rms``: RMS of the command's sample-to-sample change, V;
    - ``du_sign_change_fraction``: among consecutive pairs of non-zero changes (above
      DU_EPSILON), the share of opposite sign (0: a smooth command, 2/3: white noise);
    - ``u_fast_share``: share of the command's variance above FAST_FACTOR x the motor's
      corner frequency 1 / (2 pi T);
    - ``u_peak_hz``: the frequency of the command's largest spectral peak above
      OSCILLATION_CUTOFF_HZ (its oscillation, if it has one);
    - ``u_osc_negative_share``: share of the high-passed command's energy while u < 0;
      ``u_osc_time_share``: share of OSCILLATION_WINDOW_S windows in which the
      high-passed command's RMS exceeds OSCILLATION_COMMAND_V;
    - ``knee_osc_rms_deg``, ``knee_osc_rms_zero_deg``, ``motor_osc_rms_deg``: RMS of the
      knee (over the run, and where |knee| < ZERO_BAND_DEG) and motor angles high-passed
      at OSCILLATION_CUTOFF_HZ, deg;
    - ``max_abs_error_after_start``: max |reference - knee| from START_S on, rad.
    """
    from knee_testbed.params import KneeParams

    u = np.asarray(series["u"], dtype=float)
    stats: dict[str, float | None] = dict.fromkeys(SIGNAL_KEYS)
    if u.size < 16 or not np.all(np.isfinite(u)):
        return stats
    du = np.diff(u)
    stats["du_rms"] = float(np.sqrt(np.mean(du**2)))
    # Reversals among consecutive non-zero changes: a command held at its limit changes not.
    moving = np.abs(du) > DU_EPSILON
    pairs = moving[1:] & moving[:-1]
    if pairs.any():
        reversals = (du[1:] * du[:-1] < 0) & pairs
        stats["du_sign_change_fraction"] = float(reversals.sum() / pairs.sum())
    else:
        stats["du_sign_change_fraction"] = 0.0
    corner = 1.0 / (2 * math.pi * KneeParams().motor_time_constant)
    f, pu = _welch(u, fs)
    total = float(np.sum(pu[1:]))
    if total > 0:
        stats["u_fast_share"] = float(np.sum(pu[f >= FAST_FACTOR * corner]) / total)
    above = f >= OSCILLATION_CUTOFF_HZ
    if above.any() and np.max(pu[above]) > 0:
        stats["u_peak_hz"] = float(f[above][np.argmax(pu[above])])
    u_osc = _highpass(u, fs, OSCILLATION_CUTOFF_HZ)
    energy = u_osc**2
    if energy.sum() > 0:
        stats["u_osc_negative_share"] = float(energy[u < 0].sum() / energy.sum())
    window = max(1, int(round(OSCILLATION_WINDOW_S * fs)))
    n_windows = u.size // window
    if n_windows:
        rms = np.sqrt(energy[: n_windows * window].reshape(n_windows, window).mean(axis=1))
        stats["u_osc_time_share"] = float(np.mean(rms > OSCILLATION_COMMAND_V))
    knee = np.asarray(series["knee_angle"], dtype=float)
    motor = np.asarray(series["motor_angle"], dtype=float)
    if np.all(np.isfinite(knee)) and np.all(np.isfinite(motor)):
        osc = np.degrees(_highpass(knee, fs, OSCILLATION_CUTOFF_HZ))
        stats["knee_osc_rms_deg"] = float(np.sqrt(np.mean(osc**2)))
        near = np.abs(np.degrees(knee)) < ZERO_BAND_DEG
        if near.any():
            stats["knee_osc_rms_zero_deg"] = float(np.sqrt(np.mean(osc[near] ** 2)))
        motor_osc = np.degrees(_highpass(motor, fs, OSCILLATION_CUTOFF_HZ))
        stats["motor_osc_rms_deg"] = float(np.sqrt(np.mean(motor_osc**2)))
        later = np.asarray(series["t"], dtype=float) >= START_S
        if later.any():
            error = np.asarray(series["reference"], dtype=float)[later] - knee[later]
            stats["max_abs_error_after_start"] = float(np.max(np.abs(error)))
    return stats


SERIES_KEYS: tuple[str, ...] = (
    "t",
    "reference",
    "knee_angle",
    "motor_angle",
    "u",
    "motor_velocity",
)


def execute(spec: RunSpec) -> dict[str, Any]:
    """One run (in a worker process): metrics, signal statistics, and maybe the timeseries."""
    from knee_testbed.experiment import run_experiment
    from knee_testbed.params import KneeParams

    started = time.perf_counter()
    outcome: dict[str, Any] = {
        "key": spec.key,
        "controller": spec.controller,
        "fidelity": spec.fidelity,
        "gain_overrides": dict(spec.gains),
        "param_overrides": dict(spec.params),
        "error": None,
    }
    try:
        result = run_experiment(
            spec.controller,
            TASK,
            spec.duration,
            spec.fidelity,
            dict(spec.params),
            SEED,
            gains=dict(spec.gains),
            video=False,
        )
    except Exception as error:  # a bug in a law: reported in the table, not fatal
        outcome.update(
            metrics={}, signals={}, error=f"{type(error).__name__}: {error}", series=None
        )
        outcome["wall_time"] = time.perf_counter() - started
        return outcome
    fs = KneeParams().replace(**dict(spec.params)).control_rate
    outcome["metrics"] = result.metrics
    outcome["signals"] = signal_stats(result.timeseries, fs)
    outcome["gap_ends"] = list(result.gap_ends)
    outcome["series"] = (
        {k: np.asarray(result.timeseries[k], dtype=float) for k in SERIES_KEYS}
        if spec.keep_series
        else None
    )
    outcome["wall_time"] = time.perf_counter() - started
    return outcome


def _describe(outcome: dict[str, Any]) -> str:
    if outcome["error"]:
        return f"ERROR {outcome['error']}"
    m = outcome["metrics"]
    if m.get("diverged"):
        return f"DIVERGED at t = {m['diverged_at']:.2f} s ({m.get('divergence')})"
    return (
        f"rms {math.degrees(m['rms_error']):.2f} deg, max {math.degrees(m['max_abs_error']):.1f} deg, "
        f"saturated {100 * m['saturation_fraction']:.0f} %"
    )


def run_all(
    specs: Sequence[RunSpec], workers: int, report: Callable[[str], None] | None = None
) -> dict[str, dict[str, Any]]:
    """Every spec's outcome, keyed; in a process pool when ``workers`` > 1."""
    started = time.perf_counter()
    outcomes: dict[str, dict[str, Any]] = {}

    def done(outcome: dict[str, Any]) -> None:
        outcomes[outcome["key"]] = outcome
        if report is not None:
            report(
                f"[{len(outcomes)}/{len(specs)}] {outcome['key']}: {_describe(outcome)} "
                f"({outcome['wall_time']:.0f} s; {time.perf_counter() - started:.0f} s elapsed)"
            )

    if workers <= 1 or len(specs) <= 1:
        for spec in specs:
            done(execute(spec))
    else:
        methods = multiprocessing.get_all_start_methods()
        context = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
        with concurrent.futures.ProcessPoolExecutor(
            max_workers=workers, mp_context=context
        ) as pool:
            futures = [pool.submit(execute, spec) for spec in specs]
            for future in concurrent.futures.as_completed(futures):
                done(future.result())
    return {spec.key: outcomes[spec.key] for spec in specs}


# ----------------------------------------------------------------------------- figures


def _figure(rows: int, height: float = 3.2, sharex: bool = True):
    from matplotlib.figure import Figure

    figure = Figure(figsize=(10, 0.8 + height * rows), layout="constrained")
    axes = figure.subplots(rows, 1, sharex=sharex, squeeze=False)[:, 0]
    return figure, axes


def _save(figure, path: Path) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(figure)
    figure.savefig(path, dpi=100)


def _caption(outcome: dict[str, Any]) -> str:
    if outcome["error"]:
        return f"run failed: {outcome['error']}"
    return _describe(outcome)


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


def plot_tracking(path: Path, title: str, outcome: dict[str, Any] | None) -> None:
    """Figs. 4.12-4.14 style: (a) reference and knee, (b) motor and knee, degrees."""
    if outcome is None or outcome.get("series") is None:
        _no_data(path, title, outcome)
        return
    s = outcome["series"]
    t, deg = s["t"], np.degrees
    figure, axes = _figure(2)
    figure.suptitle(f"{title}\n{_caption(outcome)}", fontsize=11)
    axes[0].plot(t, deg(s["reference"]), "--", color="k", lw=1.0, label="reference")
    axes[0].plot(t, deg(s["knee_angle"]), "-", color="C0", lw=1.0, label="leg (knee)")
    axes[0].set_title("(a) reference and leg", fontsize=10, loc="left")
    axes[1].plot(t, deg(s["motor_angle"]), "-.", color="C1", lw=1.0, label="motor output")
    axes[1].plot(t, deg(s["knee_angle"]), "-", color="C0", lw=1.0, label="leg (knee)")
    axes[1].set_title("(b) motor output and leg", fontsize=10, loc="left")
    for ax in axes:
        ax.set_ylabel("angle (deg)")
        _mark(ax, outcome)
    axes[-1].set_xlabel("time (s)")
    _save(figure, path)


def plot_simulation(path: Path, title: str, outcome: dict[str, Any] | None) -> None:
    """Figs. 4.15-4.16: (a) motor, system output and reference, degrees; (b) the command."""
    if outcome is None or outcome.get("series") is None:
        _no_data(path, title, outcome)
        return
    s = outcome["series"]
    t, deg = s["t"], np.degrees
    figure, axes = _figure(2)
    figure.suptitle(f"{title}\n{_caption(outcome)}", fontsize=11)
    axes[0].plot(t, deg(s["reference"]), "--", color="k", lw=1.0, label="reference")
    axes[0].plot(t, deg(s["motor_angle"]), "-.", color="C1", lw=1.0, label="motor")
    axes[0].plot(t, deg(s["knee_angle"]), "-", color="C0", lw=1.0, label="system output (knee)")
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
    """The neural law's command and the motor's response on ``full``, against PID's."""
    from matplotlib.figure import Figure

    from knee_testbed.params import KneeParams

    if neural is None or neural.get("series") is None:
        _no_data(path, "neural controller on the full model", neural)
        return
    s = neural["series"]
    t = s["t"]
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
    window = (t >= start) & (t <= start + 2.0)
    ax = axes[0, 1]
    ax.plot(t[window], s["u"][window], color="C3", lw=0.8, label="neural u")
    if pid is not None and pid.get("series") is not None:
        ps = pid["series"]
        pw = (ps["t"] >= start) & (ps["t"] <= start + 2.0)
        ax.plot(ps["t"][pw], ps["u"][pw], color="0.55", lw=0.8, label="PID u (same run time)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("command (V)")
    ax.set_title(f"(b) command, {start:.1f}-{start + 2:.1f} s", fontsize=10, loc="left")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)

    ax = axes[1, 0]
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

    ax = axes[1, 1]
    p = KneeParams()
    corner = 1.0 / (2 * math.pi * p.motor_time_constant)
    if t.size >= 16:
        f, pu = _welch(s["u"], fs)
        _, pv = _welch(s["motor_velocity"], fs)
        keep = f > 0
        ax.loglog(f[keep], pu[keep], color="C3", lw=1.0, label="neural u (V^2/Hz)")
        ax.loglog(f[keep], pv[keep], color="C1", lw=1.0, label="motor velocity ((rad/s)^2/Hz)")
        if pid is not None and pid.get("series") is not None:
            fp, pp = _welch(pid["series"]["u"], fs)
            ax.loglog(fp[fp > 0], pp[fp > 0], color="0.55", lw=1.0, label="PID u (V^2/Hz)")
    ax.axvline(
        corner, color="k", ls="--", lw=1.0, label=f"motor corner 1/(2 pi T) = {corner:.2f} Hz"
    )
    ax.axvline(FAST_FACTOR * corner, color="k", ls=":", lw=1.0, label="fast band")
    ax.set_xlabel("frequency (Hz)")
    ax.set_title("(d) power spectra", fontsize=10, loc="left")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="lower left", fontsize=8)
    _save(figure, path)


def write_figures(folder: Path, outcomes: dict[str, dict[str, Any]], fs: float) -> list[str]:
    """Every figure of the chapter; returns the file names."""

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


# ----------------------------------------------------------------------------- the table


def table_rows(outcomes: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    """Table 4.4 as rows: every registered law x every fidelity level."""
    import controllers

    rows = []
    for name in controllers.REGISTRY:
        for fidelity in FIDELITIES:
            outcome = outcomes.get(f"{name}/{fidelity}")
            m = (outcome or {}).get("metrics") or {}
            row: dict[str, Any] = {"controller": name, "fidelity": fidelity}
            for key in TABLE_COLUMNS[2:-1]:
                row[key] = m.get(key)
            row["diverged"] = bool(m.get("diverged", False))
            row["error"] = (outcome or {}).get("error") if outcome else "not run"
            rows.append(row)
    return rows


def _csv_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


def table_csv(rows: Sequence[dict[str, Any]]) -> str:
    lines = [",".join(TABLE_COLUMNS)]
    for row in rows:
        lines.append(",".join(_csv_value(row[c]) for c in TABLE_COLUMNS))
    return "\n".join(lines) + "\n"


def _fmt(x: Any, digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return f"{x:.{digits}g}"


def _count(x: float) -> str:
    return "n/a" if not math.isfinite(x) else str(int(x))


def _deg(x: Any, digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return f"{math.degrees(x):.{digits}g}"


def table_markdown(rows: Sequence[dict[str, Any]]) -> str:
    lines = [
        "| controller | fidelity | rms_error rad (deg) | max_abs_error rad (deg) | mean_abs_u V "
        "| saturation_fraction | gap_fraction | diverged |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        diverged = "**true**" if r["diverged"] else "false"
        if r.get("error"):
            diverged += f" (error: {r['error']})"
        lines.append(
            f"| {r['controller']} | {r['fidelity']} | {_fmt(r['rms_error'])} ({_deg(r['rms_error'])}) "
            f"| {_fmt(r['max_abs_error'])} ({_deg(r['max_abs_error'])}) | {_fmt(r['mean_abs_u'])} "
            f"| {_fmt(r['saturation_fraction'])} | {_fmt(r['gap_fraction'])} | {diverged} |"
        )
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- findings


class _View:
    """Read access to the outcomes: NaN for what a diverged or failed run does not have."""

    def __init__(self, outcomes: dict[str, dict[str, Any]]) -> None:
        self.outcomes = outcomes

    def has(self, key: str | None) -> bool:
        o = self.outcomes.get(key) if key else None
        return o is not None and not o["error"]

    def diverged(self, key: str | None) -> bool:
        o = self.outcomes.get(key) if key else None
        return bool(o and (o.get("metrics") or {}).get("diverged"))

    def metric(self, key: str | None, name: str) -> float:
        o = self.outcomes.get(key) if key else None
        value = ((o or {}).get("metrics") or {}).get(name)
        return float(value) if isinstance(value, (int, float)) else math.nan

    def signal(self, key: str | None, name: str) -> float:
        o = self.outcomes.get(key) if key else None
        value = ((o or {}).get("signals") or {}).get(name)
        return float(value) if isinstance(value, (int, float)) else math.nan

    def rms_deg(self, key: str | None) -> float:
        """RMS error in degrees; +inf for a diverged run (worse than anything)."""
        if self.diverged(key):
            return math.inf
        return math.degrees(self.metric(key, "rms_error"))

    def max_deg(self, key: str | None, after_start: bool = False) -> float:
        """Max |error| in degrees (from START_S on if ``after_start``); +inf if diverged."""
        if self.diverged(key):
            return math.inf
        if after_start:
            return math.degrees(self.signal(key, "max_abs_error_after_start"))
        return math.degrees(self.metric(key, "max_abs_error"))

    def works(self, key: str | None) -> bool:
        """The thesis's "works" (sec. 4.3.1): no severe oscillation, an acceptable output."""
        return (
            self.has(key)
            and not self.diverged(key)
            and self.rms_deg(key) < ACCEPTABLE_RMS_DEG
            and self.signal(key, "knee_osc_rms_deg") < SEVERE_OSCILLATION_DEG
        )

    def summary(self, key: str | None) -> str:
        if not self.has(key):
            o = self.outcomes.get(key) if key else None
            return f"`{key}`: " + (f"failed ({o['error']})" if o else "not run")
        if self.diverged(key):
            return f"`{key}`: diverged at t = {self.metric(key, 'diverged_at'):.2f} s"
        return (
            f"`{key}`: rms {self.rms_deg(key):.2f} deg, max {self.max_deg(key):.1f} deg, "
            f"knee oscillation {_fmt(self.signal(key, 'knee_osc_rms_deg'))} deg, "
            f"mean |u| {self.metric(key, 'mean_abs_u'):.3f} V, saturated "
            f"{100 * self.metric(key, 'saturation_fraction'):.1f} %, "
            f"{_count(self.metric(key, 'gap_crossings'))} gap crossings"
        )


def _verdict(score: int, total: int) -> str:
    if score >= total:
        return "reproduced"
    return "partly reproduced" if score > 0 else "not reproduced"


def _f(x: float, digits: int = 3) -> str:
    if math.isinf(x):
        return "inf (diverged)"
    return _fmt(x, digits)


WORKS = (
    f"not diverged, rms error < {ACCEPTABLE_RMS_DEG:g} deg (10 % of the amplitude) and no severe "
    f"oscillation (RMS of the knee angle above {OSCILLATION_CUTOFF_HZ:g} Hz < "
    f"{SEVERE_OSCILLATION_DEG:g} deg)"
)
"""The "works" criterion in words."""


def finding_pid_friction(v: _View, friction_high: float) -> dict[str, str]:
    """Sec. 4.4.2: PID works where friction couples motor and load."""
    full, sand = "pid/full", "pid/sandwiched"
    none = "pid/full/mount_friction=0"
    high = f"pid/full/mount_friction={friction_high:g}"
    works_full = v.works(full)
    helps = v.rms_deg(none) >= FRICTION_EFFECT * v.rms_deg(full)
    helps_high = v.works(high) and v.rms_deg(none) >= FRICTION_EFFECT * v.rms_deg(high)
    score = int(works_full) + int(helps)
    verdict = _verdict(score, 2)
    if score == 0 and helps_high:
        verdict = "partly reproduced"
    p = _params()
    # Friction alone carries c0 / (1 - c1) of shank torque: its limit grows with the mesh load.
    carried = p.mount_friction / (1.0 - p.mount_friction_coefficient)
    slip = math.degrees(math.asin(min(1.0, carried / _gravity_torque(p))))
    measured = (
        f"{v.summary(full)}; without mount friction {v.summary(none)}; with {friction_high:g} N m "
        f"{v.summary(high)}; on the frictionless sandwiched model {v.summary(sand)}."
    )
    mechanism = []
    if not works_full and v.has(full):
        mechanism.append(
            f"With the default mount friction ({p.mount_friction:g} N m plus "
            f"{p.mount_friction_coefficient:g} of the mesh load) gravity "
            f"(m g l sin x) exceeds the friction beyond {slip:.1f} deg of knee angle, so over most of "
            "the 30 deg stroke the friction cannot hold the shank to the shaft and the 23 deg mount "
            "gap opens; Kp = 35 V/rad saturates the command at 1.6 deg of error and drives the motor "
            f"across the gap {_count(v.metric(full, 'gap_crossings'))} times (impacts up to "
            f"{_f(v.metric(full, 'max_impact_speed'))} rad/s; motor oscillation "
            f"{_fmt(v.signal(full, 'motor_osc_rms_deg'))} deg RMS above {OSCILLATION_CUTOFF_HZ:g} Hz), "
            f"saturated {100 * v.metric(full, 'saturation_fraction'):.0f} % of the time."
        )
    if v.has(high):
        ratio = v.rms_deg(none) / v.rms_deg(high)
        text = (
            f"With {friction_high:g} N m (= {COUPLING_MARGIN:g} m g l sin 30 deg, enough to carry the "
            f"hanging shank over the whole stroke) PID's rms error is {_f(v.rms_deg(high))} deg "
            f"against {_f(v.rms_deg(none))} deg without friction ({_f(ratio)}x lower; "
            f"{_count(v.metric(high, 'gap_crossings'))} gap crossings, knee oscillation "
            f"{_fmt(v.signal(high, 'knee_osc_rms_deg'))} deg, saturated "
            f"{100 * v.metric(high, 'saturation_fraction'):.0f} %)"
        )
        if helps_high:
            text += (
                ": friction coupling motor and load is what lets PID work, as the thesis argues."
            )
        elif ratio >= FRICTION_EFFECT:
            text += ": friction helps, but the run falls short of the 'works' criterion."
        else:
            text += ": friction does not rescue PID on this model."
        mechanism.append(text)
    if v.has(full) and v.has(none):
        mechanism.append(
            "Removing the default friction changes the error "
            f"{_f(v.rms_deg(none) / v.rms_deg(full))}x."
        )
    return {
        "id": "pid_friction",
        "claim": "PID works where friction couples motor and load (sec. 4.4.2, Fig. 4.12)",
        "criterion": (
            f"(a) PID on `full` works: {WORKS}; (b) setting mount_friction = 0 on `full` raises the "
            f"rms error at least {FRICTION_EFFECT:g}x. Reproduced: (a) and (b); partly: one of them, "
            f"or neither but the coupling-friction run (mount_friction = {friction_high:g} N m) "
            f"works and beats the frictionless one {FRICTION_EFFECT:g}x; not reproduced: otherwise."
        ),
        "measured": measured,
        "verdict": verdict,
        "mechanism": " ".join(mechanism) or "As the thesis says.",
    }


def finding_robust_vs_adaptive(v: _View) -> dict[str, str]:
    """Sec. 4.4.2 and 4.5: robust beats adaptive in error and in control effort."""
    wins, lines = 0, []
    for fidelity in ("full", "sandwiched"):
        r, a = f"robust/{fidelity}", f"adaptive/{fidelity}"
        r_rms, a_rms = v.rms_deg(r), v.rms_deg(a)
        r_u = math.inf if v.diverged(r) else v.metric(r, "mean_abs_u")
        a_u = math.inf if v.diverged(a) else v.metric(a, "mean_abs_u")
        e_win, u_win = r_rms < a_rms, r_u < a_u
        wins += int(e_win) + int(u_win)
        lines.append(
            f"`{fidelity}`: rms robust {_f(r_rms)} vs adaptive {_f(a_rms)} deg "
            f"({'robust' if e_win else 'adaptive'} better); mean |u| robust {_f(r_u)} vs adaptive "
            f"{_f(a_u)} V ({'robust' if u_win else 'adaptive'} lower); gap crossings robust "
            f"{_count(v.metric(r, 'gap_crossings'))}, adaptive {_count(v.metric(a, 'gap_crossings'))}; "
            "share of the run with an oscillating command robust "
            f"{_fmt(v.signal(r, 'u_osc_time_share'))}, adaptive {_fmt(v.signal(a, 'u_osc_time_share'))}"
        )
    mechanism = []
    if wins < 4:
        chatter = [
            fidelity
            for fidelity in ("full", "sandwiched")
            if v.signal(f"robust/{fidelity}", "u_osc_time_share")
            > v.signal(f"adaptive/{fidelity}", "u_osc_time_share")
        ]
        if chatter:
            mechanism.append(
                f"On {' and '.join(f'`{x}`' for x in chatter)} the robust command oscillates over "
                "more of the run than the adaptive one. The reconstructed robust law (controllers/"
                "robust.py) treats the backlash as a dead band of the command: it jumps between the "
                "branch offsets c_r + rho_cr = 0.21 V and c_l - rho_cl = -0.45 V (Table 4.4, read as "
                "volts) plus K/(m|r|) whenever S = e' + lambda e changes sign (smoothed only within "
                "its boundary layer). On the knee the gap is in position, not in volts, so each jump "
                "sends the motor back across the 26 deg gap: the motor rattles, the shank is pushed "
                "both ways, and near the hanging position, where gravity barely preloads either gap "
                "end, the knee stalls (Fig. 4.15); on `full` the knee falls short of the reference "
                f"by up to {_f(v.max_deg('robust/full'))} deg (Fig. 4.13). That costs both error "
                "and effort. The adaptive law's output is continuous in S (k_d S + k* sat(S/eps) around its plant "
                "inversion), so it crosses the gap once per gravity reversal and rattles only for a "
                "while after it (Fig. 4.16)."
            )
        mechanism.append(
            "The thesis's ranking came from the real joint and its own simulation; its offsets "
            "c_r, c_l and the unit they act in are not recoverable from the text, and the ranking "
            "here is that of the reconstructions."
        )
    return {
        "id": "robust_vs_adaptive",
        "claim": "Robust control beats adaptive control in tracking error and in control effort "
        "(sec. 4.4.2, 4.5)",
        "criterion": (
            "Four comparisons, on `full` and on `sandwiched`: robust's rms_error < adaptive's and "
            "robust's mean_abs_u < adaptive's (a diverged run loses). Reproduced: 4 of 4; partly: "
            "1-3; not reproduced: 0."
        ),
        "measured": f"{wins} of 4 comparisons favour robust. " + "; ".join(lines) + ".",
        "verdict": _verdict(wins, 4),
        "mechanism": " ".join(mechanism) or "As the thesis says.",
    }


def _jitters(v: _View, key: str) -> bool:
    motor, knee = v.signal(key, "motor_osc_rms_deg"), v.signal(key, "knee_osc_rms_deg")
    return motor >= JITTER_MOTOR_DEG and motor >= JITTER_RATIO * knee


def finding_neural_jitter(v: _View) -> dict[str, str]:
    """Sec. 4.4.1: the neural controller only made the motor jitter."""
    from knee_testbed.model import nominal_damping

    n, p = "neural/full", "pid/full"
    jitter = _jitters(v, n)
    fails = v.diverged(n) or (
        v.rms_deg(n) >= TRACKING_FAILURE * v.rms_deg(p) or v.rms_deg(n) >= ACCEPTABLE_RMS_DEG
    )
    verdict = _verdict(int(jitter) + int(fails), 2)
    params = _params()
    corner = 1.0 / (2 * math.pi * params.motor_time_constant)
    free_corner = nominal_damping(params) / params.motor_armature / (2 * math.pi)
    peak = v.signal(n, "u_peak_hz")

    def command(key: str) -> str:
        return (
            f"du RMS {_fmt(v.signal(key, 'du_rms'))} V per sample, reversals "
            f"{_fmt(v.signal(key, 'du_sign_change_fraction'))} of consecutive changes, "
            f"{_fmt(100 * v.signal(key, 'u_fast_share'))} % of its variance above "
            f"{FAST_FACTOR * corner:.1f} Hz, spectral peak {_fmt(v.signal(key, 'u_peak_hz'))} Hz"
        )

    def motion(key: str) -> str:
        return (
            f"motor {_fmt(v.signal(key, 'motor_osc_rms_deg'))} deg vs knee "
            f"{_fmt(v.signal(key, 'knee_osc_rms_deg'))} deg RMS above {OSCILLATION_CUTOFF_HZ:g} Hz"
        )

    others = [f for f in ("ideal", "sandwiched") if v.has(f"neural/{f}")]
    measured = (
        f"Neural on `full`: command {command(n)}; {motion(n)}; {v.summary(n)}. PID on `full`: "
        f"command {command(p)}; {motion(p)}; {v.summary(p)}. Neural with exact sensors: "
        + "; ".join(
            f"`{f}` {motion(f'neural/{f}')}, rms {_f(v.rms_deg(f'neural/{f}'))} deg" for f in others
        )
        + "."
    )
    mechanism = []
    if jitter and math.isfinite(peak):
        mechanism.append(
            f"The command cycles at {peak:.1f} Hz, {peak / corner:.0f}x the corner "
            f"1/(2 pi T) = {corner:.2f} Hz of motor plus leg (T = {params.motor_time_constant:g} s) "
            f"and {peak / free_corner:.1f}x that of the motor alone ({free_corner:.1f} Hz, its "
            "reflected rotor inertia against the same damping): the leg cannot follow, the unloaded "
            "motor does and swings back and forth inside the gap. This is the thesis's 'limited "
            "response time', in the sense that the loaded motor is too slow for the command."
        )
        exact = [f for f in others if _jitters(v, f"neural/{f}")]
        if exact:
            mechanism.append(
                f"The cycle also appears with exact sensors ({', '.join(f'`{f}`' for f in exact)}), "
                "so encoder quantisation is not its cause: it is the dynamic inversion's own loop "
                "through the gap (controllers/neural.py: while the motor crosses, the torque "
                "estimate stays near 0 and u winds up at the K_b + K_z3 Z_m = 50 1/s gain; the "
                "impact's spike in the estimate reverses u and sends the motor back)."
            )
        if _jitters(v, p):
            mechanism.append(
                "PID makes this model's motor rattle too (see the PID finding), unlike on the "
                "thesis's joint."
            )
    elif not jitter:
        mechanism.append(
            "The motor does not oscillate much more than the knee: no jitter in this sense on "
            "the simulated joint."
        )
    if not fails:
        mechanism.append("The neural law tracks acceptably on `full`, unlike on the real robot.")
    return {
        "id": "neural_jitter",
        "claim": "The neural-network controller only makes the motor jitter: its command changes "
        "faster than the motor (T = 0.2 s) can follow (sec. 4.4.1)",
        "criterion": (
            f"Jitter: on `full` the motor angle's RMS above {OSCILLATION_CUTOFF_HZ:g} Hz is at least "
            f"{JITTER_MOTOR_DEG:g} deg and at least {JITTER_RATIO:g}x the knee's (the motor moves, "
            f"the shank does not follow). Failure: the run diverges, or its rms error is at least "
            f"{TRACKING_FAILURE:g}x PID's or above {ACCEPTABLE_RMS_DEG:g} deg. Reproduced: jitter "
            "and failure; partly: one; not reproduced: neither. The command's roughness (du RMS, "
            "reversals, fast share) is reported against PID's."
        ),
        "measured": measured,
        "verdict": verdict,
        "mechanism": " ".join(mechanism) or "As the thesis says.",
    }


def finding_optimal(v: _View) -> dict[str, str]:
    """Sec. 4.3.5, Figs. 4.9-4.11: the optimal law is too sensitive to the gap estimate."""
    keys = [optimal_key(r) for r in GAP_RATIOS]
    k1, k105, k11 = keys
    tracks = v.works(k1)
    late = [v.max_deg(k, after_start=True) for k in keys]
    spike = late[1] >= SPIKE_RATIO * late[0]
    crossings = [v.metric(k, "gap_crossings") for k in keys]
    unstable = v.diverged(k11) or (
        v.rms_deg(k11) >= INSTABILITY_RATIO * v.rms_deg(k1)
        or crossings[2] >= INSTABILITY_RATIO * max(crossings[0], 1.0)
    )
    score = int(spike) + int(unstable)
    verdict = "not reproduced" if not tracks else _verdict(score, 2)
    lines = [
        f"C/c = {r:g}: {v.summary(k)}, max |error| after {START_S:g} s {_f(m)} deg"
        for r, k, m in zip(GAP_RATIOS, keys, late, strict=True)
    ]
    mechanism = []
    if tracks:
        mechanism.append(
            f"With C = c the traversal lands softly: {_count(crossings[0])} gap crossings in the run, "
            "one per reversal of the desired torque."
        )
    if v.has(k105) and not v.diverged(k105):
        mechanism.append(
            f"With C = 1.05 c the plan's far side lies {0.05 * _params().total_gap_deg / 2:.2f} deg "
            "beyond the real gap end: the motor meets the shank before the plan has braked (an "
            f"impact, up to {_f(v.metric(k105, 'max_impact_speed'))} rad/s), stalls against it, and "
            "re-plans towards a target it cannot reach until the open-loop final approach ends the "
            f"chase: {_count(crossings[1])} crossings, the largest error after the start-up "
            f"{_f(late[1])} deg against {_f(late[0])} deg at C = c"
            + (" (a spike)." if spike else " (no big spike on this model).")
        )
    if v.has(k11):
        if v.diverged(k11):
            mechanism.append(f"With C = 1.1 c the loop diverges ({v.summary(k11)}).")
        else:
            mechanism.append(
                f"With C = 1.1 c the chase sustains itself: {_count(crossings[2])} gap crossings, the "
                f"knee oscillating ({_fmt(v.signal(k11, 'knee_osc_rms_deg'))} deg RMS above "
                f"{OSCILLATION_CUTOFF_HZ:g} Hz) and overshooting; the contact mode's feedback "
                "recovers between reversals, so it oscillates rather than diverges"
                + (": the thesis's instability, as a limit cycle." if unstable else ".")
            )
    mechanism.append(
        "How large the effect of a given C/c is depends on the reconstructed law's open-loop "
        f"final approach (`final_approach` = {_fmt(_gain('optimal', 'final_approach'))} s) and the "
        "contact damping (20 N m s/rad, an assumption); the thesis's c = 1 with Table 3.1's motor "
        f"is another system than this knee (c = {_params().total_gap_deg / 2:.1f} deg)."
    )
    return {
        "id": "optimal_sensitivity",
        "claim": "The optimal gap-traversal controller is too sensitive to the gap estimate: "
        "C/c = 1 tracks, 1.05 gives a big spike, 1.1 is unstable (sec. 4.3.5, Figs. 4.9-4.11)",
        "criterion": (
            f"On `{OPTIMAL_FIDELITY}`: C/c = 1 works ({WORKS}); spike: the max |error| after the "
            f"common start-up (t >= {START_S:g} s) at 1.05 is at least {SPIKE_RATIO:g}x that at 1; "
            "instability at 1.1: diverged, or rms error or gap crossings at least "
            f"{INSTABILITY_RATIO:g}x those at 1. Reproduced: tracking, spike and instability; "
            "partly: tracking and one of the two; not reproduced: otherwise."
        ),
        "measured": "; ".join(lines) + ".",
        "verdict": verdict,
        "mechanism": " ".join(mechanism),
    }


def finding_zero_crossing_oscillation(v: _View) -> dict[str, str]:
    """Sec. 4.4.2, Figs. 4.15-4.16: on the sandwiched model both laws oscillate at zero, adaptive more."""
    r, a = "robust/sandwiched", "adaptive/sandwiched"
    r_osc, a_osc = v.signal(r, "knee_osc_rms_zero_deg"), v.signal(a, "knee_osc_rms_zero_deg")
    present = r_osc >= VAGUE_OSCILLATION_DEG and a_osc >= VAGUE_OSCILLATION_DEG
    worse = a_osc > r_osc
    verdict = _verdict(int(present) + int(worse), 2)
    measured = (
        f"RMS of the knee angle above {OSCILLATION_CUTOFF_HZ:g} Hz where |knee| < {ZERO_BAND_DEG:g} "
        f"deg: robust {_fmt(r_osc)} deg, adaptive {_fmt(a_osc)} deg (over the whole run: robust "
        f"{_fmt(v.signal(r, 'knee_osc_rms_deg'))}, adaptive {_fmt(v.signal(a, 'knee_osc_rms_deg'))} "
        f"deg). Share of {OSCILLATION_WINDOW_S:g} s windows whose command oscillates (RMS above "
        f"{OSCILLATION_CUTOFF_HZ:g} Hz > {OSCILLATION_COMMAND_V:g} V): robust "
        f"{_fmt(v.signal(r, 'u_osc_time_share'))}, adaptive {_fmt(v.signal(a, 'u_osc_time_share'))}; "
        "share of that oscillation's energy while u < 0: robust "
        f"{_fmt(v.signal(r, 'u_osc_negative_share'))}, adaptive "
        f"{_fmt(v.signal(a, 'u_osc_negative_share'))} (the thesis: robust's command oscillates "
        "mostly in its negative part, adaptive's over the whole period)."
    )
    mechanism = []
    if present:
        mechanism.append(
            "Both laws oscillate near zero on a model without friction or compliance, as in the "
            "thesis's simulation: the mismatch between the static backlash the laws assume and "
            "the sandwiched gap is enough."
        )
    else:
        mechanism.append("At least one law shows no oscillation near zero on this model.")
    if not worse:
        mechanism.append(
            "But here the robust law oscillates more: its command switches across the dead band it "
            "assumes whenever S changes sign, so near the hanging position (little gravity preload) "
            "the motor crosses the gap back and forth (see the robust-vs-adaptive finding)."
        )
    return {
        "id": "zero_crossing_oscillation",
        "claim": "On the sandwiched model (no friction, no compliance) robust and adaptive control "
        "show vague oscillations when the output crosses zero, the adaptive one worse "
        "(sec. 4.4.2, Figs. 4.15-4.16)",
        "criterion": (
            f"Present: both laws' knee angle, high-passed at {OSCILLATION_CUTOFF_HZ:g} Hz, has an RMS "
            f"of at least {VAGUE_OSCILLATION_DEG:g} deg where |knee| < {ZERO_BAND_DEG:g} deg; worse: "
            "adaptive's above robust's. Reproduced: both; partly: one; not reproduced: neither."
        ),
        "measured": measured,
        "verdict": verdict,
        "mechanism": " ".join(mechanism),
    }


def _params():
    from knee_testbed.params import KneeParams

    return KneeParams()


def _gravity_torque(p) -> float:
    return p.shank_mass * p.gravity * p.leg_length


def _gain(law: str, *names: str) -> float | None:
    import controllers

    cls = controllers.REGISTRY.get(law)
    if cls is None:
        return None
    for name in names:
        if name in cls.GAINS:
            return float(cls.GAINS[name].default)
    return None


def build_findings(outcomes: dict[str, dict[str, Any]]) -> list[dict[str, str]]:
    """The thesis's conclusions, each with its criterion, numbers, verdict and mechanism."""
    import controllers

    v = _View(outcomes)
    findings = []
    if "pid" in controllers.REGISTRY:
        findings.append(finding_pid_friction(v, round(coupling_friction(), 2)))
    if {"robust", "adaptive"} <= set(controllers.REGISTRY):
        findings.append(finding_robust_vs_adaptive(v))
        findings.append(finding_zero_crossing_oscillation(v))
    if {"neural", "pid"} <= set(controllers.REGISTRY):
        findings.append(finding_neural_jitter(v))
    if gap_gain_name() is not None:
        findings.append(finding_optimal(v))
    return findings


def anomalies(outcomes: dict[str, dict[str, Any]]) -> list[str]:
    """Runs that diverged, failed, or saturated at least 90 % of the time."""
    notes = []
    for key, o in outcomes.items():
        m = o.get("metrics") or {}
        if o["error"]:
            notes.append(f"`{key}` raised {o['error']}")
        elif m.get("diverged"):
            notes.append(
                f"`{key}` diverged at t = {m['diverged_at']:.2f} s ({m.get('divergence')})"
            )
        elif (m.get("saturation_fraction") or 0.0) >= 0.9:
            notes.append(
                f"`{key}` saturated {100 * m['saturation_fraction']:.1f} % of the time "
                f"(rms {_deg(m['rms_error'])} deg)"
            )
    return notes


LAW_NOTES: dict[str, str] = {
    "df_compensator": "a chapter-3 law, never run on the knee by the thesis: its published P and Q "
    "cross over near 3.3 krad/s, beyond the 3.1 krad/s Nyquist frequency of 1 kHz, and G^-1 of "
    "the slow knee motor asks for volts it does not have (its docstring)",
    "inverse": "not in the thesis's experiment; its classical branch rule (branch_by_load = 0, "
    "the default) puts the motor on the wrong side of the gap while gravity swings the shank "
    "towards hanging (its docstring); the run with branch_by_load = 1 below tests that remedy",
    "inverse_adaptive": "the adaptive variant of `inverse`, with the same branch rule",
    "neural": "the dynamic inversion's cycle through the gap (its docstring; the jitter finding)",
    "robust": "its command jumps across the dead band it assumes whenever S changes sign (the "
    "robust-vs-adaptive finding)",
}
"""Where a law's own docstring (or a finding) explains a failure; cited, not measured."""


def _law(key: str) -> str:
    return key.split("/")[0]


def findings_markdown(
    findings: Sequence[dict[str, str]],
    rows: Sequence[dict[str, Any]],
    outcomes: dict[str, dict[str, Any]],
    config: dict[str, Any],
) -> str:
    p = _params()
    half_gap = p.total_gap_deg / 2
    lines = [
        "# Thesis chapter 4 on the simulated NUSBIP-I knee",
        "",
        f"Every registered law on {config['duration']:g} s of `{TASK}` (30 deg, 60 s period), seed "
        f"{SEED}, each with its default gains (Table 4.4's where the thesis gives them), at the "
        "three fidelity levels: `ideal` (static backlash, one rigid gap), `sandwiched` (motor and "
        "load dynamics, one spring-damper gap of the total width, no friction: the thesis's "
        "Figs. 4.9-4.11 and 4.15-4.16), `full` (three gaps, dry friction, shank compliance, "
        "quantised encoders, mesh-gap drift). The optimal law's gap estimate is swept on "
        f"`{OPTIMAL_FIDELITY}`, where the true half gap is c = {half_gap:.2f} deg (the total of the "
        "three stages). Thresholds and criteria are fixed in `knee_testbed/thesis_ch4.py`; "
        "the verdicts follow from them.",
        "",
        "## Findings",
        "",
        "| # | the thesis | the testbed | verdict |",
        "| --- | --- | --- | --- |",
    ]
    for i, f in enumerate(findings, 1):
        measured = f["measured"].replace("|", "\\|")
        lines.append(f"| {i} | {f['claim']} | {measured} | **{f['verdict']}** |")
    lines.append("")
    for i, f in enumerate(findings, 1):
        lines += [
            f"### {i}. {f['claim']}",
            "",
            f"- Verdict: **{f['verdict']}**",
            f"- Criterion: {f['criterion']}",
            f"- Measured: {f['measured']}",
            f"- Mechanism: {f['mechanism']}",
            "",
        ]
    lines += ["## Table 4.4 in simulation", "", table_markdown(rows)]
    notes = anomalies(outcomes)
    lines += ["## Diverged, failed or saturated runs", ""]
    if notes:
        for note in notes:
            name = _law(note.split("`")[1])
            extra = f": {LAW_NOTES[name]}" if name in LAW_NOTES else ""
            lines.append(f"- {note}{extra}")
    else:
        lines.append("- none")
    v = _View(outcomes)
    lines += ["", f"## Laws that do not work on the `ideal` model ({WORKS})", ""]
    failing = [r["controller"] for r in rows if r["fidelity"] == "ideal"]
    failing = [name for name in failing if not v.works(f"{name}/ideal")]
    for name in failing:
        extra = f" ({LAW_NOTES[name]})" if name in LAW_NOTES else ""
        lines.append(f"- {v.summary(f'{name}/ideal')}{extra}")
    for key in outcomes:
        if key.count("/") >= 2 and key.split("/")[1] == "ideal":
            lines.append(f"- variant: {v.summary(key)}")
    if not failing:
        lines.append("- none")
    lines += [
        "",
        "## Figures",
        "",
        "fig4_9.png-fig4_11.png (optimal, C/c = 1, 1.05, 1.1), fig4_12.png-fig4_14.png (PID, "
        "robust, adaptive on `full`), fig4_15.png-fig4_16.png (robust, adaptive on `sandwiched`, "
        "with their commands), neural_jitter.png (the neural command and the motor's response on "
        "`full`, against PID's command).",
        "",
    ]
    return "\n".join(lines)


# ------------------------------------------------------------------------------ output


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--out", default=str(DEFAULT_OUT), help=f"output folder (default {DEFAULT_OUT})"
    )
    parser.add_argument(
        "--duration",
        type=positive_number(float, "--duration", at_least=0.1),
        default=DEFAULT_DURATION,
        help=f"seconds of track_sine per run (default {DEFAULT_DURATION:g}, as the thesis)",
    )
    parser.add_argument(
        "--workers",
        type=positive_number(int, "--workers"),
        default=min(2, os.cpu_count() or 1),
        help="simulation processes (default 2)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress lines")


def run(args: argparse.Namespace) -> int:
    from knee_testbed.experiment import package_versions, resolve_duration, source_revision

    duration = resolve_duration(TASK, args.duration)
    specs = run_list(duration)
    final = check_out(args.out)

    def report(line: str) -> None:
        if not args.quiet:
            print(f"thesis ch4: {line}", file=sys.stderr, flush=True)

    with staged_folder(final) as tmp:
        started = time.perf_counter()
        report(f"{len(specs)} runs of {duration:g} s on {args.workers} worker(s)")
        outcomes = run_all(specs, args.workers, report)
        runs_wall = time.perf_counter() - started
        fs = _params().control_rate
        rows = table_rows(outcomes)
        figures = write_figures(tmp, outcomes, fs)
        findings = build_findings(outcomes)
        config = {
            "kind": KIND,
            "task": TASK,
            "duration": duration,
            "seed": SEED,
            "fidelities": list(FIDELITIES),
            "optimal_fidelity": OPTIMAL_FIDELITY,
            "gap_ratios": list(GAP_RATIOS),
            "workers": args.workers,
            "runs": [
                {
                    "key": s.key,
                    "controller": s.controller,
                    "fidelity": s.fidelity,
                    "gains": dict(s.gains),
                    "params": dict(s.params),
                }
                for s in specs
            ],
            "figures": figures,
            "versions": package_versions(),
            "source": source_revision(),
            "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "wall_time_runs": runs_wall,
        }
        metrics = {
            "runs": {key: {k: o.get(k) for k in o if k != "series"} for key, o in outcomes.items()},
            "findings": findings,
        }
        (tmp / "table.csv").write_text(table_csv(rows))
        (tmp / "table.md").write_text(table_markdown(rows))
        (tmp / "findings.md").write_text(findings_markdown(findings, rows, outcomes, config))
        config["wall_time_total"] = time.perf_counter() - started
        write_json(tmp / "metrics.json", metrics)
        write_json(tmp / "config.json", config)
    for f in findings:
        report(f"{f['verdict']}: {f['claim']}")
    failed = [key for key, o in outcomes.items() if o["error"]]
    if failed:
        print(
            f"thesis ch4: {len(failed)} run(s) raised errors: {', '.join(failed)}", file=sys.stderr
        )
    print(f"thesis ch4: wrote {final} in {time.perf_counter() - started:.0f} s")
    return 1 if failed else 0
