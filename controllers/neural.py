"""Neural-network backlash compensation by dynamic inversion, with Hebbian tuning.

Paper: R. R. Selmic and F. L. Lewis, "Neural net backlash compensation with Hebbian
tuning using dynamic inversion", Automatica 37(8), 2001 (thesis ref. [47]); as used in
Hu (2005), sec. 4.3.4, Fig. 4.8, gains of Table 4.4. The paper is not available here:
[T] marks what the thesis states, [P] the published form as reproduced in the
literature (and in the authors' patent US 6,611,823), [R] reconstructions.

Outer loop [P] (backstepping on the knee, eq. 4.1 per unit inertia,
``controllers.plant``: x2' = f(x) + b tau, tau the torque the motor delivers to the
shank, in volts of the 10 N m/V actuator):

    e = x_d - x1,  r = e' + lambda e,
    tau_des = (x_d'' + lambda e' - f(x)) / b + K_v r        (K_v in V s/rad [R]),

so that r' = -b K_v r + b tau_err - f_err with tau_err = tau_des - tau.

Backlash compensator [P] (Fig. 4.8, the dotted box): a dynamic inversion. The backlash
is tau' = B(tau, u, u') = u' + B_err (slope 1 [R]: 1 V of command is 1 V of torque in
contact); the command u is integrated from the pseudo-control

    u' = phi = tau_des_f' + K_b tau_err + r + y_nn + v2,
    y_nn = W' sigma(V' x_nn),  v2 = (K_z1 ||W||_F + K_z2 ||V||_F + K_z3 Z_m) tau_err,

tau_des_f' a filtered derivative of tau_des (time constant ``derivative_tau`` [P: the
paper's "practical filtered derivative"]). The signs [R] follow from the Lyapunov
function L = r^2 / (2 b) + tau_err^2 / 2 + tr(W_err' S^-1 W_err) / 2 with the NN
modelling -B_err: the r term cancels the cross term r tau_err, v2 adds damping to
tau_err (the published v2 = -K_Z (...) tau_err carries the opposite sign convention for
tau_err).

Hebbian tuning [P], integrated with forward Euler at the control rate:

    W' = S sigma tau_err - k S |tau_err| W,
    V' = -T |tau_err| x_nn sigma' - k T |tau_err| V,

W(0) = 0 (the NN starts silent and the loop is the PD + dynamic inversion), V(0)
uniform in [-``init_scale``, ``init_scale``] from ``seed``; sigma the logistic sigmoid,
``hidden`` units [T: 10]; x_nn = [1, x1, x2, r, tau_des, tau, tau_err, u] [R].

Reconstructions specific to this knee [R]:

- tau is not measured on NUSBIP-I (no torque or current sensor, sec. 4.2.2). It is
  estimated by inverting the nominal plant on a filtered derivative of the knee
  velocity: tau_hat = (x2'_f - f(x)) / b, with the same ``derivative_tau``. On the
  ``full`` fidelity the knee velocity is a filtered difference of a quantised encoder,
  so its derivative is noisy, and the compensator's gain on tau_err (K_b + v2's
  K_z3 Z_m = 50 1/s at Table 4.4's gains) passes that noise into the command's rate.
  On every fidelity the same gain acts on the gap itself: while the motor crosses it
  tau_hat stays near 0 and u winds up towards the limit; the impact at the far end is a
  spike in tau_hat, which reverses u within tens of ms and sends the motor back across
  the gap. Plot ``last_command``, ``last_tau_hat`` and ``motor_angle`` to see whether
  that cycle sustains itself (the thesis's "jitter"); K_z3 sets its loop gain.
- Table 4.4 gives three robust gains K_z1, K_z2, K_z3 whose split is not recoverable;
  here they weight the two layers' norms and the bound Z_m (the published single K_Z
  with ||Z||_F <= ||W||_F + ||V||_F when all three are equal).
- The thesis's outer robust term v1 is omitted (no bound is given for it).
- The command is limited to +-``output_limit`` V and the integrator is clamped there
  (anti-windup); non-finite values reset the compensator (``diverged`` is set).

The thesis found that on the real knee this law "only made the motor jitter" (sec.
4.4.1): its command changes faster than the motor can follow. To let a user see why,
the law keeps its internal signals of the last sample: ``last_tau_des``,
``last_tau_hat``, ``last_tau_error``, ``last_nn_output``, ``last_robust_term``,
``last_rate`` (phi = u'), ``last_command``, and the weights' norms ``w_norm`` and
``v_norm``. It reads only the observation and nominal KneeParams.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from controllers.base import COMMAND_LIMIT, Controller, scalar
from controllers.gains import (
    Gain,
    adaptation,
    command,
    frequency,
    gain,
    rate_gain,
    time_constant,
)
from controllers.plant import NominalPlant
from knee_testbed.errors import InvalidInputError

N_INPUTS = 8
"""Length of x_nn = [1, x1, x2, r, tau_des, tau_hat, tau_err, u]."""

_WEIGHT_LIMIT = 1.0e3
"""Frobenius norm at which a layer's weights are scaled back (a numerical guard) [R]."""


