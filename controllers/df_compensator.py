"""The describing-function backlash compensator of thesis chapter 3 (Hu 2005, sec. 3.3-3.4).

Thesis Fig. 3.3-3.5, eqs. 3.2-3.3 and 3.6: a controller C designed for the motor G
without backlash, a PI backlash compensator P = k_p + k_i/s placed (virtually) between
the motor and the backlash N, and a low-pass filter Q that makes G^-1 realisable:

    u = Q [C1 (r - y) - C2 r],   C1 = P G^-1 + C P,   C2 = P G^-1            (eq. 3.3)

which equals u = Q [C P (r - y) - P G^-1 y]: a virtual nominal motor z = G C (r - y),
a desired motor angle P (z - y), and the voltage Q G^-1 of that. With the real motor
equal to G the loop seen by the backlash is then P Q (1 + C G), not P alone.
Section 3.4's values: G(s) = (1/K) / (s (tau_m s + 1)) (eq. 3.8, Table 3.1),
C = 5.5 + 1.2 s + 12/s (eq. 3.9), P = 100 + 30/s, Q = 1 / ((tau s)^2 + tau s + 1),
tau = 0.003 s.

Realisation (not in the thesis): C's derivative is filtered, Kd s / (T_f s + 1), and by
default acts on the measurement only (as in ``PIDLaw``; ``derivative_on="error"`` is the
literal C (r - y)). The two-input law u = K_r(s) r + K_y(s) y, with
K_r = Q P C_r and K_y = -Q (P C_y + P G^-1), is one state-space system over the common
denominator (tau^2 s^2 + tau s + 1) s^2 (T_f s + 1) (observable canonical form from
``scipy.signal.tf2ss``, balanced), discretised with ``scipy.signal.cont2discrete`` at the
control period, Tustin (bilinear) by default. An output limit, when set, is applied with
anti-windup in observer form (Astrom & Wittenmark, "Computer-Controlled Systems", 3rd
ed., 1997, on windup of general state-space controllers): x+ = A x + B w + L (u_sat - u),
with L placing the eigenvalues of A - L C so that the two integrators bleed with time
constant ``tracking_time`` (the thesis has no limit and no anti-windup).

``DFCompensatorLaw`` is the plant-agnostic discrete core, (reference, measurement) ->
volts, with the nominal motor as (motor_gain = 1/K, motor_time_constant = tau_m); on the
camera_pan plant it uses Table 3.1's motor. ``DFCompensator`` is the knee's dm_control
policy: it reads ``reference`` and ``knee_angle`` and uses the knee's nominal motor from
KneeParams (eq. 4.1 without gravity: G = b T / (s (T s + 1)), b = torque_at_1v / I,
I = shank_inertia_about_knee + motor_armature, T = motor_time_constant), with the
Table 4.4 PID as C; the policy's output is clipped to +-1 V like every knee controller.
The thesis never ran this law on the knee. With the published P and Q at 1 kHz it
saturates most of the time (a +-1 V chatter; measured on the step task, ideal and full
fidelity: over 99 % of samples at the limit): P Q crosses over near 3.3 krad/s, beyond
the 3.1 krad/s Nyquist frequency of 1 kHz, and G^-1 of the slow knee motor asks for volts
it does not have. ``knee-testbed thesis ch3`` (its Nyquist plot and study) shows why.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np

from controllers.base import COMMAND_LIMIT, KneeAngleLaw
from controllers.gains import (
    Gain,
    angle_gain,
    command,
    gain,
    integral_gain,
    rate_gain,
    time_constant,
)
from knee_testbed.errors import InvalidInputError

THESIS_CH3 = {
    "kp": 5.5,
    "ki": 12.0,
    "kd": 1.2,
    "comp_kp": 100.0,
    "comp_ki": 30.0,
    "filter_tau": 0.003,
}
"""Section 3.4's gains: C (kp, ki, kd = K_pm, K_im, K_dm), P (comp_kp, comp_ki), Q (filter_tau)."""

TABLE_3_1_MOTOR = {"motor_gain": 1.0 / 2.74e-2, "motor_time_constant": 4.0 * 3.2284e-6 / 2.74e-2**2}
"""G(s) of eq. 3.8 with Table 3.1: 1/K = 36.5 rad/(V s), tau_m = R J / K^2 = 17.2 ms."""


def _poly(*factors: list[float] | np.ndarray) -> np.ndarray:
    out = np.array([1.0])
    for factor in factors:
        out = np.polymul(out, np.asarray(factor, dtype=float))
    return out


"""Where ``float_command`` finds what ``control`` reads."""


