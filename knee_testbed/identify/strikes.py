"""Gap ends from strikes: psi's sharp reversals at the ends, fitted with the drive train.

A limit cycle drives the two sides across the gap and back without resting at an end:
psi = motor - knee encoder (at the joint, before the shank's flex: the play alone) runs
into an end, the contact decelerates it within a few milliseconds (4 ms on ``sandwiched``,
about 25 ms on ``full``, where the shank's flex is in series) and it leaves. Its extreme lies past the end by the contact's deflection (up to
1.7 deg on ``full`` for the PID limit cycle), so the extremes overstate the gap. Each strike
is fitted instead with the drive train it compresses (``ImpactChain``, the nominal
parameters of the model), relative to an end c and with s = +1 at the upper end:

    y'' = f(t) - F / J_m - (F - G) / J_b     motor against the parts between (y = s psi - c)
    x'' = (F - G) / J_b - G / J_s + g(t)     the parts between against the shank (x: the flex)
    F = ElastoBacklash(y) of the gap ends in series,  G = k_f x + d_f x'

with f = s drive(t) what the command and the motor's damping give the motor,
(K u - D theta_m') / J_m, known from the log (``estimate.drive_acceleration``), and
g(t) = g0 + g1 (t - t0) what gravity gives the shank (relative to the parts between),
taken as linear over the tens of milliseconds of a strike and fitted; without a flex it
enters y'' directly, with the opposite sign. Without a flex (``sandwiched``) the parts between turn with
the shank and the chain is one ElastoBacklash spring between J_m and J_s. F is zero at
y = 0, so c is where the end lies at zero load: what the resting contacts measure. The
fit (c, the state at the window's start, g0, g1) integrates the chain at 0.1 ms; on ``full`` it leaves 0.013 deg RMS, the knee encoder's
quantisation (0.045 deg / sqrt 12).

Why the whole chain: with one spring for it, stiffness and damping fitted to the
strikes, the ends of ``full`` came out 0.03-0.13 deg inside the truth (PID, robust and
neural limit cycles), with a bias that changed with the strikes' speed; the light
parts (5e-3 kg m^2 set moving at the first touch) and the flex's damper (load from
the first touch) are what one spring cannot take. The drive term matters as much: the
controllers reverse the command during the strike they react to, a step of
2 K / J_m = 345 rad/s^2 against the contact's 450 rad/s^2. What the chain's nominal
values cost when they are wrong was measured on ``full`` (robust and neural logs):
flex stiffness 10 % off moves each end by 0.07-0.12 deg, the gap ends' stiffness
doubled or halved by 0.05-0.15 deg, the motor's inertia 5 % off by 0.03-0.05 deg,
the shank's 10 % off by under 0.02 deg.

Rigid gap ends (``ideal``: MuJoCo limits, critically damped) are a plastic stop: at
y = 0 the two sides move together until the free motion would part them.

Not every turning point near an end is a strike: the controller turns the motor round
inside the gap, friction stops the shank. A candidate counts as a strike when the chain
fits it ``STRIKE_EVIDENCE`` times better than the best motion without contact (the
logged drive plus a cubic in time; ``RESIDUAL_FLOOR_DEG``), runs into the end inside
the window and puts at least two samples in contact.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.ndimage import maximum_filter1d
from scipy.optimize import least_squares

from knee_testbed.model import chain_inertias, fidelity_gaps
from knee_testbed.params import Fidelity, KneeParams

APEX_ORDER_S = 0.01
"""A candidate apex is the largest s psi within this many seconds either side."""

CANDIDATE_BAND = 0.25
"""Candidates lie within this fraction of psi's range of the extreme at their end."""

STRIKE_EVIDENCE = 2.0
"""RMS residual of the best free motion over that of the chain's fit for a strike."""

RESIDUAL_FLOOR_DEG = 0.013
"""The chain's residual counts as at least this (deg RMS: the knee encoder's quantisation,
0.045 deg / sqrt 12) in STRIKE_EVIDENCE: on a smooth psi (exact sensors, or the knee
reconstructed from the motor) a turning point inside the gap fits free motion within
0.003 deg and the chain a little better, where a strike leaves free motion 0.05 deg
RMS or more away."""

SUBSTEP_S = 1e-4
"""Integration step of the chain, s (at most; a whole number of steps per log sample):
(omega dt)^2 = 0.02 for the ``full`` chain's fastest mode, light parts on the gap ends."""

FREE_S = 0.008
"""Free flight either side of the contact in each window, s."""

MAX_STRIKES = 60
"""Strikes fitted per end, spread evenly over the log (a few hundredths of a second per
fit: 3-6 s for a 20 s limit-cycle log)."""