def sigmoid(z: np.ndarray) -> np.ndarray:
    """The logistic sigmoid 1 / (1 + exp(-z)) (scipy's expit: overflow-safe).

    Parameters
    ----------
    z : numpy.ndarray
        Any shape.

    Returns
    -------
    numpy.ndarray
        Element-wise, in (0, 1).
    """
    # Here, not at the top: scipy.special takes 0.2 CPU s to import, and every process that
    # lists the laws (each command, each pool worker) imports this module; once imported,
    # the statement costs 0.16 us a call.
    from scipy.special import expit

    return expit(z)


class HebbianNetwork:
    """Two-layer NN y = W' sigma(V' x) with Selmic & Lewis's Hebbian tuning law.

    Parameters
    ----------
    n_inputs : int
        Length of x.
    n_hidden : int
        Hidden units.
    init_scale : float
        V(0) is uniform in [-init_scale, init_scale]; W(0) = 0.
    seed : int
        Seed of V(0) (``numpy.random.default_rng``).
    """

    def __init__(self, n_inputs: int, n_hidden: int, init_scale: float, seed: int) -> None:
        self.n_inputs, self.n_hidden = n_inputs, n_hidden
        self.init_scale, self.seed = init_scale, seed
        self.reset()

    def reset(self) -> None:
        """Draws V(0) again from the seed and silences the output layer (W = 0)."""
        rng = np.random.default_rng(self.seed)
        self.V = rng.uniform(-self.init_scale, self.init_scale, size=(self.n_inputs, self.n_hidden))
        self.W = np.zeros(self.n_hidden)
        self.hidden = sigmoid(np.zeros(self.n_hidden))

    def output(self, x: np.ndarray) -> float:
        """y = W' sigma(V' x); keeps sigma for the update.

        Parameters
        ----------
        x : numpy.ndarray
            The input, shape (n_inputs,).

        Returns
        -------
        float
            The output y.
        """
        self.hidden = sigmoid(x @ self.V)
        return float(self.W @ self.hidden)

    def update(
        self, x: np.ndarray, error: float, dt: float, s: float, t: float, k: float
    ) -> tuple[float, float]:
        """One Euler step of W' = S sigma e - k S |e| W, V' = -T |e| x sigma' - k T |e| V.

        Uses the hidden layer of the last ``output``. A layer whose Frobenius norm passes
        1e3 is scaled back to it (a numerical guard).

        Parameters
        ----------
        x : numpy.ndarray
            The input of the last ``output``, shape (n_inputs,).
        error : float
            The error e the tuning acts on (tau_err), V.
        dt : float
            The step, s.
        s, t : float
            The tuning rates S and T of the second and first layer.
        k : float
            The e-modification rate.

        Returns
        -------
        tuple of float
            The new Frobenius norms of W and V (at most 1e3).
        """
        size = abs(error)
        self.W *= 1.0 - dt * k * s * size
        self.W += (dt * s * error) * self.hidden
        self.V *= 1.0 - dt * k * t * size
        self.V -= x[:, None] * ((dt * t * size) * self.hidden)
        w_norm, v_norm = self.norms()
        if w_norm > _WEIGHT_LIMIT:
            self.W = self.W * (_WEIGHT_LIMIT / w_norm)
        if v_norm > _WEIGHT_LIMIT:
            self.V = self.V * (_WEIGHT_LIMIT / v_norm)
        return min(w_norm, _WEIGHT_LIMIT), min(v_norm, _WEIGHT_LIMIT)

    def norms(self) -> tuple[float, float]:
        """Frobenius norms of W and V.

        Returns
        -------
        tuple of float
            (||W||_F, ||V||_F).
        """
        w, v = self.W, self.V.ravel()
        return math.sqrt(w.dot(w)), math.sqrt(v.dot(v))


