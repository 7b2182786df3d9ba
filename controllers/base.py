"""The policy protocol shared by every control law, and gain validation.

A controller is a dm_control policy: ``action = controller(time_step)`` returns the
motor command in volts for the observation in ``time_step``, and ``reset()`` clears its
state between episodes. Controllers see only the observation (encoder angles, their
filtered velocities, the reference and its first two derivatives) and the nominal
model parameters they are given (``KneeParams``); never the simulator's state.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from knee_testbed.errors import InvalidInputError
from knee_testbed.params import KneeParams


@dataclasses.dataclass(frozen=True)
class Gain:
    """A gain's default, the range a law accepts, and a one-line description."""

    default: float
    doc: str
    low: float = -math.inf
    high: float = math.inf
    low_inclusive: bool = True


def positive(default: float, doc: str) -> Gain:
    return Gain(default, doc, low=0.0, low_inclusive=False)


def non_negative(default: float, doc: str) -> Gain:
    return Gain(default, doc, low=0.0)


def validate_gains(
    name: str, spec: Mapping[str, Gain], given: Mapping[str, Any]
) -> dict[str, float]:
    """Defaults overridden by ``given``; raises ValueError naming a bad or unknown gain."""
    unknown = sorted(set(given) - set(spec))
    if unknown:
        raise InvalidInputError(
            f"unknown gain for controller {name!r} (gains: {', '.join(spec) or 'none'})",
            argument=unknown[0],
        )
    gains: dict[str, float] = {}
    for key, gain in spec.items():
        value = given.get(key, gain.default)
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
            raise InvalidInputError(f"gain must be a number, got {value!r}", argument=key)
        value = float(value)
        if not math.isfinite(value):
            raise InvalidInputError(f"gain must be finite, got {value!r}", argument=key)
        below = value < gain.low if gain.low_inclusive else value <= gain.low
        if below or value > gain.high:
            low = "[" if gain.low_inclusive else "("
            raise InvalidInputError(
                f"gain {value!r} is outside {low}{gain.low}, {gain.high}]", argument=key
            )
        gains[key] = value
    return gains


COMMAND_LIMIT = 1.0
"""The knee motor's command range, +-1 V (thesis sec. 4.2.2; the model's ``ctrlrange``):
every policy's action is clipped to it, and every law's ``output_limit`` defaults to it."""


class Controller:
    """Base class: validated gains, the control period, and the observation helpers.

    Subclasses set ``name`` and ``GAINS`` and implement ``reset`` and ``control``.
    """

    name: ClassVar[str] = ""
    GAINS: ClassVar[Mapping[str, Gain]] = {}

    def __init__(self, params: KneeParams | None = None, **gains: Any) -> None:
        self.params = params or KneeParams()
        self.gains = validate_gains(self.name, self.GAINS, gains)
        self.dt = self.params.control_period
        self.reset()

    def __getattr__(self, key: str) -> float:
        gains = self.__dict__.get("gains", {})
        if key in gains:
            return gains[key]
        raise AttributeError(key)

    def reset(self) -> None:
        """Clears the controller's internal state."""

    def control(self, observation: Mapping[str, np.ndarray]) -> float:
        raise NotImplementedError

    def __call__(self, time_step) -> np.ndarray:
        command = float(self.control(time_step.observation))
        # Python's max/min keep a NaN in first place: a law that blew up stays visible.
        return np.array([min(max(command, -COMMAND_LIMIT), COMMAND_LIMIT)])


def scalar(observation: Mapping[str, np.ndarray], key: str) -> float:
    return float(observation[key][0])
