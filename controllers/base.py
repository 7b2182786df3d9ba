"""The policy protocol shared by every control law.

A controller is a dm_control policy: ``action = controller(time_step)`` returns the
motor command in volts for the observation in ``time_step``, and ``reset()`` clears its
state between episodes. Controllers see only the observation (encoder angles, their
filtered velocities, the reference and its first two derivatives) and the nominal
model parameters they are given (``KneeParams``); never the simulator's state. A law's
gains and their ranges are declared with ``controllers.gains``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import numpy as np

from controllers.gains import COMMAND_LIMIT, Gain, document_gains, validate_gains
from knee_testbed.plant.params import KneeParams
from knee_testbed.tasks.knee import OBSERVATION_KEYS, observation_of

INDEX: Mapping[str, int] = {key: i for i, key in enumerate(OBSERVATION_KEYS)}
"""Observation key -> its position among ``Controller.float_command``'s values."""


class Controller:
    """Base class: validated gains, the control period, and the observation helpers.

    Subclasses set ``name`` and ``GAINS`` and implement ``reset`` and ``control``; their
    docstrings' Parameters, Other Parameters (one entry per gain) and Raises sections are
    rendered from ``GAINS`` when the class is defined. A gain reads as an attribute
    (``controller.kp``). Calling a controller on a dm_control time step returns its
    action: ``control``'s command clipped to +-``COMMAND_LIMIT`` V; ``float_command`` is the same
    on the observation's values as floats, the interface beside dm_control's that the run
    loop uses (no arrays, no time step).

    Parameters
    ----------
    params : KneeParams, optional
        The nominal model parameters the law may assume (default ``KneeParams()``); its
        sampling period is ``params.control_period``.
    **gains : float
        Gains overriding the defaults of ``GAINS``, by name.

    Raises
    ------
    ValueError
        If a gain is unknown, not a finite number or out of its range
        (``validate_gains``), or, for a law that checks them in ``reset``, inconsistent
        with another.
    """

    name: ClassVar[str] = ""
    GAINS: ClassVar[Mapping[str, Gain]] = {}
    reads_floats: ClassVar[bool] = False
    """True when ``control`` reads the observation only through ``scalar``: ``float_command``
    then gives it a dict of floats rather than arrays. A subclass that defines its own
    ``control`` reads arrays unless it sets this itself, and gets the base's
    ``float_command`` unless it defines one."""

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

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        cls.__doc__ = document_gains(cls.__doc__, cls.GAINS)
        if "control" in cls.__dict__:  # its own law: the base's float path, on arrays
            if "reads_floats" not in cls.__dict__:
                cls.reads_floats = False
            if "float_command" not in cls.__dict__:
                cls.float_command = Controller.float_command

    def reset(self) -> None:
        """Clears the controller's internal state (called by the constructor too)."""

    def control(self, observation: Mapping[str, np.ndarray]) -> float:
        """The law's command for one observation (each law implements it).

        Parameters
        ----------
        observation : mapping of str to numpy.ndarray
            The task's observation (``knee_testbed.tasks.knee.OBSERVATION_KEYS``, each a
            shape (1,) array).

        Returns
        -------
        float
            The command, V (the policy clips it to +-``COMMAND_LIMIT``).
        """
        raise NotImplementedError

    def __call__(self, time_step) -> np.ndarray:
        return np.array((clip_command(float(self.control(time_step.observation))),))

    def float_command(self, values: Sequence[float]) -> float:
        """The command ``__call__`` gives, from the observation's values as floats.

        Bit for bit the action of ``__call__`` on a time step holding these values, without
        its arrays: ``control`` gets a dict of the floats when ``reads_floats``, else the
        observation the environment gives (``knee_testbed.tasks.knee.observation_of``).

        Parameters
        ----------
        values : sequence of float
            One value per ``knee_testbed.tasks.knee.OBSERVATION_KEYS`` entry, in that order
            (``KneeTask.observed``).

        Returns
        -------
        float
            The command, V, within +-``COMMAND_LIMIT`` (NaN if the law gave NaN).
        """
        if self.reads_floats:
            # The lengths agree by construction; even strict=False, passed, costs a tenth.
            observation: Mapping[str, Any] = dict(zip(OBSERVATION_KEYS, values))  # noqa: B905
        else:
            observation = observation_of(values)
        return clip_command(float(self.control(observation)))


class KneeAngleLaw(Controller):
    """A ``Controller`` whose ``self.law(reference, knee_angle)`` (built by ``reset``) gives
    the command from the reference and the knee encoder alone (``PID``, ``DFCompensator``):
    its ``control`` reads those two values, and ``float_command`` reads them by position."""

    reads_floats = True  # control reads the observation through scalar alone

    def control(self, observation: Mapping[str, np.ndarray]) -> float:
        """``self.law``'s command from the reference and the knee encoder.

        Parameters
        ----------
        observation : mapping of str to numpy.ndarray
            The task's observation (``knee_testbed.tasks.knee.OBSERVATION_KEYS``).

        Returns
        -------
        float
            The command, V, within the law's output limit.
        """
        return self.law(scalar(observation, "reference"), scalar(observation, "knee_angle"))

    def float_command(self, values: Sequence[float]) -> float:
        """``Controller.float_command`` reading ``control``'s two values by position.

        Parameters
        ----------
        values : sequence of float
            The observation's values (``knee_testbed.tasks.knee.OBSERVATION_KEYS`` order).

        Returns
        -------
        float
            ``control``'s command clipped as ``__call__`` clips it, bit for bit, without
            the dict of floats (0.45 against 1.17 us a call).
        """
        return clip_command(float(self.law(values[_REFERENCE], values[_KNEE_ANGLE])))


_REFERENCE, _KNEE_ANGLE = INDEX["reference"], INDEX["knee_angle"]


def clip_command(command: float) -> float:
    """``command`` within +-``COMMAND_LIMIT``; a NaN stays NaN (a law that blew up stays
    visible).

    Parameters
    ----------
    command : float
        A law's command, V.

    Returns
    -------
    float
        The same number as ``min(max(command, -COMMAND_LIMIT), COMMAND_LIMIT)``, in a
        quarter of its time (30 against 130 ns, ``timeit`` in CPU time).
    """
    if command < -COMMAND_LIMIT:
        return -COMMAND_LIMIT
    return COMMAND_LIMIT if command > COMMAND_LIMIT else command


def scalar(observation: Mapping[str, np.ndarray | float], key: str) -> float:
    """One entry of an observation as a float.

    Parameters
    ----------
    observation : mapping of str to numpy.ndarray or float
        The task's observation (dm_control's arrays, or ``Controller.float_command``'s floats).
    key : str
        One of ``knee_testbed.tasks.knee.OBSERVATION_KEYS``.

    Returns
    -------
    float
        The entry's first (only) value.
    """
    value = observation[key]
    return value if type(value) is float else float(value[0])
