"""The backlash models of the thesis as plain numpy (Hu 2005, ch. 2, eqs. 2.1-2.4, 3.7, 4.4-4.5).

- ``play``: the static backlash (play operator) of eqs. 2.1-2.2, slope m, symmetric half
  gap c or offsets (c_r, c_l), and an initial output (the semantics of Simulink's
  Backlash block: deadband width 2c, initial output);
- ``dead_zone``: eq. 2.4, and the sandwiched spring-damper torque of eq. 2.3
  (``spring_damper_torque``), plus ``elasto_backlash_torque``, Modelica's
  ElastoBacklash variant that never pulls and has no damping jump at contact;
- ``su_hysteresis``: Su et al.'s backlash-like hysteresis, eq. 4.4, solved exactly
  per sample (eq. 4.5) for an input that is linear between samples;
- ``describing_function``: N(A) of the play operator (the corrected eq. 3.7).

Signals run along axis 0 (time); the remaining axes are independent channels and are
processed together, so a batch of inputs costs one Python loop over time.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from knee_testbed.errors import InvalidInputError

HalfGap = float | tuple[float, float]
"""A symmetric half gap c (offsets c_r = c, c_l = -c) or the offsets (c_r, c_l), c_r >= c_l."""


def gap_offsets(half_gap: HalfGap) -> tuple[float, float]:
    """(c_r, c_l) from a symmetric half gap c >= 0 or an offset pair; ValueError if invalid."""
    if isinstance(half_gap, (tuple, list)):
        if len(half_gap) != 2:
            raise InvalidInputError(
                f"expected c or (c_r, c_l), got {half_gap!r}", argument="half_gap"
            )
        c_r, c_l = float(half_gap[0]), float(half_gap[1])
    else:
        c_r, c_l = float(half_gap), -float(half_gap)
    if not (math.isfinite(c_r) and math.isfinite(c_l)) or c_r < c_l:
        raise InvalidInputError(
            f"need finite offsets with c_r >= c_l, got {half_gap!r}", argument="half_gap"
        )
    return c_r, c_l


def play_step(
    v: float, previous_output: float, c_r: float, c_l: float, slope: float = 1.0
) -> float:
    """One sample of the play operator: max(m (v - c_r), min(u_prev, m (v - c_l)))."""
    return max(slope * (v - c_r), min(previous_output, slope * (v - c_l)))


def play(
    v: ArrayLike, half_gap: HalfGap, slope: float = 1.0, initial_output: ArrayLike = 0.0
) -> np.ndarray:
    """Static backlash (eqs. 2.1-2.2): u[k] = max(m (v[k] - c_r), min(u[k-1], m (v[k] - c_l))).

    ``u[-1] = initial_output``; a first input outside the gap engages at once (as in
    Simulink's Backlash block). Exact at any sampling: between samples the input is
    monotone or the output simply holds. The sector m (v - c_r) <= u <= m (v - c_l) holds.
    """
    c_r, c_l = gap_offsets(half_gap)
    if not slope > 0:
        raise InvalidInputError(f"must be positive, got {slope!r}", argument="slope")
    v = np.asarray(v, dtype=float)
    if v.ndim == 0:
        return np.asarray(play_step(float(v), float(initial_output), c_r, c_l, slope))
    upper = slope * (v - c_l)  # the left (descending) branch: u <= m (v - c_l)
    lower = slope * (v - c_r)  # the right (ascending) branch: u >= m (v - c_r)
    out = np.empty_like(v)
    if v.ndim == 1:  # plain floats are several times faster than numpy scalars
        u = float(initial_output)
        lo, up = lower.tolist(), upper.tolist()
        res = [0.0] * len(lo)
        for k in range(len(lo)):
            u = max(lo[k], min(u, up[k]))
            res[k] = u
        out[:] = res
        return out
    u = np.broadcast_to(np.asarray(initial_output, dtype=float), v.shape[1:]).copy()
    for k in range(v.shape[0]):
        u = np.maximum(lower[k], np.minimum(u, upper[k]))
        out[k] = u
    return out


def dead_zone(delta: ArrayLike, half_gap: HalfGap) -> np.ndarray:
    """Eq. 2.4: delta - c_r above c_r, delta - c_l below c_l, 0 in the gap (alpha = c)."""
    c_r, c_l = gap_offsets(half_gap)
    delta = np.asarray(delta, dtype=float)
    return np.where(delta >= c_r, delta - c_r, np.where(delta <= c_l, delta - c_l, 0.0))


def spring_damper_torque(
    delta: ArrayLike,
    delta_rate: ArrayLike,
    half_gap: HalfGap,
    stiffness: float,
    damping: float,
) -> np.ndarray:
    """Eq. 2.3, tau = k theta_s + d theta_s', theta_s = DZ(theta_m - theta_l).

    ``delta`` = theta_m - theta_l, ``delta_rate`` its time derivative. theta_s' is
    delta' in contact and 0 in the gap, so the torque jumps to d delta' at the onset of
    contact and pulls (tau of the wrong sign) while the parts separate fast. (The
    thesis prints eq. 2.3 as ``k theta_s + c theta_s``: the damping term's dot is lost.)
    """
    theta_s = dead_zone(delta, half_gap)
    rate = np.where(theta_s != 0.0, np.asarray(delta_rate, dtype=float), 0.0)
    return stiffness * theta_s + damping * rate


def elasto_backlash_torque(
    delta: ArrayLike,
    delta_rate: ArrayLike,
    half_gap: HalfGap,
    stiffness: float,
    damping: float,
) -> np.ndarray:
    """Modelica's ElastoBacklash: eq. 2.3 with the damping torque bounded by the spring's.

    tau_c = k DZ(delta), tau_d = d delta' in contact; tau = tau_c + clip(tau_d, -|tau_c|,
    |tau_c|). Equivalent to Modelica.Mechanics.Rotational.Components.ElastoBacklash
    (``if tau_c + tau_d <= 0 then 0 else tau_c + min(tau_c, tau_d)`` in positive
    contact, mirrored in negative contact): the torque starts from 0 at contact (no
    damping jump) and never pulls (tau has the sign of tau_c or is 0).
    """
    theta_s = dead_zone(delta, half_gap)
    tau_c = stiffness * theta_s
    tau_d = np.where(theta_s != 0.0, damping * np.asarray(delta_rate, dtype=float), 0.0)
    bound = np.abs(tau_c)
    return tau_c + np.clip(tau_d, -bound, bound)


def su_step(v: float, w: float, dv: float, alpha: float, c: float, b1: float) -> float:
    """Exact solution of eq. 4.4 over one sample with the input moving linearly by dv."""
    if dv == 0.0:
        return w
    s = 1.0 if dv > 0 else -1.0
    decay = math.exp(-alpha * abs(dv))
    v_next = v + dv
    return c * v_next + (w - c * v) * decay + (b1 - c) / (alpha * s) * (1.0 - decay)


def su_hysteresis(
    v: ArrayLike, alpha: float, c: float, b1: float, w0: ArrayLike = 0.0
) -> np.ndarray:
    """Su's backlash-like hysteresis, eq. 4.4: dw/dt = alpha |dv/dt| (c v - w) + B1 dv/dt.

    Exact per sample for an input linear between samples (eq. 4.5 with s = sign(dv)):
    w[k+1] = c v[k+1] + (w[k] - c v[k]) e^{-alpha |dv|} + (B1 - c)/(alpha s) (1 - e^{-alpha |dv|}).
    ``w[0] = w0``. Su et al. (IEEE TAC 45(12), 2000) use alpha = 1, c = 3.1635, B1 = 0.345;
    the thesis's m is Su's c. Needs alpha > 0 and c > B1 > 0 (then d = w - c v stays in
    [-(c - B1)/alpha, (c - B1)/alpha] once it is there).
    """
    if not (alpha > 0 and c > b1 > 0):
        raise InvalidInputError(
            f"su_hysteresis needs alpha > 0 and c > b1 > 0, got {alpha=}, {c=}, {b1=}"
        )
    v = np.asarray(v, dtype=float)
    if v.ndim == 0:
        return np.asarray(w0, dtype=float) + 0.0 * v
    out = np.empty_like(v)
    if v.shape[0] == 0:
        return out
    w = np.broadcast_to(np.asarray(w0, dtype=float), v.shape[1:]).astype(float)
    out[0] = w
    dv = np.diff(v, axis=0)
    decay = np.exp(-alpha * np.abs(dv))
    # (B1 - c)/(alpha s) (1 - decay), with s = sign(dv) (the term vanishes where dv = 0).
    drift = (b1 - c) / alpha * np.sign(dv) * (1.0 - decay)
    d = w - c * v[0]
    for k in range(dv.shape[0]):
        d = d * decay[k] + drift[k]
        out[k + 1] = c * v[k + 1] + d
    return out


def describing_function(
    amplitude: ArrayLike, half_gap: float, slope: float = 1.0
) -> complex | np.ndarray:
    """N(A) of the play operator (slope m, half gap c) for the input A sin(wt); 0 for A <= c.

    With s = 1 - 2c/A (Gelb & Vander Velde 1968; Slotine & Li 1991, sec. 5.3):

        Re N = (m / pi) (pi/2 + asin(s) + s sqrt(1 - s^2)),
        Im N = -(4 m c / (pi A)) (1 - c/A)        (always <= 0: backlash only lags).

    The thesis's eq. 3.7 differs in two ways: (a) its ``a`` is the fundamental's in-phase
    Fourier coefficient, i.e. A Re N (the real part must be divided by A: as printed it
    grows without bound with A instead of tending to m), and (b) its ``b`` has
    (2c/A - 1) where (c/A - 1) belongs, which would make Im N positive (a phase lead)
    for c < A < 2c and zero at A = 2c. (Written with 2c/A - 1 = -s, its a/A matches
    Re N above.) Independent of frequency: the play operator is rate independent.
    """
    c = float(half_gap)
    if not c >= 0 or not slope > 0:
        raise InvalidInputError(
            f"describing_function needs half_gap >= 0 and slope > 0, got {c=}, {slope=}"
        )
    a = np.asarray(amplitude, dtype=float)
    if np.any(a < 0):
        raise InvalidInputError("must be >= 0", argument="amplitude")
    with np.errstate(divide="ignore", invalid="ignore"):
        engaged = a > c
        s = np.where(engaged, 1.0 - 2.0 * c / np.where(engaged, a, 1.0), -1.0)
        real = slope / math.pi * (math.pi / 2 + np.arcsin(s) + s * np.sqrt(1.0 - s * s))
        ratio = np.where(engaged, c / np.where(engaged, a, 1.0), 1.0)
        imag = -4.0 * slope / math.pi * ratio * (1.0 - ratio)
    n = np.where(engaged, real + 1j * imag, 0.0 + 0.0j)
    return complex(n) if n.ndim == 0 else n