@dataclasses.dataclass(frozen=True)
class ImpactChain:
    """The drive train a strike compresses (kg m^2, N m/rad, N m s/rad).

    ``motor_inertia``: the motor side of the gaps; ``between_inertia``: the parts between
    the last gap and the shank flex; ``shank_inertia``: the shank beyond the flex (or all
    of the load side without one); the gap ends in series (``contact_*``); the shank
    flex (``flex_stiffness`` 0: none); ``rigid``: the gap ends are rigid stops.
    """

    motor_inertia: float
    between_inertia: float
    shank_inertia: float
    contact_stiffness: float
    contact_damping: float
    flex_stiffness: float
    flex_damping: float
    rigid: bool
    flex_seen: float = 0.0
    """Share of the flex's deflection in the psi the strikes are measured on: 0 for the
    knee encoder, which sits at the joint before the flex (thesis sec. 4.2); the knee
    reconstructed from the drive train's momentum (``knee_testbed.identify.shank``) is the
    load side's inertia-weighted angle, and sees the shank's share of it."""

    @classmethod
    def of(cls, params: KneeParams, fidelity: Fidelity, flex_seen: float = 0.0) -> ImpactChain:
        """The chain of the model ``build_spec`` makes of ``params`` at ``fidelity``, its
        strikes seen with ``flex_seen`` of the flex's deflection."""
        stages = max(1, len(fidelity_gaps(params, fidelity)))
        motor, between, shank = chain_inertias(params, fidelity)
        return cls(
            motor_inertia=motor,
            between_inertia=between,
            shank_inertia=shank,
            contact_stiffness=params.contact_stiffness / stages,
            contact_damping=params.contact_damping / stages,
            flex_stiffness=params.shank_stiffness if fidelity.shank_flex else 0.0,
            flex_damping=params.shank_damping if fidelity.shank_flex else 0.0,
            rigid=not fidelity.elastic_gap_ends,
            flex_seen=flex_seen if fidelity.shank_flex else 0.0,
        )

    def contact_time(self) -> float:
        """Half a period of the contact's oscillation (s); 0 for rigid ends."""
        if self.rigid:
            return 0.0
        stiffness = self.contact_stiffness
        if self.flex_stiffness > 0:
            stiffness = 1.0 / (1.0 / stiffness + 1.0 / self.flex_stiffness)
        load = self.between_inertia + self.shank_inertia
        return math.pi / math.sqrt(stiffness * (1.0 / self.motor_inertia + 1.0 / load))


@dataclasses.dataclass(frozen=True)
class Strike:
    """One fitted strike: time (s) and sample index of the apex, end (+1 upper, -1
    lower), the end's position c in psi (rad), how far past it the apex lies (rad), the
    samples fitted, and the fit's RMS residual (rad)."""

    t: float
    index: int
    side: int
    end: float
    depth: float
    samples: int
    rms: float


def find_strikes(
    t: np.ndarray, psi: np.ndarray, drive: np.ndarray, chain: ImpactChain
) -> list[Strike]:
    """The strikes of a log at either end (module docstring), in time order.

    ``drive``: the acceleration (rad/s^2) the command and the motor's damping give the
    motor over each sample interval (``estimate.drive_acceleration``).
    """
    drive = np.asarray(drive, dtype=float)
    h = float(np.median(np.diff(t)))
    strikes: list[Strike] = []
    for side in (1, -1):
        y = side * psi
        for i in _spread(_candidates(y, h), MAX_STRIKES):
            fit = _fit(t, y, side * drive, i, h, chain)
            if fit is not None and _is_strike(fit):
                strikes.append(
                    Strike(
                        float(t[i]),
                        int(i),
                        side,
                        side * fit.end,
                        float(y[i]) - fit.end,
                        fit.samples,
                        fit.rms,
                    )
                )
    strikes.sort(key=lambda strike: strike.t)
    return strikes


@dataclasses.dataclass(frozen=True)
class _Fit:
    end: float
    rms: float
    free_rms: float
    struck: bool
    in_contact: int
    samples: int


def _candidates(y: np.ndarray, h: float) -> np.ndarray:
    """Indices of the apexes that may be strikes at the end y runs into."""
    top, bottom = np.quantile(y, [0.999, 0.001])
    order = max(2, int(round(APEX_ORDER_S / h)))
    apex = np.flatnonzero(
        (y == maximum_filter1d(y, 2 * order + 1, mode="nearest"))
        & (y >= top - CANDIDATE_BAND * (top - bottom))
    )
    apex = apex[(apex > 2 * order) & (apex < len(y) - 2 * order)]
    if len(apex) == 0 or top <= bottom:
        return apex[:0]
    return apex[np.r_[True, np.diff(apex) > order]]


def _spread(index: np.ndarray, count: int) -> np.ndarray:
    """At most ``count`` entries of ``index``, evenly spread."""
    if len(index) <= count:
        return index
    return index[np.round(np.linspace(0, len(index) - 1, count)).astype(int)]


def _substeps(h: float) -> int:
    return max(1, math.ceil(h / SUBSTEP_S - 1e-9))


