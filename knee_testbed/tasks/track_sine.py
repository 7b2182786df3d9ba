"""``track_sine``: track a sine about the hanging position (thesis sec. 4.4)."""

from __future__ import annotations

import dataclasses
import math

from knee_testbed.tasks.knee import KneeTask
from knee_testbed.tasks.registry import TaskArguments, argument, register

_SWING = "the shank is horizontal at 90 deg"


@dataclasses.dataclass(frozen=True)
class TrackSineArguments(TaskArguments):
    """``track_sine``: r(t) = A sin(2 pi t / P) about the hanging position."""

    amplitude_deg: float = argument(30.0, "deg", 0.0, 90.0, "amplitude A of the sine", _SWING)
    period: float = argument(
        60.0, "s", 0.0, math.inf, "period P of the sine", "any positive period", strict=True
    )


@register(
    "track_sine",
    kind="tracking",
    arguments=TrackSineArguments,
    default_duration=100.0,
    gym_id="knee_testbed/TrackSine-v0",
    # A whole period in a 2 s episode (the default 60 s sine moves 3 deg in 1 s); a policy
    # learns from every start in the gaps (the runs' default is the thesis's, closed).
    gym_arguments={"period": 2.0, "start_spread": 1.0},
    doc="track a sine about the hanging position (thesis sec. 4.4: 100 s runs)",
)
class TrackSine(KneeTask):
    """Track r(t) = A sin(2 pi t / P) about the hanging position (``TrackSineArguments``).

    Parameters
    ----------
    params : KneeParams
        The plant's parameters.
    fidelity : Fidelity
        The level, resolved.
    random : int or numpy.random.RandomState, optional
        The episode's seed.
    arguments : TrackSineArguments, optional
        The task's arguments (default ``TrackSineArguments()``).

    Raises
    ------
    InvalidInputError
        If ``arguments`` is not a ``TrackSineArguments`` (``argument="arguments"``).
    """

    def __init__(self, params, fidelity, random=None, arguments=None):
        super().__init__(params, fidelity, random, arguments)
        self.amplitude = math.radians(self.arguments.amplitude_deg)
        self.omega = 2 * math.pi / self.arguments.period

    def reference(self, t: float) -> tuple[float, float, float]:
        """The sine and its two derivatives at ``t``.

        Parameters
        ----------
        t : float
            Simulation time, s.

        Returns
        -------
        tuple of float
            Angle (rad), velocity (rad/s) and acceleration (rad/s^2).
        """
        a, w = self.amplitude, self.omega
        sine = math.sin(w * t)
        return a * sine, a * w * math.cos(w * t), -a * w * w * sine
