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
    """The offsets (c_r, c_l) of a half gap.

    Parameters
    ----------
    half_gap : float or tuple of float
        A symmetric half gap c >= 0 (offsets c_r = c, c_l = -c) or the offsets
        (c_r, c_l) with c_r >= c_l, in the input's unit.

    Returns
    -------
    tuple of float
        (c_r, c_l).

    Raises
    ------
    ValueError
        If a pair does not have two values, or the offsets are not finite or c_r < c_l
        (so a negative c is refused).

    Examples
    --------
    >>> from knee_testbed.backlash import gap_offsets
    >>> gap_offsets(0.1), gap_offsets((0.2, -0.4))
    ((0.1, -0.1), (0.2, -0.4))
    """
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
    """One sample of the play operator: max(m (v - c_r), min(u_prev, m (v - c_l))).

    Parameters
    ----------
    v : float
        The input at this sample.
    previous_output : float
        The output at the sample before, u_prev.
    c_r, c_l : float
        The right and left offsets (``gap_offsets``), c_r >= c_l.
    slope : float
        m (default 1).

    Returns
    -------
    float
        The output at this sample.

    Examples
    --------
    >>> from knee_testbed.backlash import play_step
    >>> play_step(1.0, 0.0, 0.25, -0.25)  # pushed on the right slope: m (v - c_r)
    0.75
    """
    return max(slope * (v - c_r), min(previous_output, slope * (v - c_l)))


def play(
    v: ArrayLike, half_gap: HalfGap, slope: float = 1.0, initial_output: ArrayLike = 0.0
) -> np.ndarray:
    """Static backlash (eqs. 2.1-2.2): u[k] = max(m (v[k] - c_r), min(u[k-1], m (v[k] - c_l))).

    ``u[-1] = initial_output``; a first input outside the gap engages at once (as in
    Simulink's Backlash block). Exact at any sampling: between samples the input is
    monotone or the output simply holds. The sector m (v - c_r) <= u <= m (v - c_l) holds.

    Parameters
    ----------
    v : array_like
        The input, time along axis 0 (a scalar is one sample); other axes are channels.
    half_gap : float or tuple of float
        A symmetric half gap c >= 0 (offsets c_r = c, c_l = -c) or the offsets
        (c_r, c_l) with c_r >= c_l, in the input's unit.
    slope : float
        m > 0 (default 1).
    initial_output : array_like
        u[-1], broadcast to the channels (default 0).

    Returns
    -------
    numpy.ndarray
        The output u, shaped as ``v``.

    Raises
    ------
    ValueError
        If the half gap is invalid (``gap_offsets``) or ``slope`` is not positive.

    Examples
    --------
    >>> from knee_testbed.backlash import play
    >>> play([0.0, 0.5, 1.0, 0.8, 0.2], half_gap=0.25)  # holds 0.75 while v reverses
    array([0.  , 0.25, 0.75, 0.75, 0.45])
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
    """Eq. 2.4, the dead zone: delta - c_r above c_r, delta - c_l below c_l, 0 in the gap.

    Parameters
    ----------
    delta : array_like
        The relative angle theta_m - theta_l, any shape.
    half_gap : float or tuple of float
        A symmetric half gap c >= 0 (offsets c_r = c, c_l = -c) or the offsets
        (c_r, c_l) with c_r >= c_l, in the input's unit.

    Returns
    -------
    numpy.ndarray
        The penetration beyond the gap's ends, shaped as ``delta``.

    Raises
    ------
    ValueError
        If the half gap is invalid (``gap_offsets``).

    Examples
    --------
    >>> from knee_testbed.backlash import dead_zone
    >>> dead_zone([-1.0, 0.0, 0.3], 0.25)
    array([-0.75,  0.  ,  0.05])
    """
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

    Parameters
    ----------
    delta : array_like
        theta_m - theta_l, rad.
    delta_rate : array_like
        Its time derivative, rad/s (broadcast with ``delta``).
    half_gap : float or tuple of float
        A symmetric half gap c >= 0 (offsets c_r = c, c_l = -c) or the offsets
        (c_r, c_l) with c_r >= c_l, in the input's unit.
    stiffness : float
        k, N m/rad.
    damping : float
        d, N m s/rad.

    Returns
    -------
    numpy.ndarray
        The torque, N m, broadcast shape of ``delta`` and ``delta_rate``.

    Raises
    ------
    ValueError
        If the half gap is invalid (``gap_offsets``).

    Examples
    --------
    >>> from knee_testbed.backlash import spring_damper_torque
    >>> spring_damper_torque([0.3, 0.3], [-10.0, 1.0], 0.25, 100.0, 1.0)  # pulls at -10 rad/s
    array([-5.,  6.])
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

    Parameters
    ----------
    delta : array_like
        theta_m - theta_l, rad.
    delta_rate : array_like
        Its time derivative, rad/s (broadcast with ``delta``).
    half_gap : float or tuple of float
        A symmetric half gap c >= 0 (offsets c_r = c, c_l = -c) or the offsets
        (c_r, c_l) with c_r >= c_l, in the input's unit.
    stiffness : float
        k, N m/rad.
    damping : float
        d, N m s/rad.

    Returns
    -------
    numpy.ndarray
        The torque, N m, broadcast shape of ``delta`` and ``delta_rate``.

    Raises
    ------
    ValueError
        If the half gap is invalid (``gap_offsets``).

    Examples
    --------
    >>> from knee_testbed.backlash import elasto_backlash_torque
    >>> elasto_backlash_torque([0.3, 0.3], [-10.0, 1.0], 0.25, 100.0, 1.0)  # never pulls
    array([0., 6.])
    """
    theta_s = dead_zone(delta, half_gap)
    tau_c = stiffness * theta_s
    tau_d = np.where(theta_s != 0.0, damping * np.asarray(delta_rate, dtype=float), 0.0)
    bound = np.abs(tau_c)
    return tau_c + np.clip(tau_d, -bound, bound)


