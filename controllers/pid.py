"""PID position control with anti-windup and a filtered derivative on the measurement.

The law of thesis eq. 4.2, u = Kp e + Ki int(e) + Kd de/dt, e = r - y (Hu 2005, sec.
4.3.1), with three standard safeguards the thesis needs but does not spell out
(Astrom & Hagglund, "Advanced PID Control", 2006, ch. 3):

- derivative on the measurement, -Kd dy/dt, through a first-order filter of time
  constant ``derivative_tau`` (a 5-10 ms filter; no derivative kick on steps);
- an output limit (+-1 V on the knee, Table 4.4's protection of the motor);
- anti-windup by back-calculation: when the output saturates, the integrator is
  bled by (u_sat - u) / T_t, T_t = ``tracking_time``.

The thesis gives neither the filter nor the anti-windup; the choices, measured on
``full`` (100 s of ``track_sine``, seed 0, Table 4.4's gains, the clamp at its defaults):

- ``derivative_tau``. One knee-encoder count q = 0.045 deg passes as a pulse of
  Kd q / (tau + h) volts. At 2 ms that is 1.31 V, beyond the 1 V limit, so single counts
  saturate the command: 19.8 % of the run saturated, |du| p99 1.53 V, rms 1.67 deg. At
  5 ms it is 0.65 V: 7.2 % saturated, |du| p99 0.76 V, rms 1.65 deg. At 20 ms (0.19 V) the
  filter's lag at the loop's crossover destabilises it: a limit cycle across the gap,
  221 crossings, 29.6 % saturated, rms 4.75 deg. The default, 5 ms, is the shortest
  filter that keeps one count below the limit (tau > Kd q / u_max - h = 2.9 ms) with a
  margin, and well below the lag that cycles.
- Back-calculation. While saturated, the integrator settles where its input vanishes,
  I = u_lim - (Kp - Ki T_t) e: with T_t = sqrt(Ti Td) = 0.71 s it runs opposite to the
  error (Kp - Ki T_t = 27.9 V/rad), so the unsaturated output sits Ki T_t e above the
  limit and the command leaves saturation as soon as the error shrinks, instead of
  overshooting on a wound-up integral. In the run above the integrator stays within
  -2.4 V and +2.4 V (above 1 V in magnitude 10.9 % of the time); on the old sensor
  (the knee read after the shank's flex), where the loop limit-cycled, it reached
  about -7.8 V.

Discretisation: backward Euler for the integrator and the derivative filter at the
controller's sampling period h. ``PIDLaw`` is the discrete law (used by both thesis
chapters); ``PID`` is the knee's dm_control policy around it (Table 4.4 gains).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from controllers.base import COMMAND_LIMIT, KneeAngleLaw
from controllers.gains import Gain, angle_gain, command, integral_gain, rate_gain, time_constant

"""Where ``float_command`` finds what ``control`` reads."""


class PIDLaw:
    """Discrete PID with output limit, back-calculation anti-windup and filtered D on y.

    ``law(reference, measurement)`` returns the command of one sample; the integrator and
    the derivative filter are backward Euler at ``dt``.

    Parameters
    ----------
    kp : float
        Proportional gain, V/rad.
    ki : float
        Integral gain, V/(rad s).
    kd : float
        Derivative gain on the measurement, V s/rad.
    dt : float
        Sampling period, s.
    derivative_tau : float
        Time constant of the derivative's first-order filter, s (default 5 ms).
    output_limit : float
        |u| limit, V (default inf: none).
    tracking_time : float, optional
        Back-calculation time constant T_t, s; default sqrt(Ti Td) (Astrom & Hagglund),
        Ti = kp / ki, Td = kd / kp, at least ``dt`` (Ti, or 1 s, when there is no
        derivative or no integral).
    """

    def __init__(
        self,
        kp: float,
        ki: float,
        kd: float,
        dt: float,
        *,
        derivative_tau: float = 0.005,
        output_limit: float = math.inf,
        tracking_time: float | None = None,
    ) -> None:
        self.kp, self.ki, self.kd, self.dt = kp, ki, kd, dt
        self.derivative_tau = derivative_tau
        self.output_limit = output_limit
        if tracking_time is None:
            # Astrom-Hagglund rule of thumb T_t = sqrt(Ti Td), bounded below by one sample.
            ti = kp / ki if ki > 0 else math.inf
            td = kd / kp if kp > 0 else 0.0
            tracking_time = math.sqrt(ti * td) if math.isfinite(ti) and td > 0 else ti
            tracking_time = max(tracking_time if math.isfinite(tracking_time) else 1.0, dt)
        self.tracking_time = tracking_time
        self.reset()

    def reset(self, measurement: float | None = None) -> None:
        """Clears the integral and the derivative filter.

        Parameters
        ----------
        measurement : float, optional
            The measurement to differentiate the next one from; None (default): the next
            call's own, so that its derivative is 0.
        """
        self.integral = 0.0
        self.derivative = 0.0
        self.previous_measurement = measurement

    def __call__(self, reference: float, measurement: float) -> float:
        error = reference - measurement
        if self.previous_measurement is None:
            self.previous_measurement = measurement
        # Filtered derivative of the measurement, backward Euler: tau D' + D = dy/dt.
        raw_rate = (measurement - self.previous_measurement) / self.dt
        alpha = self.dt / (self.derivative_tau + self.dt)
        self.derivative += alpha * (raw_rate - self.derivative)
        self.previous_measurement = measurement
        unsaturated = self.kp * error + self.integral - self.kd * self.derivative
        output = min(max(unsaturated, -self.output_limit), self.output_limit)
        # Integrate the error and bleed the excess of a saturated output (back-calculation).
        self.integral += self.dt * (self.ki * error + (output - unsaturated) / self.tracking_time)
        return output


class PID(KneeAngleLaw):
    """PID on the knee encoder (thesis sec. 4.3.1, Table 4.4: Kp 35, Ki 10, Kd 5, +-1 V)."""

    name = "pid"
    GAINS: Mapping[str, Gain] = {
        "kp": angle_gain(35.0, "proportional gain (Table 4.4)"),
        "ki": integral_gain(10.0, "integral gain (Table 4.4)"),
        "kd": rate_gain(5.0, "derivative gain (Table 4.4)"),
        "derivative_tau": time_constant(0.005, "derivative filter time constant"),
        "output_limit": command(COMMAND_LIMIT, "command limit", zero=False),
    }

    def reset(self) -> None:
        """Builds a fresh ``PIDLaw`` from the gains at the control period."""
        self.law = PIDLaw(
            self.kp,
            self.ki,
            self.kd,
            self.dt,
            derivative_tau=self.derivative_tau,
            output_limit=self.output_limit,
        )