def _robust(default: float, doc: str) -> Gain:
    """A robust gain: a rate per unit of weight norm (K_b + K_z3 Z_m is 50 1/s)."""
    return frequency(default, "1/s", doc, zero=True)


def _hundredfold(default: float, doc: str) -> Gain:
    return gain(default, "-", doc, 0.0, 100 * default, "[R] up to a hundred times Table 4.4's")


class NeuralBacklash(Controller):
    """Selmic & Lewis's NN backlash inversion with Hebbian tuning (thesis sec. 4.3.4)."""

    name = "neural"
    GAINS: Mapping[str, Gain] = {
        "lam": frequency(0.1, "1/s", "lambda in r = e' + lambda e (Table 4.4)"),
        "kv": rate_gain(0.1, "K_v, outer-loop gain on r (Table 4.4)", zero=False),
        "kb": frequency(0.1, "1/s", "K_b, compensator gain on tau_err (Table 4.4)"),
        "kz1": _robust(5.0, "K_z1, robust gain on ||W||_F (Table 4.4; split [R])"),
        "kz2": _robust(2.0, "K_z2, robust gain on ||V||_F (Table 4.4; split [R])"),
        "kz3": _robust(5.0, "K_z3, robust gain on Z_m (Table 4.4; split [R])"),
        "zm": _hundredfold(10.0, "Z_m, bound on the ideal weights' norm (Table 4.4)"),
        "k": _hundredfold(0.001, "k, e-modification rate of the Hebbian law (Table 4.4)"),
        "learning_rate_w": adaptation(
            1.0, "S, second-layer tuning rate (Table 4.4: unit)", zero=False
        ),
        "learning_rate_v": adaptation(
            1.0, "T, first-layer tuning rate (Table 4.4: unit)", zero=False
        ),
        "hidden": gain(
            10.0,
            "-",
            "number of hidden units (Table 4.4)",
            1.0,
            200.0,
            "[R] up to twenty times Table 4.4's 10 (each costs time at the control rate)",
        ),
        "derivative_tau": time_constant(
            0.01, "time constant of the filtered derivatives of tau_des and x2 [R]"
        ),
        "init_scale": gain(
            1.0,
            "-",
            "V(0) uniform in [-init_scale, init_scale] [R]",
            0.0,
            100.0,
            "[R] a hundred times the default: beyond, every sigmoid starts saturated",
        ),
        "seed": gain(
            0.0, "-", "seed of V(0)", 0.0, 2.0**32 - 1, "numpy's RandomState takes up to 2^32 - 1"
        ),
        "output_limit": command(COMMAND_LIMIT, "command limit", zero=False),
    }

    def __init__(self, params=None, **gains) -> None:
        for key in ("hidden", "seed"):
            value = gains.get(key)
            if isinstance(value, (int, float)) and math.isfinite(value) and value != int(value):
                raise InvalidInputError(f"must be a whole number, got {value!r}", argument=key)
        super().__init__(params, **gains)

    def reset(self) -> None:
        """Starts the network and the compensator from rest (u = 0, W = 0, V(0) from ``seed``)."""
        # Gains as plain attributes: the control loop reads them 20 times a sample.
        vars(self).update(self.gains)
        self.plant = NominalPlant.from_params(self.params)
        self.network = HebbianNetwork(N_INPUTS, int(self.hidden), self.init_scale, int(self.seed))
        self._inputs = np.ones(N_INPUTS)
        self.command = 0.0
        self.previous_velocity: float | None = None
        self.previous_tau_des: float | None = None
        self.acceleration = 0.0
        self.tau_des_rate = 0.0
        self.diverged = False
        self.last_tau_des = 0.0
        self.last_tau_hat = 0.0
        self.last_tau_error = 0.0
        self.last_nn_output = 0.0
        self.last_robust_term = 0.0
        self.last_rate = 0.0
        self.last_command = 0.0
        self.w_norm, self.v_norm = self.network.norms()

    # Parts of the law, usable on their own.
    def tau_desired(
        self,
        x1: float,
        x2: float,
        ref: float,
        ref_vel: float,
        ref_acc: float,
        drift: float | None = None,
    ) -> tuple[float, float]:
        """The backstepping outer loop: the torque the knee should get.

        Parameters
        ----------
        x1, x2 : float
            Knee angle (rad) and velocity (rad/s).
        ref, ref_vel, ref_acc : float
            Reference angle (rad), velocity (rad/s) and acceleration (rad/s^2).
        drift : float, optional
            f(x), rad/s^2, if already computed (default: the nominal plant's).

        Returns
        -------
        tuple of float
            (tau_des in V of torque, the filtered error r in rad/s).
        """
        e, e_dot = ref - x1, ref_vel - x2
        r = e_dot + self.lam * e
        f = self.plant.drift(x1, x2) if drift is None else drift
        tau_des = (ref_acc + self.lam * e_dot - f) / self.plant.b + self.kv * r
        return tau_des, r

    def robust_term(self, tau_error: float) -> float:
        """v2 = (K_z1 ||W||_F + K_z2 ||V||_F + K_z3 Z_m) tau_err, at the current weights.

        Parameters
        ----------
        tau_error : float
            tau_des - tau_hat, V.

        Returns
        -------
        float
            v2, a term of the command's rate, V/s.
        """
        return (self.kz1 * self.w_norm + self.kz2 * self.v_norm + self.kz3 * self.zm) * tau_error

    def _filtered_rate(self, value: float, previous: float | None, state: float) -> float:
        if previous is None:
            return 0.0
        gain = self.dt / (self.derivative_tau + self.dt)
        return state + gain * ((value - previous) / self.dt - state)

    reads_floats = True  # control reads the observation through scalar alone

    def control(self, observation: Mapping[str, np.ndarray]) -> float:
        """The integrated command u after one step of u' = phi; the weights tune.

        Updates the ``last_*`` signals; a non-finite observation or state restarts the
        compensator from rest and sets ``diverged``.

        Parameters
        ----------
        observation : mapping of str to numpy.ndarray
            The task's observation (``knee_testbed.tasks.knee.OBSERVATION_KEYS``).

        Returns
        -------
        float
            The command, V, within +-``output_limit``.
        """
        x1 = scalar(observation, "knee_angle")
        x2 = scalar(observation, "knee_velocity")
        ref = scalar(observation, "reference")
        ref_vel = scalar(observation, "reference_velocity")
        ref_acc = scalar(observation, "reference_acceleration")
        if not all(math.isfinite(v) for v in (x1, x2, ref, ref_vel, ref_acc)):
            return self._diverge()

        drift = self.plant.drift(x1, x2)
        tau_des, r = self.tau_desired(x1, x2, ref, ref_vel, ref_acc, drift)
        self.acceleration = self._filtered_rate(x2, self.previous_velocity, self.acceleration)
        self.tau_des_rate = self._filtered_rate(tau_des, self.previous_tau_des, self.tau_des_rate)
        self.previous_velocity, self.previous_tau_des = x2, tau_des
        tau_hat = (self.acceleration - drift) / self.plant.b
        tau_error = tau_des - tau_hat

        x_nn = self._inputs
        x_nn[1:] = (x1, x2, r, tau_des, tau_hat, tau_error, self.command)
        y_nn = self.network.output(x_nn)
        v2 = self.robust_term(tau_error)
        rate = self.tau_des_rate + self.kb * tau_error + r + y_nn + v2
        command = self.command + self.dt * rate
        norms = self.network.update(
            x_nn, tau_error, self.dt, self.learning_rate_w, self.learning_rate_v, self.k
        )
        if not (math.isfinite(command) and math.isfinite(norms[0]) and math.isfinite(norms[1])):
            return self._diverge()
        # Anti-windup: the integrator state is clamped at the command limit.
        self.command = min(max(command, -self.output_limit), self.output_limit)

        self.last_tau_des, self.last_tau_hat, self.last_tau_error = tau_des, tau_hat, tau_error
        self.last_nn_output, self.last_robust_term, self.last_rate = y_nn, v2, rate
        self.last_command = self.command
        self.w_norm, self.v_norm = norms
        return self.command

    def _diverge(self) -> float:
        """Non-finite input or state: flag it and restart the compensator from rest."""
        self.network.reset()
        self.w_norm, self.v_norm = self.network.norms()
        self.command = 0.0
        self.previous_velocity = self.previous_tau_des = None
        self.acceleration = self.tau_des_rate = 0.0
        self.diverged = True
        self.last_command = 0.0
        return 0.0
