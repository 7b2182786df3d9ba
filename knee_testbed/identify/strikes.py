"""Gap ends from strikes: psi's sharp reversals at the ends, fitted with an impact model.

A limit cycle drives the two sides across the gap and back without resting at an end:
psi = motor - knee encoder runs into an end, the contact decelerates it within a few
milliseconds (4 ms on ``sandwiched``, about 20 ms on ``full``, where the shank's flex is in
series) and it leaves. Its extreme lies past the end by the contact's deflection (up to
1.7 deg on ``full`` for the PID limit cycle), so the extremes overstate the gap. Relative
to an end c, with y = s (psi - c) (s = +1 at the upper end), the two sides move as one
relative coordinate:

    y'' = a0 + a1 (t - t0) - k y - clip(d y', -k y, k y)    for y > 0 (in contact)
    y'' = a0 + a1 (t - t0)                                  for y <= 0

the ElastoBacklash law of the model's elastic gap ends (``knee_testbed.backlash``) per
unit reduced inertia (k = K / mu, d = D / mu), and a0 + a1 (t - t0) the relative
acceleration the drive and gravity give the free sides, taken as linear over the tens of
milliseconds of a strike. The force is zero at y = 0, so c is where the end lies at zero
load: what the resting contacts measure. The model is integrated at a tenth of the log's
sample period and fitted by least squares to the samples around each apex (c, the state
at the window's start, a0, a1, and first k and d too).

Not every turning point near an end is a strike: the motor turns round inside the gap,
friction stops the shank. A candidate counts as a strike when the impact model fits it
``STRIKE_EVIDENCE`` times better than a smooth cubic in time and puts at least two samples
in contact. k and d are first fitted per strike, then fixed at each end's median and
the ends refitted (fewer free parameters, less scatter).

Rigid gap ends (``ideal``: MuJoCo limits, a stop within a fraction of a millisecond)
deflect by a hundredth of a degree: there the end is the apex itself. The elastic model
does not describe such a stop (it put the ends of ``ideal`` 0.3-0.5 deg inside); it
still decides which turning points are strikes. A Kelvin-Voigt law (damping from the
first contact) and a plastic stop were tried as alternatives chosen by the residual: on
``full`` they fitted some ends better with the end 0.7-0.8 deg off, so the law is not
chosen from the data but from the kind of gap end (``rigid``).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.ndimage import maximum_filter1d
from scipy.optimize import least_squares

APEX_ORDER_S = 0.01
"""A candidate apex is the largest s psi within this many seconds either side."""

CANDIDATE_BAND = 0.25
"""Candidates lie within this fraction of psi's range of the extreme at their end."""

STRIKE_EVIDENCE = 2.0
"""RMS residual of a smooth cubic over that of the impact model for a strike."""

SUBSTEPS = 10
"""Integration steps of the impact model per log sample."""

WINDOW_PERIODS = 1.0
"""Window either side of the apex: this many contact durations pi / sqrt(k) plus FREE_S."""

FREE_S = 0.008
"""Free flight either side of the contact in each window, s."""

MAX_STRIKES = 60
"""Strikes fitted per end, spread evenly over the log (about 0.05 s per fit: 3-6 s for a 20 s limit-cycle log)."""

GLOBAL_STRIKES = 12
"""Strikes per end whose free k and d set the medians the final fits use."""

STIFFNESS_BOUNDS = (1e2, 1e8)
"""Bounds of k (1/s^2); the upper keeps k (dt / SUBSTEPS)^2 well below 4 at 1 kHz."""


@dataclasses.dataclass(frozen=True)
class Strike:
    """One fitted strike: time of the apex (s), end (+1 upper, -1 lower), the end's
    position c in psi (rad), the samples fitted, and the fit's RMS residual (rad)."""

    t: float
    side: int
    end: float
    samples: int
    rms: float


def find_strikes(t: np.ndarray, psi: np.ndarray, *, rigid: bool = False) -> list[Strike]:
    """The strikes of a log at either end (module docstring), in time order.

    ``rigid``: the gap ends are rigid stops, and each strike's end is its apex.
    """
    h = float(np.median(np.diff(t)))
    strikes: list[Strike] = []
    top, bottom = np.quantile(psi, [0.999, 0.001])
    band = CANDIDATE_BAND * (top - bottom)
    if band <= 0:
        return strikes
    for side, extreme in ((1, top), (-1, -bottom)):
        y = side * psi
        order = max(2, int(round(APEX_ORDER_S / h)))
        apex = np.flatnonzero(
            (y == maximum_filter1d(y, 2 * order + 1, mode="nearest")) & (y >= extreme - band)
        )
        apex = apex[(apex > 2 * order) & (apex < len(y) - 2 * order)]
        if len(apex) == 0:
            continue
        apex = apex[np.r_[True, np.diff(apex) > order]]
        guess = _stiffness_guess(y, apex, h)
        first = [_fit(t, y, i, h, guess) for i in _spread(apex, GLOBAL_STRIKES)]
        good = [fit for fit in first if fit is not None and _is_strike(fit)]
        if not good:
            continue
        contact = (_log_median([f.k for f in good]), _log_median([f.d for f in good]))
        for i in _spread(apex, MAX_STRIKES):
            fit = _fit(t, y, i, h, contact[0], fixed=contact)
            if fit is not None and _is_strike(fit):
                end = float(y[i]) if rigid else fit.end
                strikes.append(Strike(float(t[i]), side, side * end, fit.samples, fit.rms))
    strikes.sort(key=lambda strike: strike.t)
    return strikes