def su_step(v: float, w: float, dv: float, alpha: float, c: float, b1: float) -> float:
    """Exact solution of eq. 4.4 over one sample with the input moving linearly by dv.

    Parameters
    ----------
    v : float
        The input at the sample's start.
    w : float
        The output at the sample's start.
    dv : float
        The input's change over the sample.
    alpha : float
        alpha > 0, the rate of approach to the slope c, per unit of input.
    c : float
        The slope c (the thesis's m), c > b1.
    b1 : float
        B1 > 0.

    Returns
    -------
    float
        The output at the sample's end (``w`` if dv = 0).

    Examples
    --------
    >>> from knee_testbed.backlash import su_step
    >>> round(su_step(0.0, 0.0, 0.5, alpha=1.0, c=3.1635, b1=0.345), 4)
    0.4728
    """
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

    Parameters
    ----------
    v : array_like
        The input, time along axis 0 (a scalar gives ``w0``); other axes are channels.
    alpha : float
        alpha > 0, the rate of approach to the slope c, per unit of input.
    c : float
        The slope c (the thesis's m), c > b1.
    b1 : float
        B1 > 0.
    w0 : array_like
        w[0], broadcast to the channels (default 0).

    Returns
    -------
    numpy.ndarray
        The output w, shaped as ``v``.

    Raises
    ------
    ValueError
        Unless alpha > 0 and c > b1 > 0.

    Examples
    --------
    >>> import numpy as np
    >>> from knee_testbed.backlash import su_hysteresis
    >>> su_hysteresis(np.linspace(0, 2, 5), alpha=1.0, c=3.1635, b1=0.345).round(4)
    array([0.    , 0.4728, 1.3819, 2.5556, 3.8899])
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

    Parameters
    ----------
    amplitude : array_like
        A >= 0, the input's amplitude, any shape.
    half_gap : float
        c >= 0, in A's unit.
    slope : float
        m > 0 (default 1).

    Returns
    -------
    complex or numpy.ndarray
        N(A): a complex for a scalar amplitude, else a complex array shaped as it.

    Raises
    ------
    ValueError
        If ``half_gap`` < 0, ``slope`` <= 0 or an amplitude is negative.

    Examples
    --------
    >>> from knee_testbed.backlash import describing_function
    >>> describing_function([0.2, 1.0, 100.0], half_gap=0.25).round(4)  # 0 inside the gap, to m
    array([0.    +0.j    , 0.8045-0.2387j, 0.9998-0.0032j])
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
