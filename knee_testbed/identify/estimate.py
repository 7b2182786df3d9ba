"""The result of a gap identification, and the signal helpers the estimators share.

Both estimators reduce a log to contact phases (stretches of samples in contact with
one end of the dead zone) and, for each phase, an estimate of where that end lies at
zero load. The total gap is the distance between the two ends. Each phase gives one
width (its end against the other end), which makes the estimate a time series: the
mesh gap of the ``full`` model drifts during a run.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from scipy.ndimage import maximum_filter1d, minimum_filter1d
from scipy.signal import savgol_filter

from knee_testbed.errors import InvalidInputError
from knee_testbed.model import nominal_damping
from knee_testbed.params import KneeParams

SERIES_STEP = 0.1
"""Sampling period of the estimate's time series, s."""

SERIES_SMOOTHING = 1.0
"""Standard deviation of the Gaussian kernel that smooths the time series, s."""

DRIFT_KNOT_S = 5.0
DRIFT_DEGREE_MAX = 12
"""The smooth drift term of the strikes' fits: a Legendre polynomial in time of one degree
per DRIFT_KNOT_S of log, at most DRIFT_DEGREE_MAX (the drift's correlation time on
``full`` is 40 s)."""

MIN_CROSSINGS = 2
"""Gap crossings a log must contain (contact phases at alternating ends, less one)."""


@dataclasses.dataclass(frozen=True)
class GapEstimate:
    """An identified total dead-zone width, degrees, and how it was obtained.

    ``total_gap_deg`` is the distance between the two zero-load ends fitted to all the
    contact samples; ``gap_deg`` the width over time (sampled at ``t``, s), and
    ``total_gap_std_deg`` the standard deviation of the per-phase widths (drift and
    estimation noise together). ``ends_deg`` are the zero-load ends (lower, upper) in the
    estimator's coordinate (motor minus knee, or motor angle at which the knee hangs
    level). ``samples_used`` counts the log samples the fit kept.
    """

    total_gap_deg: float
    total_gap_std_deg: float
    method: str
    samples_used: int
    crossings: int
    ends_deg: tuple[float, float]
    t: np.ndarray
    gap_deg: np.ndarray
    psi: np.ndarray | None = None
    """Motor minus knee angle (rad, per log sample) the ends are measured in, where the
    estimate reconstructed it rather than read it (motor-only strikes)."""
    true_gap_deg: float | None = None
    """The simulator's mean total gap over the log (deg), where the log recorded the gap
    ends in force (a simulated run's ``gap_low``, ``gap_high``); None otherwise."""

    def summary(self) -> str:
        """One line for a terminal."""
        return (
            f"total gap {self.total_gap_deg:.3f} ± {self.total_gap_std_deg:.3f} deg"
            f" ({self.method}, {self.crossings} crossings, {self.samples_used} samples)"
        )

    def to_json(self) -> dict[str, Any]:
        return {
            "total_gap_deg": self.total_gap_deg,
            "total_gap_std_deg": self.total_gap_std_deg,
            "method": self.method,
            "samples_used": self.samples_used,
            "crossings": self.crossings,
            "ends_deg": list(self.ends_deg),
            "series": {"t": self.t.tolist(), "total_gap_deg": self.gap_deg.tolist()},
        }


def sample_period(t: np.ndarray) -> float:
    """The log's (uniform) sample period, s; ValueError if t does not increase."""
    steps = np.diff(t)
    if len(t) < 3 or not np.all(steps > 0):
        raise InvalidInputError(
            "the log needs at least 3 samples at increasing times", argument="t"
        )
    return float(np.median(steps))


def derivatives(x: np.ndarray, h: float, window_s: float) -> tuple[np.ndarray, np.ndarray]:
    """First and second derivative of a quantised signal (Savitzky-Golay, quadratic)."""
    window = max(5, int(round(window_s / h)) | 1)
    if window > len(x):
        window = len(x) if len(x) % 2 else len(x) - 1
    rate = savgol_filter(x, window, 2, deriv=1, delta=h, mode="interp")
    acceleration = savgol_filter(x, window, 2, deriv=2, delta=h, mode="interp")
    return rate, acceleration


def load_torque(
    u: np.ndarray, rate: np.ndarray, acceleration: np.ndarray, params: KneeParams
) -> np.ndarray:
    """r = K u - D theta_m' - J_m theta_m'', N m, with the nominal drive of ``params``:
    the torque the motor passes on to the rest of the chain."""
    # J_m: the reflected rotor; the rotor's and gearhead shaft's own inertia add 4e-6.
    return (
        params.torque_at_1v * u
        - nominal_damping(params) * rate
        - params.motor_armature * acceleration
    )


def drive_acceleration(
    t: np.ndarray, u: np.ndarray, motor: np.ndarray, params: KneeParams
) -> np.ndarray:
    """(K u - D theta_m') / J_m over each sample interval, rad/s^2: the acceleration the
    command (V, applied from each sample on) and the motor's damping give the free motor,
    with the motor encoder's mean rate over the interval."""
    rate = interval_rates(t, motor)
    return load_torque(u, rate, np.zeros_like(rate), params) / params.motor_armature