@dataclasses.dataclass(frozen=True)
class _Fit:
    end: float
    rms: float
    cubic_rms: float
    k: float
    d: float
    in_contact: int
    samples: int


def _log_median(values: list[float]) -> float:
    return float(np.exp(np.median(np.log(values))))


def _spread(index: np.ndarray, count: int) -> np.ndarray:
    """At most ``count`` entries of ``index``, evenly spread."""
    if len(index) <= count:
        return index
    return index[np.round(np.linspace(0, len(index) - 1, count)).astype(int)]


def _stiffness_guess(y: np.ndarray, apex: np.ndarray, h: float) -> float:
    """k from the apexes' curvature: y'' ~ -v omega at the apex of a strike at speed v."""
    span = max(2, int(round(0.004 / h)))
    rates, curvatures = [], []
    for i in apex[:50]:
        rates.append(abs(y[i] - y[i - span]) / (span * h))
        curvatures.append(abs(y[i + 1] - 2 * y[i] + y[i - 1]) / h**2)
    omega = np.median(curvatures) / max(np.median(rates), 1e-6)
    return float(np.clip(omega**2, *STIFFNESS_BOUNDS))


def _simulate(
    times: np.ndarray, y0: float, v0: float, a0: float, a1: float, k: float, d: float
) -> np.ndarray:
    """y at ``times`` (from times[0]) of the impact model (module docstring),
    semi-implicit Euler at a SUBSTEPS-th of the sample period."""
    dt = (times[1] - times[0]) / SUBSTEPS
    steps = int(math.ceil((times[-1] - times[0]) / dt)) + 1
    out = np.empty(steps + 1)
    y, v = y0, v0
    out[0] = y
    for n in range(steps):
        a = a0 + a1 * n * dt
        if y > 0.0:
            spring = k * y
            a -= spring + min(max(d * v, -spring), spring)
        v += a * dt
        y += v * dt
        out[n + 1] = y
    return np.interp(times, times[0] + dt * np.arange(steps + 1), out)


def _fit(
    t: np.ndarray,
    y: np.ndarray,
    apex: int,
    h: float,
    k_guess: float,
    fixed: tuple[float, float] | None = None,
) -> _Fit | None:
    """The impact model fitted around ``apex`` (k and d free unless ``fixed``), or None
    if the window leaves the log or the fit fails."""
    half = int(math.ceil((WINDOW_PERIODS * math.pi / math.sqrt(k_guess) + FREE_S) / h))
    lo, hi = apex - half, apex + half + 1
    if lo < 0 or hi > len(y):
        return None
    tt, yy = t[lo:hi] - t[lo], y[lo:hi]
    cubic = np.polynomial.polynomial.polyfit(tt, yy, 3)
    cubic_rms = float(np.sqrt(np.mean((np.polynomial.polynomial.polyval(tt, cubic) - yy) ** 2)))
    rate0 = (yy[2] - yy[0]) / (2 * h)
    omega = math.sqrt(k_guess)
    # Start with the end half the undamped penetration v / omega below the apex.
    x0 = [float(yy.max()) - max(abs(rate0), 1e-3) / omega / 2, 0.0, rate0, 0.0, 0.0]
    scale = [1e-3, 1e-3, 1.0, 100.0, 1e4]
    bounds: tuple = (-np.inf, np.inf)
    if fixed is None:
        x0 += [math.log(k_guess), math.log(0.3 * omega)]
        scale += [1.0, 1.0]
        bounds = (
            [-np.inf] * 5 + [math.log(STIFFNESS_BOUNDS[0]), math.log(1e-3)],
            [np.inf] * 5 + [math.log(STIFFNESS_BOUNDS[1]), math.log(1e5)],
        )

    def contact(p: np.ndarray) -> tuple[float, float]:
        return fixed if fixed is not None else (math.exp(p[5]), math.exp(p[6]))

    def residual(p: np.ndarray) -> np.ndarray:
        return _simulate(tt, yy[0] - p[0] + p[1], p[2], p[3], p[4], *contact(p)) + p[0] - yy

    try:
        solution = least_squares(residual, x0, x_scale=scale, bounds=bounds, max_nfev=400)
    except ValueError:
        return None
    end = float(solution.x[0])
    return _Fit(
        end=end,
        rms=float(np.sqrt(np.mean(solution.fun**2))),
        cubic_rms=cubic_rms,
        k=contact(solution.x)[0],
        d=contact(solution.x)[1],
        in_contact=int(np.sum(yy > end)),
        samples=len(yy),
    )


def _is_strike(fit: _Fit) -> bool:
    return fit.in_contact >= 2 and fit.cubic_rms > STRIKE_EVIDENCE * fit.rms
