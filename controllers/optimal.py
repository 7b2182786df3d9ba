"""Optimal gap traversal on the sandwiched backlash model, with a gap-size estimate C.

Paper: G. Tao, X. Ma and Y. Ling, "Optimal and nonlinear decoupling control of systems
with sandwiched backlash", Automatica 37, 2001 (thesis ref. [28]); as described in Hu
(2005), sec. 4.3.5 and simulated in Figs. 4.9-4.11 (C = 1, 1.05, 1.1 times the true
half gap c: tracking, a large spike, instability). The paper is not available here;
the thesis gives only the structure, so most of what follows is a reconstruction [R].

Model [T + R]: the sandwiched backlash of thesis eqs. 2.3-2.4 between the gearhead
output (``motor_angle``, theta_m) and the shank (``knee_angle``, theta_l), relative
angle psi = theta_m - theta_l in [-c, c] (psi = +c: the motor pushes the knee up).
Nominal motor J_m theta_m'' = K u - D theta_m' (J_m reflected rotor inertia, K = 10 N m/V,
D = I / T the viscous damping of eq. 4.1's time constant), free shank
I_l theta_l'' = -m g l sin theta_l, and in contact motor and shank as one body, eq. 4.1.

Two modes [T: sec. 4.3.5; R: the details]:

- Contact mode: feedback linearisation of the rigid-contact plant (eq. 4.1 per unit
  inertia, ``controllers.plant``): tau* = (x_d'' + k1 e' + k0 e - f(x)) / b, u = tau*,
  poles at -``omega_n`` (twice). [R] Tao et al. linearise motor + contact + link,
  which has relative degree 3 from u to the knee only when the contact is a
  spring-damper (eq. 2.3: u reaches theta_l''' through the contact damper). On this knee
  the contact is stiff (3e4 N m/rad: 123 Hz against the motor) and deflects 3e-4 rad at
  the rated 10 N m, below the knee encoder's step; the relative-degree-3 law would have
  to compute the contact torque k DZ(psi; C) from encoder angles and the gap estimate,
  which a 1 % error in C changes by ~70 N m. This module therefore uses the rigid-contact
  limit of that law (singular perturbation k -> infinity: relative degree 2; the fast
  contact mode is stable and decays in ~5 ms).
- Backlash mode, entered when the desired backlash output reverses (tau*, low-passed
  with ``reversal_filter_tau``, changes sign by more than ``reversal_hysteresis``): the
  motor crosses the gap from its measured state to the far side psi_f = +-C, minimising
  J = int_0^tf (1 + rho u^2) dt with free final time, soft contact (relative velocity 0
  at psi_f). ``GapTraversal`` solves this in closed form (Pontryagin, see there) and
  the plan is re-solved from the measured state every ``replan_period`` s, except in the
  last ``final_approach`` s, which run open loop [R]. Each sample applies the plan's mean
  over the coming sample (a zero-order hold without the half-sample lag). When the
  plan's t_f has elapsed the law returns to contact mode, trusting the plan [R: Tao's
  mode switch follows the model, not a contact sensor; the knee has none].

The gap estimate C = ``gap_estimate_ratio`` x the nominal half gap (KneeParams'
``total_gap_deg`` / 2) sets only the traversal's target psi_f. With C > c the motor meets
the shank before the plan has braked to zero relative velocity (an impact), and then
stalls against it short of psi_f; a re-solve from there plans a new short crossing to a
target the motor can never reach. The open-loop final approach is what ends such a
chase: if the residual crossing (C - c) takes longer than ``final_approach`` the law
re-plans again and again and keeps hammering the shank. The shorter the final approach,
the softer the contact at C = c (re-solving corrects the model's errors to the end) and
the smaller the gap overestimate that already makes the loop oscillate: this gain, not
in the thesis, moves the boundary between the "spike" and the "instability" of
Figs. 4.10-4.11.

Inspectable state: ``mode`` ("contact" or "backlash"), ``side`` (+1 / -1: which end of
the gap the motor is at or heading for), ``plan`` (the current ``TraversalPlan``),
``traversals`` (count), ``last_tau_star``, ``last_command``, ``diverged``.
The law reads only the observation and nominal KneeParams.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np

from controllers.base import COMMAND_LIMIT, Controller, scalar
from controllers.gains import (
    FRICTION_COMMAND,
    Gain,
    command,
    frequency,
    gain,
    gap_ratio,
    time_constant,
)
from controllers.plant import NominalPlant
from knee_testbed.errors import InvalidInputError

_T_MIN = 1.0e-3
"""Shortest traversal time considered, s."""

_T_MAX = 5.0
"""Longest traversal time considered, s."""


@dataclasses.dataclass(frozen=True)
class TraversalPlan:
    """One solution of the gap-traversal problem: u(t) = P + Q exp(alpha t), 0 <= t <= t_f.

    Times are relative to the plan's start; ``u0`` is the command that keeps the motor
    moving with the shank (the offset of the relative dynamics).

    Parameters
    ----------
    p, q : float
        P and Q of u(t), V.
    t_f : float
        The crossing's duration, s.
    alpha : float
        D / J_m, 1/s.
    beta : float
        K / J_m, rad/s^2 per volt.
    u0 : float
        The command that keeps the motor moving with the shank, V.
    psi0, w0 : float
        The relative angle (rad) and velocity (rad/s) at the start.
    psi_f : float
        The target relative angle, rad (the far gap end, +-C).
    rho : float
        The energy weight of J, 1/V^2.
    """

    p: float
    q: float
    t_f: float
    alpha: float
    beta: float
    u0: float
    psi0: float
    w0: float
    psi_f: float
    rho: float

    def command(self, t: float) -> float:
        """The unconstrained optimal command at a time into the plan.

        Parameters
        ----------
        t : float
            Time into the plan, s.
            Clipped to [0, t_f].

        Returns
        -------
        float
            P + Q exp(alpha t), V.
        """
        t = min(max(t, 0.0), self.t_f)
        return self.p + self.q * math.exp(self.alpha * t)

    def held_command(self, t: float, h: float) -> float:
        """The mean of u over [t, t + h]: the zero-order-hold value with no half-sample lag.

        Parameters
        ----------
        t : float
            Time into the plan, s.
            Clipped to [0, t_f].
        h : float
            The hold, s (shortened to end at t_f).

        Returns
        -------
        float
            The mean command, V (``command(t)`` at or past t_f).
        """
        t = min(max(t, 0.0), self.t_f)
        h = min(h, self.t_f - t)
        if h <= 0.0:
            return self.command(t)
        growth = math.expm1(self.alpha * h) / (self.alpha * h)
        return self.p + self.q * math.exp(self.alpha * t) * growth

    def state(self, t: float) -> tuple[float, float]:
        """Relative angle psi and velocity w at a time into the plan (closed form).

        Parameters
        ----------
        t : float
            Time into the plan, s.

        Returns
        -------
        tuple of float
            (psi in rad, w in rad/s).
        """
        a, b = self.alpha, self.beta
        decay = math.exp(-a * t)
        du = self.p - self.u0
        w = self.w0 * decay + b * du / a * (1.0 - decay) + b * self.q / a * math.sinh(a * t)
        psi = (
            self.psi0
            + self.w0 * (1.0 - decay) / a
            + b * du / a * (t - (1.0 - decay) / a)
            + b * self.q / a**2 * (math.cosh(a * t) - 1.0)
        )
        return psi, w

    def cost(self) -> float:
        """The plan's cost J = int_0^tf (1 + rho u^2) dt.

        Returns
        -------
        float
            J, s.
        """
        return _cost(self.p, self.q, self.t_f, self.alpha, self.rho)

    def hamiltonian(self) -> float:
        """The Hamiltonian at t = 0 (zero on the optimum with free final time).

        Returns
        -------
        float
            H.
        """
        return _hamiltonian(self.p, self.q, self.alpha, self.beta, self.rho, self.w0, self.u0)


def _cost(p: float, q: float, t_f: float, alpha: float, rho: float) -> float:
    grow = math.expm1(alpha * t_f)
    grow2 = math.expm1(2.0 * alpha * t_f)
    energy = p * p * t_f + 2.0 * p * q * grow / alpha + q * q * grow2 / (2.0 * alpha)
    return t_f + rho * energy


def _hamiltonian(
    p: float, q: float, alpha: float, beta: float, rho: float, w0: float, u0: float
) -> float:
    # H = 1 + rho u^2 + l1 w + l2 (-alpha w + beta (u - u0)), with the costates of
    # u = P + Q e^{alpha t}: l1 = -2 rho alpha P / beta, l2(0) = -2 rho (P + Q) / beta.
    u = p + q
    return 1.0 - rho * u * u + 2.0 * rho * u * u0 + 2.0 * rho * alpha / beta * w0 * q


class GapTraversal:
    """Minimum time-plus-energy crossing of the gap by a first-order motor (closed form).

    Relative dynamics over the crossing, with the shank's velocity w_l frozen at its
    measured value and its free acceleration a_l constant [R: re-solving corrects both]:
    psi' = w, w' = -alpha w + beta (u - u0), alpha = D / J_m, beta = K / J_m,
    u0 = (alpha w_l + a_l) / beta. Minimise J = int (1 + rho u^2) dt, t_f free, with
    psi(0), w(0) given and psi(t_f) = psi_f, w(t_f) = 0 (soft contact).

    Pontryagin: l1' = 0, l2' = -l1 + alpha l2, so u* = -beta l2 / (2 rho) = P + Q e^{alpha t}.
    For a given t_f the two terminal conditions are linear in (P, Q); t_f minimises
    J(t_f) (equivalently H = 0, checked by the tests). For w0 = u0 = 0 the command runs
    from +1/sqrt(rho) to -1/sqrt(rho) (the bang-bang u* = +-1/sqrt(rho) of an
    integrator-like motor, with t_f = sqrt(rho) |dv| / k_m). The unconstrained optimum is returned; a caller at a voltage
    limit clips it (the constrained optimum, sat(P + Q e^{alpha t}) with other P, Q, is not
    solved here [R]); at the default rho = 2 a crossing from rest stays within +-0.71 V plus u0.

    Parameters
    ----------
    alpha : float
        D / J_m, 1/s.
    beta : float
        K / J_m, rad/s^2 per volt.
    rho : float
        The energy weight of J, 1/V^2.

    Raises
    ------
    ValueError
        If ``alpha``, ``beta`` or ``rho`` is not positive.
    """

    def __init__(self, alpha: float, beta: float, rho: float) -> None:
        if not (alpha > 0 and beta > 0 and rho > 0):
            raise InvalidInputError("GapTraversal needs positive alpha, beta and rho")
        self.alpha, self.beta, self.rho = alpha, beta, rho
        self.t_max = min(_T_MAX, 300.0 / alpha)

    def coefficients(
        self, t_f: float, psi0: float, w0: float, psi_f: float, u0: float
    ) -> tuple[float, float]:
        """(P, Q) meeting psi(t_f) = psi_f and w(t_f) = 0 for a given t_f.

        Parameters
        ----------
        t_f : float
            The crossing's duration, s.
        psi0, w0 : float
            Relative angle (rad) and velocity (rad/s) at the start.
        psi_f : float
            Target relative angle, rad.
        u0 : float
            The offset of the relative dynamics, V.

        Returns
        -------
        tuple of float
            (P, Q), V.
        """
        a, b = self.alpha, self.beta
        decay = math.exp(-a * t_f)
        ramp = t_f - (1.0 - decay) / a
        m11, m12 = b / a * (1.0 - decay), b / a * math.sinh(a * t_f)
        m21, m22 = b / a * ramp, b / a**2 * (math.cosh(a * t_f) - 1.0)
        r1 = -w0 * decay + b * u0 / a * (1.0 - decay)
        r2 = psi_f - psi0 - w0 * (1.0 - decay) / a + b * u0 / a * ramp
        det = m11 * m22 - m12 * m21
        return (r1 * m22 - m12 * r2) / det, (m11 * r2 - m21 * r1) / det

    def _cost_at(self, t_f: float, psi0: float, w0: float, psi_f: float, u0: float) -> float:
        p, q = self.coefficients(t_f, psi0, w0, psi_f, u0)
        value = _cost(p, q, t_f, self.alpha, self.rho)
        return value if math.isfinite(value) else math.inf

    def solve(self, psi0: float, w0: float, psi_f: float, u0: float = 0.0) -> TraversalPlan:
        """The optimal plan from (psi0, w0) to (psi_f, 0), t_f free.

        Parameters
        ----------
        psi0, w0 : float
            Relative angle (rad) and velocity (rad/s) at the start.
        psi_f : float
            Target relative angle, rad.
        u0 : float
            The offset of the relative dynamics, V (default 0).

        Returns
        -------
        TraversalPlan
            The unconstrained optimum (t_f within 1 ms and 5 s).

        Raises
        ------
        ValueError
            If a boundary value is not finite.
        """
        values = (psi0, w0, psi_f, u0)
        if not all(math.isfinite(v) for v in values):
            raise InvalidInputError("GapTraversal.solve: non-finite boundary values")
        # J(t_f) is unimodal in log t_f: a coarse grid brackets the minimum, Brent refines.
        grid = np.geomspace(_T_MIN, self.t_max, 24)
        costs = [self._cost_at(float(t), *values) for t in grid]
        k = int(np.argmin(costs))
        low, high = math.log(grid[max(k - 1, 0)]), math.log(grid[min(k + 1, len(grid) - 1)])
        if high > low:
            # Here, not at the top: scipy.optimize takes 0.1 CPU s to import, and every
            # process that lists the laws (each command, each pool worker) imports this module.
            from scipy.optimize import minimize_scalar

            best = minimize_scalar(
                lambda z: self._cost_at(math.exp(z), *values),
                bounds=(low, high),
                method="bounded",
                options={"xatol": 1e-7},
            )
            t_f = math.exp(best.x) if best.fun <= costs[k] else float(grid[k])
        else:
            t_f = float(grid[k])
        p, q = self.coefficients(t_f, *values)
        return TraversalPlan(p, q, t_f, self.alpha, self.beta, u0, psi0, w0, psi_f, self.rho)


class OptimalGapTraversal(Controller):
    """Tao, Ma & Ling's two-mode law: contact-mode linearisation, optimal gap crossing."""

    name = "optimal"
    GAINS: Mapping[str, Gain] = {
        "gap_estimate_ratio": gap_ratio(
            1.0,
            "gap estimate C relative to the nominal half gap total_gap_deg / 2 (Figs. 4.9-4.11)",
        ),
        "rho": gain(
            2.0,
            "1/V^2",
            "energy weight in J = int (1 + rho u^2) dt [R]",
            0.0,
            1.0 / FRICTION_COMMAND**2,
            "above it the optimal command 1/sqrt(rho) is below the 0.02 V that overcomes the"
            " gearhead's 0.2 N m of friction (models/README.md)",
            low_inclusive=False,
        ),
        "omega_n": frequency(10.0, "rad/s", "contact-mode closed-loop poles (double) [R]"),
        "replan_period": time_constant(0.005, "re-solve the traversal every this many s [R]"),
        "final_approach": time_constant(
            0.015, "last part of a traversal run open loop (no re-solve) [R]", zero=True
        ),
        "reversal_filter_tau": time_constant(
            0.02, "low-pass time constant of tau* for the reversal decision [R]", zero=True
        ),
        "reversal_hysteresis": command(
            0.01, "tau* must reverse by this much to start a traversal [R]"
        ),
        "output_limit": command(COMMAND_LIMIT, "command limit", zero=False),
    }

    def reset(self) -> None:
        """Builds the nominal motor and the gap estimate; starts with no plan, mode "start"."""
        # Gains as plain attributes: the control loop reads them every sample.
        vars(self).update(self.gains)
        p = self.params
        self.plant = NominalPlant.from_params(p)
        self.motor_inertia = p.motor_armature
        self.shank_inertia = p.shank_inertia_about_knee
        damping = self.plant.inertia / p.motor_time_constant
        self.alpha = damping / self.motor_inertia
        self.beta = self.plant.torque_at_1v / self.motor_inertia
        self.half_gap = math.radians(p.total_gap_deg) / 2.0
        self.gap_estimate = self.gap_estimate_ratio * self.half_gap
        self.traversal = GapTraversal(self.alpha, self.beta, self.rho)
        self.k1, self.k0 = 2.0 * self.omega_n, self.omega_n**2
        self.time = 0.0
        self.mode = "start"
        self.side = 1
        self.plan: TraversalPlan | None = None
        self.plan_start = 0.0
        self.last_replan = 0.0
        self.traversals = 0
        self.tau_filtered: float | None = None
        self.last_tau_star = 0.0
        self.last_command = 0.0
        self.diverged = False

    # Parts of the law, usable on their own.
    def tau_star(self, x1: float, x2: float, ref: float, ref_vel: float, ref_acc: float) -> float:
        """The contact-mode linearising command on the rigid-contact plant, eq. 4.1.

        Parameters
        ----------
        x1, x2 : float
            Knee angle (rad) and velocity (rad/s).
        ref, ref_vel, ref_acc : float
            Reference angle (rad), velocity (rad/s) and acceleration (rad/s^2).

        Returns
        -------
        float
            tau*, V (unclipped).
        """
        v = ref_acc + self.k1 * (ref_vel - x2) + self.k0 * (ref - x1)
        return (v - self.plant.drift(x1, x2)) / self.plant.b

    def plan_traversal(
        self, theta_m: float, omega_m: float, theta_l: float, omega_l: float
    ) -> TraversalPlan:
        """Solves the crossing to the far side psi_f = side * C from the measured state.

        Parameters
        ----------
        theta_m, omega_m : float
            Motor angle (rad) and velocity (rad/s).
        theta_l, omega_l : float
            Knee angle (rad) and velocity (rad/s).

        Returns
        -------
        TraversalPlan
            The plan, its times from now.
        """
        a_l = -self.plant.gravity_torque * math.sin(theta_l) / self.shank_inertia
        u0 = (self.alpha * omega_l + a_l) / self.beta
        return self.traversal.solve(
            theta_m - theta_l, omega_m - omega_l, self.side * self.gap_estimate, u0
        )

    def _start_traversal(self, obs: tuple[float, float, float, float]) -> None:
        self.mode = "backlash"
        self.traversals += 1
        self._replan(obs)

    def _replan(self, obs: tuple[float, float, float, float]) -> None:
        self.plan = self.plan_traversal(*obs)
        self.plan_start = self.time
        self.last_replan = self.time

    reads_floats = True  # control reads the observation through scalar alone

    def control(self, observation: Mapping[str, np.ndarray]) -> float:
        """Contact-mode tau*, or the traversal plan's held command while crossing.

        Starts a traversal when tau* reverses, re-plans every ``replan_period`` outside
        the final approach, and updates ``mode``, ``side``, ``plan`` and ``last_*``; a
        non-finite observation gives 0 V and sets ``diverged``.

        Parameters
        ----------
        observation : mapping of str to numpy.ndarray
            The task's observation (``knee_testbed.tasks.knee.OBSERVATION_KEYS``).

        Returns
        -------
        float
            The command, V, within +-``output_limit``.
        """
        keys = ("motor_angle", "motor_velocity", "knee_angle", "knee_velocity")
        obs = tuple(scalar(observation, k) for k in keys)
        ref = (
            scalar(observation, "reference"),
            scalar(observation, "reference_velocity"),
            scalar(observation, "reference_acceleration"),
        )
        if not all(math.isfinite(v) for v in obs + ref):
            self.diverged = True
            self.last_command = 0.0
            return 0.0
        theta_m, omega_m, theta_l, omega_l = obs
        tau = self.tau_star(theta_l, omega_l, *ref)
        self.last_tau_star = tau
        if self.tau_filtered is None or self.reversal_filter_tau <= 0:
            self.tau_filtered = tau
        else:
            gain = self.dt / (self.reversal_filter_tau + self.dt)
            self.tau_filtered += gain * (tau - self.tau_filtered)

        if self.mode == "start":
            # Which end of the gap is the motor at? Contact if within 10 % of the gap end.
            self.side = 1 if self.tau_filtered >= 0 else -1
            psi = theta_m - theta_l
            if self.side * psi >= 0.9 * self.gap_estimate:
                self.mode = "contact"
            else:
                self._start_traversal(obs)

        if self.side * self.tau_filtered < -self.reversal_hysteresis:
            # The desired backlash output has reversed: cross to the other side.
            self.side = -self.side
            self._start_traversal(obs)

        command = tau
        if self.mode == "backlash" and self.plan is not None:
            elapsed = self.time - self.plan_start
            remaining = self.plan.t_f - elapsed
            if remaining <= 0.0:
                self.mode = "contact"
            else:
                if (
                    self.time - self.last_replan >= self.replan_period - 1e-12
                    and remaining > self.final_approach
                ):
                    self._replan(obs)
                    elapsed = 0.0
                command = self.plan.held_command(elapsed, self.dt)
        if not math.isfinite(command):
            self.diverged = True
            command = 0.0
        command = min(max(command, -self.output_limit), self.output_limit)
        self.last_command = command
        self.time += self.dt
        return command