def interval_rates(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """x's mean rate over each sample interval [t_k, t_k+1), the last one repeated."""
    rate = np.diff(x) / np.diff(t)
    return np.r_[rate, rate[-1]]


def rolling_span(x: np.ndarray, width: int) -> np.ndarray:
    """Peak-to-peak of x over a centred window of ``width`` samples."""
    return maximum_filter1d(x, width, mode="nearest") - minimum_filter1d(x, width, mode="nearest")


def phases(side: np.ndarray) -> list[tuple[int, int, int]]:
    """Contact phases (start, stop, side) from per-sample sides (-1, +1; 0 = unused).

    Used samples at one end, with no used sample at the other end between them, are one
    phase (a pause in the contact is no crossing).
    """
    out: list[list[int]] = []
    for index in np.flatnonzero(side):
        s = int(side[index])
        if out and out[-1][2] == s:
            out[-1][1] = int(index) + 1
        else:
            out.append([int(index), int(index) + 1, s])
    return [(a, b, s) for a, b, s in out]


def robust_lstsq(rows: np.ndarray, y: np.ndarray, floor: float) -> tuple[np.ndarray, np.ndarray]:
    """Least squares that drops outliers (4 robust sigmas, at least ``floor``) twice.

    Returns the coefficients and the mask of the samples kept.
    """
    keep = np.ones(len(y), dtype=bool)
    coefficients = np.zeros(rows.shape[1])
    for _ in range(3):
        coefficients = np.linalg.lstsq(rows[keep], y[keep], rcond=None)[0]
        residual = y - rows @ coefficients
        sigma = 1.4826 * float(np.median(np.abs(residual[keep])))
        keep = np.abs(residual) <= max(4.0 * sigma, floor)
    return coefficients, keep


def drift_basis(times: np.ndarray) -> np.ndarray:
    """Columns of a smooth function of time without its constant (DRIFT_KNOT_S)."""
    span = max(float(np.ptp(times)), 1e-9)
    degree = int(min(DRIFT_DEGREE_MAX, math.ceil(span / DRIFT_KNOT_S)))
    scaled = 2 * (times - times.min()) / span - 1
    return np.polynomial.legendre.legvander(scaled, degree)[:, 1:]


def count_crossings(sides: list[int]) -> int:
    """Gap crossings in a sequence of contact sides (+1, -1): changes of side."""
    return sum(1 for a, b in zip(sides, sides[1:], strict=False) if a != b)


def require_crossings(sides: list[int], what: str) -> int:
    """Number of gap crossings in a sequence of phase sides; ValueError below MIN_CROSSINGS."""
    crossings = count_crossings(sides)
    if crossings < MIN_CROSSINGS:
        raise InvalidInputError(
            f"the run never crosses the gap twice (found {crossings} crossing"
            f"{'s' if crossings != 1 else ''} between contact phases; need {MIN_CROSSINGS})",
            argument=what,
        )
    return crossings


def width_series(
    t: np.ndarray, sample_t: np.ndarray, sample_width: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """A smooth time series (SERIES_STEP, SERIES_SMOOTHING) of scattered width samples.

    Samples are reduced to one median per SERIES_STEP bin; the series is the Gaussian
    kernel average of those medians, so it holds the last estimate across stretches
    without contact (the crossings) and interpolates between them.
    """
    grid = np.arange(t[0], t[-1] + 0.5 * SERIES_STEP, SERIES_STEP)
    bins = np.clip(((sample_t - t[0]) / SERIES_STEP).astype(int), 0, len(grid) - 1)
    order = np.argsort(bins, kind="stable")
    bins, values = bins[order], sample_width[order]
    starts = np.flatnonzero(np.r_[True, np.diff(bins) > 0])
    centres = grid[bins[starts]]
    medians = np.array([np.median(chunk) for chunk in np.split(values, starts[1:])])
    weights = np.exp(-0.5 * ((grid[:, None] - centres[None, :]) / SERIES_SMOOTHING) ** 2)
    near = weights.sum(axis=1)
    series = np.empty(len(grid))
    covered = near > 1e-6
    series[covered] = weights[covered] @ medians / near[covered]
    # Far from every contact phase (> ~5 sigma): the nearest phase's value.
    for index in np.flatnonzero(~covered):
        series[index] = medians[int(np.argmin(np.abs(centres - grid[index])))]
    return grid, series


def summarise(
    method: str,
    t: np.ndarray,
    sample_t: np.ndarray,
    sample_width: np.ndarray,
    phase_widths: list[float],
    ends: tuple[float, float],
    samples_used: int,
    crossings: int,
) -> GapEstimate:
    """The GapEstimate of width samples (rad) and per-phase widths (rad)."""
    if len(sample_t) == 0:
        raise InvalidInputError(
            f"no contact phase usable for the {method} estimate", argument="log"
        )
    grid, series = width_series(t, sample_t, sample_width)
    spread = float(np.std(phase_widths)) if len(phase_widths) > 1 else 0.0
    return GapEstimate(
        total_gap_deg=math.degrees(ends[1] - ends[0]),
        total_gap_std_deg=math.degrees(spread),
        method=method,
        samples_used=int(samples_used),
        crossings=int(crossings),
        ends_deg=(math.degrees(ends[0]), math.degrees(ends[1])),
        t=grid,
        gap_deg=np.degrees(series),
    )
