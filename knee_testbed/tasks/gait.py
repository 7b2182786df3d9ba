"""``gait``: track a walking knee's flexion profile, scaled to this leg's range and speed.

The profile is measured gait data (``data/gait_knee_flexion.csv``: the mean knee flexion
over one gait cycle of typically developing children walking at their free speed, every
2 % of the cycle; Schwartz, Rozumalski and Trost, "The effect of walking speed on the
gait of typically developing children", J. Biomech. 41(8), 2008, supplementary data).
How it is scaled:

- **Shape.** A periodic cubic spline through the 50 samples from 0 to 98 % of the cycle,
  closed at 100 % by the 0 % sample (the table's 100 % sample, 5.37 deg, lies 0.18 deg
  from its 0 % one, inside the 5.7 deg standard deviation): smooth, with a velocity and
  an acceleration the laws' feedforward can use.
- **Range.** The profile's least and most flexion (3.95 and 59.15 deg) map to -A and +A
  about the hanging position, A = ``amplitude_deg`` (30 deg: the thesis's sine, sec. 4.4,
  tracks +-30 deg about hanging); the leg's gravity is symmetric about hanging, so the
  sign of flexion is a choice (flexion positive).
- **Speed.** The period P of one cycle (default 6 s) is set so that the profile's fastest
  point (its slope, 375 deg per cycle at A = 30 deg) moves the knee at under a quarter of
  the speed 1 V gives it against the motor's damping (b T = 4.79 rad/s,
  controllers/README.md): 375 / 6 = 62.5 deg/s, 23 % of 274 deg/s, leaving the rest of
  the +-1 V for gravity (0.41 V at 30 deg) and the acceleration (peak 189 deg/s^2 at
  6 s, 0.14 V). A child's free-speed stride lasts about a second: the reference is a
  walking knee slowed to what this actuator can follow.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from importlib import resources

import numpy as np

from knee_testbed.tasks.knee import KneeTask
from knee_testbed.tasks.registry import TaskArguments, argument, register

PROFILE_FILE = "data/gait_knee_flexion.csv"
"""The measured profile, in this package (its source in the file's header)."""


def read_profile() -> tuple[np.ndarray, np.ndarray]:
    """The measured knee flexion over one gait cycle.

    Returns
    -------
    phase : numpy.ndarray
        Share of the gait cycle, 0 to 1, every 0.02 (51 samples).
    flexion : numpy.ndarray
        Mean knee flexion, deg.
    """
    text = resources.files("knee_testbed.tasks").joinpath(PROFILE_FILE).read_text()
    rows = [line for line in text.splitlines() if line and not line.startswith("#")][1:]
    table = np.array([[float(cell) for cell in row.split(",")[:2]] for row in rows])
    return table[:, 0] / 100.0, table[:, 1]


@functools.cache
def _unit_profile() -> tuple[list[list[float]], float]:
    """The spline's pieces on [0, 1), scaled to [-1, 1]: per piece the coefficients of
    (phase - start)^3 ... ^0, and the number of pieces per unit phase; made at first use."""
    # Here, not at the top: scipy.interpolate takes 0.2 CPU s to import, and every command
    # and pool worker imports every task module (knee_testbed.tasks) to know the tasks.
    from scipy.interpolate import CubicSpline

    phase, flexion = read_profile()
    knots = np.append(phase[:-1], 1.0)
    values = np.append(flexion[:-1], flexion[0])
    spline = CubicSpline(knots, values, bc_type="periodic")
    fine = spline(np.linspace(0.0, 1.0, 100_001))
    low, high = float(fine.min()), float(fine.max())
    scale = 2.0 / (high - low)
    coefficients = spline.c * scale
    coefficients[3] -= 1.0 + low * scale  # the constant term: -1 at the least flexion
    return coefficients.T.tolist(), float(len(knots) - 1)


def unit_profile(phase: float) -> tuple[float, float, float]:
    """The scaled profile at a phase of the cycle, and its two derivatives in phase.

    Parameters
    ----------
    phase : float
        Share of the cycle (any real; taken modulo 1).

    Returns
    -------
    tuple of float
        The profile in [-1, 1] (-1 at the least flexion, +1 at the most), and its first
        and second derivatives per unit phase.
    """
    pieces, per_cycle = _unit_profile()
    phase %= 1.0
    index = min(int(phase * per_cycle), len(pieces) - 1)
    a, b, c, d = pieces[index]
    x = phase - index / per_cycle
    return ((a * x + b) * x + c) * x + d, (3 * a * x + 2 * b) * x + c, 6 * a * x + 2 * b


@dataclasses.dataclass(frozen=True)
class GaitArguments(TaskArguments):
    """``gait``: r(t) = A p(t / P), p the walking knee's profile scaled to [-1, 1]."""

    amplitude_deg: float = argument(
        30.0,
        "deg",
        0.0,
        90.0,
        "half the range A: the profile spans -A to +A about the hanging position",
        "the shank is horizontal at 90 deg",
    )
    period: float = argument(
        6.0,
        "s",
        0.0,
        math.inf,
        "period P of one gait cycle",
        "any positive period (6 s: the fastest point at a quarter of the knee's top speed)",
        strict=True,
    )


@register(
    "gait",
    kind="tracking",
    arguments=GaitArguments,
    default_duration=30.0,
    gym_id="knee_testbed/Gait-v0",
    # One whole cycle in a 2 s episode.
    gym_arguments={"period": 2.0, "start_spread": 1.0},
    doc="track a walking knee's flexion profile (Schwartz et al. 2008), scaled to +-30 deg",
)
class Gait(KneeTask):
    """Track a walking knee's profile of range +-``amplitude_deg`` and cycle ``period``.

    Parameters
    ----------
    params : KneeParams
        The plant's parameters.
    fidelity : Fidelity
        The level, resolved.
    random : int or numpy.random.RandomState, optional
        The episode's seed.
    arguments : GaitArguments, optional
        The task's arguments (default ``GaitArguments()``).

    Raises
    ------
    InvalidInputError
        If ``arguments`` is not a ``GaitArguments`` (``argument="arguments"``).
    """

    def __init__(self, params, fidelity, random=None, arguments=None):
        super().__init__(params, fidelity, random, arguments)
        self.amplitude = math.radians(self.arguments.amplitude_deg)
        self.rate = 1.0 / self.arguments.period

    def reference(self, t: float) -> tuple[float, float, float]:
        """The scaled profile and its two time derivatives at ``t``.

        Parameters
        ----------
        t : float
            Simulation time, s.

        Returns
        -------
        tuple of float
            Angle (rad), velocity (rad/s) and acceleration (rad/s^2).
        """
        value, slope, curvature = unit_profile(t * self.rate)
        a, f = self.amplitude, self.rate
        return a * value, a * slope * f, a * curvature * f * f
