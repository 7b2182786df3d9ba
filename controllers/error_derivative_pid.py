"""Thesis eq. 3.9 taken literally: the PID acts on the error, derivative included.

C(s) = 5.5 + 1.2 s + 12/s (Hu 2005, sec. 3.4, eq. 3.9) on e = r - y, the derivative of
the *error* through a first-order filter of time constant ``derivative_tau``
(Kd s / (T_f s + 1)), discretised like ``controllers.pid.PIDLaw`` (backward differences,
the integral updated after the output). Chapter 3 runs it beside ``PIDLaw`` (derivative on
the measurement) to show what the derivative kick of a literal eq. 3.9 does to a 1 rad
step (``thesis ch3``'s ``pid_derivative_on_error`` case). Not a registered knee policy.
"""

from __future__ import annotations

from controllers.df_compensator import THESIS_CH3


class ErrorDerivativePID:
    """Eq. 3.9 literally, C (r - y) with the derivative on the error: (r, y) -> V.

    The gains are section 3.4's (``THESIS_CH3``: 5.5, 12, 1.2); ``law(reference,
    measurement)`` returns one sample's command.

    Parameters
    ----------
    dt : float
        Sampling period, s.
    derivative_tau : float
        Time constant of the derivative's first-order filter, s.
    """

    def __init__(self, dt: float, derivative_tau: float) -> None:
        self.dt, self.tau = dt, derivative_tau
        self.integral, self.derivative = 0.0, 0.0
        self.previous = 0.0  # at rest before the step: r = y = 0

    def __call__(self, reference: float, measurement: float) -> float:
        error = reference - measurement
        rate = (error - self.previous) / self.dt
        self.derivative += self.dt / (self.tau + self.dt) * (rate - self.derivative)
        self.previous = error
        u = THESIS_CH3["kp"] * error + self.integral + THESIS_CH3["kd"] * self.derivative
        self.integral += self.dt * THESIS_CH3["ki"] * error
        return u