def _simulate(
    samples: int,
    h: float,
    drive: np.ndarray,
    y0: float,
    v0: float,
    g0: float,
    g1: float,
    chain: ImpactChain,
) -> tuple[np.ndarray, bool]:
    """s psi - c at ``samples`` samples h apart of the chain (module docstring), started
    free with the flex relaxed, semi-implicit Euler at h / _substeps(h); and whether it ran
    into the end. ``drive`` holds over each sample interval."""
    substeps = _substeps(h)
    dt = h / substeps
    out = np.empty(samples)
    out[0] = y0
    y, v, x, w = y0, v0, 0.0, 0.0
    struck, stuck = False, False
    inverse_motor = 1.0 / chain.motor_inertia
    flexes = chain.flex_stiffness > 0
    inverse_between = 1.0 / chain.between_inertia if flexes else 0.0
    inverse_shank = 1.0 / chain.shank_inertia
    k, d = chain.contact_stiffness, chain.contact_damping
    for n in range((samples - 1) * substeps):
        free = drive[n // substeps] - (g0 + g1 * n * dt)
        if chain.rigid:
            # Plastic stop: together while the free motion pushes them into the end.
            if stuck and free > 0.0:
                a = 0.0
            else:
                stuck = False
                a = free
            v += a * dt
            if y + v * dt > 0.0 and not stuck:
                struck, stuck, v, y = True, True, 0.0, 0.0
            else:
                y += v * dt
        else:
            force = 0.0
            if y > 0.0:
                spring = k * y
                force = spring + min(max(d * v, -spring), spring)
            if flexes:
                flex = chain.flex_stiffness * x + chain.flex_damping * w
                a = drive[n // substeps] - force * inverse_motor - (force - flex) * inverse_between
                b = (force - flex) * inverse_between - flex * inverse_shank + g0 + g1 * n * dt
                w += b * dt
                x += w * dt
            else:
                a = free - force * (inverse_motor + inverse_shank)
            v += a * dt
            struck = struck or y <= 0.0 < y + v * dt
            y += v * dt
        if (n + 1) % substeps == 0:
            out[(n + 1) // substeps] = y + chain.flex_seen * x
    return out, struck


def _fit(
    t: np.ndarray, y: np.ndarray, drive: np.ndarray, apex: int, h: float, chain: ImpactChain
) -> _Fit | None:
    """The chain fitted around ``apex``, or None if the window leaves the log or the fit
    fails."""
    half = int(math.ceil((chain.contact_time() + FREE_S) / h))
    lo, hi = apex - half, apex + half + 1
    if lo < 0 or hi > len(y):
        return None
    tt, yy, ff = t[lo:hi] - t[lo], y[lo:hi], drive[lo:hi]
    free_rms = _free_flight_rms(tt, yy, ff, h)
    rate0 = (yy[2] - yy[0]) / (2 * h)
    # Start with the end half the contact's sweep at the entry speed below the apex.
    depth = 0.25 * abs(rate0) * chain.contact_time()
    x0 = [float(yy.max()) - depth, 0.0, rate0, 0.0, 0.0]
    scale = [1e-3, 1e-3, 1.0, 100.0, 1e4]

    def simulate(p: np.ndarray) -> tuple[np.ndarray, bool]:
        return _simulate(len(yy), h, ff, yy[0] - p[0] + p[1], p[2], p[3], p[4], chain)

    def residual(p: np.ndarray) -> np.ndarray:
        return simulate(p)[0] + p[0] - yy

    try:
        solution = least_squares(residual, x0, x_scale=scale, max_nfev=300)
    except ValueError:
        return None
    end = float(solution.x[0])
    return _Fit(
        end=end,
        rms=float(np.sqrt(np.mean(solution.fun**2))),
        free_rms=free_rms,
        struck=simulate(solution.x)[1],
        in_contact=int(np.sum(yy >= end)),
        samples=len(yy),
    )


def _free_flight_rms(tt: np.ndarray, yy: np.ndarray, drive: np.ndarray, h: float) -> float:
    """RMS residual of the best motion without contact: the drive's double integral (as
    ``_simulate`` integrates it) plus a cubic in time (start, speed, and gravity's
    linear change)."""
    substeps = _substeps(h)
    dt = h / substeps
    rate = np.cumsum(np.repeat(drive[:-1], substeps)) * dt
    driven = np.r_[0.0, (np.cumsum(rate) * dt)[substeps - 1 :: substeps]]
    rows = np.vander(tt, 4)
    coefficients = np.linalg.lstsq(rows, yy - driven, rcond=None)[0]
    return float(np.sqrt(np.mean((rows @ coefficients + driven - yy) ** 2)))


def _is_strike(fit: _Fit) -> bool:
    """The chain explains the turning point (module docstring), running into the end
    inside the window."""
    misfit = max(fit.rms, math.radians(RESIDUAL_FLOOR_DEG))
    return fit.struck and fit.in_contact >= 2 and fit.free_rms > STRIKE_EVIDENCE * misfit
