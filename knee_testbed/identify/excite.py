"""An identification experiment: slow motor sweeps across the gap in both directions.

As one measures the play of a robot's joint by hand: with the shank hanging, the motor
is driven along a triangle of angle (down, up, down) at a constant speed, each leg long
enough to cross the whole gap and lift the shank ``lift_deg`` beyond it. The sweep
needs only the nominal gap (``KneeParams.total_gap_deg``, to size the legs, with
``margin`` for an error in it), and the motor follows it under a PD servo on the motor
encoder alone. Each end of the gap is met twice, once on the way out and once on the way
back, which the motor-only estimate needs (both directions of motion at each end).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from knee_testbed.identify.encoders import from_encoders
from knee_testbed.identify.estimate import GapEstimate
from knee_testbed.identify.motor import from_motor
from knee_testbed.params import KneeParams
from knee_testbed.tasks import load

SERVO_KP = 20.0
"""Motor-angle servo gain, V/rad: 200 N m/rad against the free motor's 0.058 kg m^2."""

SERVO_KD = 0.5
"""Motor-rate servo gain, V s/rad: about critical damping of the free motor."""


@dataclasses.dataclass(frozen=True)
class Excitation:
    """The estimate, the simulated time the experiment took (s), its log, and the
    environment it ran on (whose physics and task hold the true gap, for checking)."""

    estimate: GapEstimate
    duration: float
    log: dict[str, np.ndarray]
    environment: Any


def sweep_reference(t: float, start: float, amplitude: float, speed: float) -> tuple[float, float]:
    """Motor angle and rate of the sweep start -> start - A -> start + A -> start - A."""
    leg = amplitude / speed
    if t < leg:
        return start - speed * t, -speed
    if t < 3 * leg:
        return start - amplitude + speed * (t - leg), speed
    if t < 5 * leg:
        return start + amplitude - speed * (t - 3 * leg), -speed
    return start - amplitude, 0.0


def excite(
    fidelity: str = "full",
    *,
    params: KneeParams | None = None,
    seed: int = 0,
    motor_only: bool = False,
    speed: float = 0.6,
    lift_deg: float = 20.0,
    margin: float = 1.15,
) -> Excitation:
    """Runs the sweep on ``knee_testbed.load("hold", ...)`` and identifies the gap.

    ``speed`` (rad/s) is the motor's sweep rate; ``params`` the plant's (and nominal)
    parameters. The log holds ``t``, ``u``, ``motor_encoder``, ``knee_encoder``.
    """
    params = params or KneeParams()
    if not (speed > 0 and lift_deg > 0 and margin >= 1):
        raise ValueError("excite: speed and lift_deg must be positive, margin at least 1")
    amplitude = math.radians(margin * params.total_gap_deg + lift_deg)
    duration = 5 * amplitude / speed + 0.2
    env = load(
        "hold",
        fidelity=fidelity,
        params=params,
        seed=seed,
        task_kwargs={"angle_deg": 0.0},
        environment_kwargs={"time_limit": duration},
    )
    step = env.reset()
    start = float(step.observation["motor_angle"][0])
    h = env.control_timestep()
    rows = []
    while not step.last():
        t = len(rows) * h
        motor = float(step.observation["motor_angle"][0])
        rate = float(step.observation["motor_velocity"][0])
        knee = float(step.observation["knee_angle"][0])
        target, target_rate = sweep_reference(t, start, amplitude, speed)
        u = SERVO_KP * (target - motor) + SERVO_KD * (target_rate - rate)
        u = min(max(u, -1.0), 1.0)
        rows.append((t, u, motor, knee))
        step = env.step(np.array([u]))
    t, u, motor, knee = (np.array(column) for column in zip(*rows, strict=True))
    log = {"t": t, "u": u, "motor_encoder": motor, "knee_encoder": knee}
    estimate = from_motor(t, u, motor, params) if motor_only else from_encoders(t, motor, knee)
    return Excitation(estimate, float(t[-1] + h), log, env)