@dataclasses.dataclass(frozen=True)
class Eq33Design:
    """Eq. 3.3's design, the nine values and C's derivative placement.

    Parameters
    ----------
    motor_gain, motor_time_constant : float
        The nominal motor G = motor_gain / (s (motor_time_constant s + 1)) (default: Table
        3.1's, eq. 3.8).
    kp, ki, kd : float
        C's gains (eq. 3.9).
    derivative_tau : float
        C's derivative filter, s.
    comp_kp, comp_ki : float
        P = comp_kp + comp_ki / s (eq. 3.6).
    filter_tau : float
        Q = 1 / ((tau s)^2 + tau s + 1), s.
    derivative_on : str
        ``"measurement"`` (default) or ``"error"`` (the literal C (r - y)).

    Raises
    ------
    InvalidInputError
        If the motor or ``filter_tau`` is not positive, ``derivative_tau``, ``ki`` or
        ``comp_ki`` is negative, or ``derivative_on`` is unknown.
    """

    motor_gain: float = TABLE_3_1_MOTOR["motor_gain"]
    motor_time_constant: float = TABLE_3_1_MOTOR["motor_time_constant"]
    kp: float = THESIS_CH3["kp"]
    ki: float = THESIS_CH3["ki"]
    kd: float = THESIS_CH3["kd"]
    derivative_tau: float = 0.01
    comp_kp: float = THESIS_CH3["comp_kp"]
    comp_ki: float = THESIS_CH3["comp_ki"]
    filter_tau: float = THESIS_CH3["filter_tau"]
    derivative_on: str = "measurement"

    def __post_init__(self) -> None:
        for name in ("motor_gain", "motor_time_constant", "filter_tau"):
            if not getattr(self, name) > 0:
                raise InvalidInputError(
                    f"must be positive, got {getattr(self, name)!r}", argument=name
                )
        for name in ("derivative_tau", "ki", "comp_ki"):
            if not getattr(self, name) >= 0:
                raise InvalidInputError(f"must be >= 0, got {getattr(self, name)!r}", argument=name)
        if self.derivative_on not in ("measurement", "error"):
            raise InvalidInputError(
                f"expected 'measurement' or 'error', got {self.derivative_on!r}",
                argument="derivative_on",
            )

    def transfer_functions(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Eq. 3.3 as one two-input transfer function.

        Returns
        -------
        tuple of numpy.ndarray
            (num_r, num_y, den), highest power first: u = (num_r r + num_y y) / den.
        """
        c_den = _poly([1.0, 0.0], [self.derivative_tau, 1.0])  # s (T_f s + 1)
        pi_num = _poly([self.kp, self.ki], [self.derivative_tau, 1.0])
        c_y = np.polyadd(pi_num, [self.kd, 0.0, 0.0])  # C on y: (kp s + ki)(T_f s + 1) + kd s^2
        c_r = pi_num if self.derivative_on == "measurement" else c_y
        p_num = np.array([self.comp_kp, self.comp_ki])  # P = (kp s + ki) / s
        q_den = np.array([self.filter_tau**2, self.filter_tau, 1.0])
        # P G^-1 = (kp s + ki)(tau_m s + 1) / g: the s of G^-1 cancels P's pole.
        p_ginv = _poly(p_num, [self.motor_time_constant, 1.0]) / self.motor_gain
        den = _poly(q_den, [1.0, 0.0], c_den)
        num_r = _poly(p_num, c_r)
        num_y = -np.polyadd(_poly(p_num, c_y), _poly(p_ginv, [1.0, 0.0], c_den))
        return num_r, num_y, den


def continuous_law(**design: float | str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(num_r, num_y, den) of eq. 3.3, highest power first: u = (num_r r + num_y y) / den.

    Parameters
    ----------
    **design : float or str
        ``Eq33Design``'s fields; the others take its defaults.

    Returns
    -------
    tuple of numpy.ndarray
        The numerators from the reference and from the measurement, and the denominator.

    Raises
    ------
    InvalidInputError
        As ``Eq33Design``.
    """
    return Eq33Design(**design).transfer_functions()


class DFCompensatorLaw:
    """Discrete eq. 3.3: ``law(reference, measurement) -> volts`` at sampling period ``dt``.

    Parameters
    ----------
    dt : float
        Sampling period, s.
    output_limit : float
        |u| limit, V (with anti-windup); inf for none.
    tracking_time : float
        The anti-windup's bleed time constant, s.
    method : str
        ``scipy.signal.cont2discrete``'s method.
    **design : float or str
        ``Eq33Design``'s fields (the motor, C, P, Q); the others take its defaults.

    Raises
    ------
    InvalidInputError
        If ``dt``, ``output_limit`` or ``tracking_time`` is not positive, or as
        ``Eq33Design``.
    """

    def __init__(
        self,
        dt: float,
        *,
        output_limit: float = math.inf,
        tracking_time: float = 0.05,
        method: str = "bilinear",
        **design: float | str,
    ) -> None:
        for name, value in (
            ("dt", dt),
            ("output_limit", output_limit),
            ("tracking_time", tracking_time),
        ):
            if not value > 0:
                raise InvalidInputError(f"must be positive, got {value!r}", argument=name)
        self.design = Eq33Design(**design)
        self.dt = dt
        self.output_limit = output_limit
        self.method = method
        # Here, not at the top: scipy.signal alone takes 0.8 s to import, and every command
        # that lists the controllers imports this module.
        import scipy.linalg
        import scipy.signal

        num_r, num_y, den = self.design.transfer_functions()
        self.continuous = (num_r, num_y, den)
        width = len(den)
        num = np.zeros((2, width))
        num[0, width - len(num_r) :] = num_r
        num[1, width - len(num_y) :] = num_y
        # One input, two outputs (observable form once transposed): shared states, so the
        # integrators act on r - y and never on r or y alone.
        a, b, c, d = scipy.signal.tf2ss(num, den)
        a, b, c, d = a.T, c.T, b.T, d.T
        _, (scale, perm) = scipy.linalg.matrix_balance(a, permute=False, separate=True)
        a = a * scale[np.newaxis, :] / scale[:, np.newaxis]  # T^-1 A T with T = diag(scale)
        b = b / scale[:, np.newaxis]
        c = c * scale[np.newaxis, :]
        self.continuous_ss = (a, b, c, d)
        ad, bd, cd, dd, _ = scipy.signal.cont2discrete((a, b, c, d), dt, method=method)
        self.a, self.b, self.c, self.d = ad, bd, cd[0], dd[0]
        self.anti_windup_gain = (
            self._anti_windup_gain(tracking_time) if math.isfinite(output_limit) else None
        )
        self.reset()

    def _anti_windup_gain(self, tracking_time: float) -> np.ndarray:
        """L such that A - L C keeps A's stable eigenvalues and moves those on |z| = 1 inside."""
        eig = np.linalg.eigvals(self.a)
        poles = eig.copy()
        # The two integrators (P's and C's) are the eigenvalues at z = 1.
        integrators = np.argsort(np.abs(eig - 1.0))[:2]
        poles[integrators] = np.exp(-self.dt / (tracking_time * np.array([1.0, 0.7])))
        # Distinct poles (rank-one placement); tiny nudges of repeated stable ones.
        for i in range(len(poles)):
            while np.any(np.isclose(poles[:i], poles[i], rtol=1e-6, atol=1e-9)):
                poles[i] *= 1.0 - 1e-4
        import scipy.signal

        placed = scipy.signal.place_poles(self.a.T, self.c[:, np.newaxis], poles)
        return placed.gain_matrix[0]

    def reset(self) -> None:
        """Zeroes the state (the law at rest)."""
        self.state = np.zeros(self.a.shape[0])
        self.unsaturated = 0.0  # the last output before the limit, V

    def __call__(self, reference: float, measurement: float) -> float:
        w = np.array([reference, measurement])
        u = float(self.c @ self.state + self.d @ w)
        self.unsaturated = u
        u_sat = min(max(u, -self.output_limit), self.output_limit)
        self.state = self.a @ self.state + self.b @ w
        if u_sat != u and self.anti_windup_gain is not None:
            self.state += self.anti_windup_gain * (u_sat - u)
        return u_sat


def knee_motor_model(params) -> dict[str, float]:
    """The knee's nominal motor G = b T / (s (T s + 1)) of eq. 4.1 without gravity.

    Parameters
    ----------
    params : KneeParams
        The nominal parameters (b = torque_at_1v / I, I = shank_inertia_about_knee +
        motor_armature, T = motor_time_constant).

    Returns
    -------
    dict of str to float
        ``motor_gain`` (b T, rad/(V s)) and ``motor_time_constant`` (T, s), as
        ``Eq33Design`` takes them.
    """
    inertia = params.shank_inertia_about_knee + params.motor_armature
    b = params.torque_at_1v / inertia
    return {
        "motor_gain": b * params.motor_time_constant,
        "motor_time_constant": params.motor_time_constant,
    }


class DFCompensator(KneeAngleLaw):
    """Eq. 3.3 on the knee: C = Table 4.4 PID, P and Q of sec. 3.4, knee motor as G."""

    name = "df_compensator"
    GAINS: Mapping[str, Gain] = {
        "kp": angle_gain(35.0, "C proportional gain (Table 4.4 PID)"),
        "ki": integral_gain(10.0, "C integral gain"),
        "kd": rate_gain(5.0, "C derivative gain"),
        "derivative_tau": time_constant(0.005, "C derivative filter time constant", zero=True),
        "comp_kp": gain(
            THESIS_CH3["comp_kp"],
            "rad/rad",
            "P proportional gain (eq. 3.6)",
            0.0,
            100 * THESIS_CH3["comp_kp"],
            "[R] up to a hundred times sec. 3.4's",
        ),
        "comp_ki": gain(
            THESIS_CH3["comp_ki"],
            "1/s",
            "P integral gain (sec. 3.4)",
            0.0,
            100 * THESIS_CH3["comp_ki"],
            "[R] up to a hundred times sec. 3.4's",
        ),
        "filter_tau": time_constant(THESIS_CH3["filter_tau"], "Q filter time constant"),
        "output_limit": command(COMMAND_LIMIT, "command limit", zero=False),
    }

    def reset(self) -> None:
        """Builds a fresh ``DFCompensatorLaw`` from the gains and the knee's nominal motor."""
        design = {name: getattr(self, name) for name in self.GAINS if name != "output_limit"}
        self.law = DFCompensatorLaw(
            self.dt,
            output_limit=self.output_limit,
            **knee_motor_model(self.params),
            **design,
        )
