"""The knee's dm_control tasks' common base (``KneeTask``), and ``load``.

After dm_control's suite (``suite/pendulum.py``): one Physics subclass, Task classes with
``initialize_episode`` / ``get_observation`` / ``get_reward``, and ``load`` returning a
``control.Environment``. Each task is a module of this package (``track_sine``, ``step``,
``hold``) whose class derives from ``KneeTask`` and registers itself, with what it is
(kind, arguments, default duration, gymnasium id), by ``knee_testbed.tasks.registry.register``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from dm_control.rl import control
from dm_env import specs

from knee_testbed.errors import InvalidInputError
from knee_testbed.plant.params import Fidelity, KneeParams, fidelity_features
from knee_testbed.plant.physics import KneePhysics
from knee_testbed.tasks.environment import KneeEnvironment
from knee_testbed.tasks.registry import TaskArguments, TaskInfo, task_class, task_info

_TOLERANCE = math.radians(1.0)
"""Tracking error (rad) that earns the full reward."""


_MARGIN = 10 * _TOLERANCE
_GAUSSIAN_SCALE = math.sqrt(-2.0 * math.log(0.1))


def tracking_reward(error: float) -> float:
    """The tracking reward: 1 within 1 deg of the reference, 0.1 at 10 deg beyond that.

    dm_control's ``rewards.tolerance(error, bounds=(-1 deg, 1 deg), margin=10 deg,
    sigmoid="gaussian")`` on one float: the general function costs about 20 us a call, a
    third of a control step's physics.

    Parameters
    ----------
    error : float
        Knee angle minus reference, rad.

    Returns
    -------
    float
        In (0, 1].
    """
    distance = (abs(error) - _TOLERANCE) / _MARGIN
    if distance <= 0.0:
        return 1.0
    return math.exp(-0.5 * (distance * _GAUSSIAN_SCALE) ** 2)


class KneeTask(control.Task):
    """Common parts: the motor command, encoders as the controller sees them, mesh-gap drift.

    On the ``full`` fidelity the encoder angles are quantised to the configured
    resolution and the velocities are filtered differences of the quantised angles
    (time constant ``velocity_filter_tau``), and the mesh gap drifts (a smooth, seeded
    sum of three sinusoids of peak ``mesh_gap_drift_deg``: loosening screws, sec.
    4.2.4); on ``ideal`` and ``sandwiched`` the sensors are exact and the gap constant.
    The drift itself is the model's (the drive-train plugin's); the task draws its terms.
    The hot path (``before_step``, ``after_step``, observation, reward) works on
    Python floats: this loop runs at the control rate.

    Parameters
    ----------
    params : KneeParams
        The plant's parameters (the encoders' resolutions, the control period, the drift).
    fidelity : Fidelity
        The level, resolved (``knee_testbed.plant.params.fidelity_features``).
    random : int or numpy.random.RandomState, optional
        The episode's seed.
    arguments : TaskArguments, optional
        The task's arguments, checked (its ``task_info(name).arguments``); the defaults
        if omitted.
    """

    name: str = ""
    """The task's name, set by ``knee_testbed.tasks.registry.register``."""

    info: TaskInfo
    """The task's declared facts, set by ``knee_testbed.tasks.registry.register``."""

    external_torque: float = 0.0
    """N m about the knee axis that the task applies to the shank over the coming control
    period (0 but on ``disturbance``, which sets it in ``before_step``); runs record it as
    the ``external_torque`` column."""

    def __init__(
        self,
        params: KneeParams,
        fidelity: Fidelity,
        random=None,
        arguments: TaskArguments | None = None,
    ) -> None:
        # dm_control's suite Task, whose seeding this repeats, imports every suite domain
        # (0.3 s of each process's start); the knee needs none of its colours.
        if not isinstance(random, np.random.RandomState):
            random = np.random.RandomState(random)
        self._random = random
        self.info = task_info(self.name)
        if arguments is None:
            arguments = self.info.defaults
        if not isinstance(arguments, self.info.arguments):
            raise InvalidInputError(
                f"{self.name} takes {self.info.arguments.__name__}, got {arguments!r}",
                argument="arguments",
            )
        self.arguments = arguments
        self.params = params
        self.fidelity = fidelity.name
        self._realistic_sensors = fidelity.realistic_sensors
        self._motor_resolution = math.radians(params.motor_encoder_resolution_deg)
        self._knee_resolution = math.radians(params.knee_encoder_resolution_deg)
        h = params.control_period
        self._filter_alpha = h / (params.velocity_filter_tau + h)
        self._control_rate = 1.0 / h
        # What the last control step read (the spec of an environment not yet reset reads
        # these): motor, knee angles, motor, knee velocities; the reference; the true knee.
        self._encoder = (0.0, 0.0, 0.0, 0.0)
        self._reference = (0.0, 0.0, 0.0)
        self._true_knee = self._tip = 0.0

    @property
    def random(self) -> np.random.RandomState:
        """The task's random state: all of an episode's randomness is drawn from it.

        Returns
        -------
        numpy.random.RandomState
            Seeded by the ``random`` given to the constructor.
        """
        return self._random

    def reference(self, t: float) -> tuple[float, float, float]:
        """The reference trajectory at time ``t`` (each task defines it).

        Parameters
        ----------
        t : float
            Simulation time, s.

        Returns
        -------
        tuple of float
            Angle (rad), velocity (rad/s) and acceleration (rad/s^2).
        """
        raise NotImplementedError

    def first_motion(self) -> float:
        """The direction the reference first moves the knee from hanging: +1 or -1.

        A step-like task's is its target's sign; a tracking task's the sign of the first
        nonzero of the reference's angle, velocity and acceleration at t = 0 (the start of
        its Taylor series). A reference that never leaves hanging gives +1: no motion loads
        either side.

        Returns
        -------
        float
            +1 when the knee first rises forward (the motor pushes the shank: every play
            stage closes at its lower end, knee angle = motor + play), -1 when it first
            swings back (the upper ends).
        """
        target = self.arguments.step_target()
        series = (target[0],) if target is not None else self.reference(0.0)
        for value in series:
            if value != 0.0:
                return math.copysign(1.0, value)
        return 1.0

    def initialize_episode(self, physics: KneePhysics) -> None:
        """Starts an episode: the shank hanging at rest, the play where ``start_spread`` says.

        Each play hinge's angle is drawn uniformly inside its gap (as built) and moved to the
        end the first motion loads (``first_motion``) by the share 1 - ``start_spread``: 0
        (the default) closes every stage at that end, in contact and unloaded (hanging,
        gravity puts no torque through it: thesis sec. 4.4.2, "At the beginning, the motor
        and the shank are well contact"), 1 keeps the uniform draw. The ends are those in
        force at t = 0: a stage drawn past an end that the mesh gap's drift has moved in
        starts at that end, not pressed into it. The motor is placed so that the knee is at
        0; with gap drift, the episode's three drift terms are drawn too. The draws are the
        same whatever the start: a seed gives the same drift. dm_control calls this on
        ``Environment.reset``.

        Parameters
        ----------
        physics : KneePhysics
            The environment's physics (set in place).
        """
        with physics.reset_context():
            # Where the motor sits inside the gaps is not known on the real robot: each play
            # hinge's angle is drawn from the seed, first (the drift below is the seed's).
            names = physics.play_joints()
            drawn = [self.random.uniform(*physics.nominal_gap_ends(name)) for name in names]
            if physics.has_gap_drift():
                # The episode's drift of the mesh gap (loosening screws, sec. 4.2.4): three
                # seeded sinusoids sharing half the peak drift, the plugin's state.
                periods = self.params.mesh_gap_drift_period * self.random.uniform(0.5, 2.0, 3)
                weights = self.random.uniform(0.5, 1.0, size=3)
                half_drift = math.radians(self.params.mesh_gap_drift_deg) / 2
                phases = self.random.uniform(0, 2 * math.pi, size=3)
                physics.set_drift_terms(weights / weights.sum() * half_drift, periods, phases)
            physics.forward()  # the gap ends in force at t = 0, with the drift just set
            spread, rising = self.arguments.start_spread, self.first_motion() > 0
            for name, angle in zip(names, drawn, strict=True):
                low, high = physics.gap_ends(name)
                angle = min(max(angle, low), high)
                loaded = low if rising else high
                # Exactly the end at 0, exactly the draw at 1.
                moved = angle + (1.0 - spread) * (loaded - angle)
                physics.set_play_angle(name, loaded if spread == 0.0 else moved)
            physics.set_motor_angle(-physics.total_play_angle())
        self._read_encoders(physics, reset=True)

    def action_spec(self, physics: KneePhysics) -> specs.BoundedArray:
        """The action: one value, the knee motor's command in volts.

        The model's other actuators are the drive-train plugin's implicit gap-end dampers,
        not inputs.

        Parameters
        ----------
        physics : KneePhysics
            The environment's physics (its actuator's ``ctrlrange``).

        Returns
        -------
        dm_env.specs.BoundedArray
            Shape (1,), float64, within the actuator's range (+-1 V).
        """
        low, high = physics.model.actuator_ctrlrange[physics.motor_actuator()]
        return specs.BoundedArray((1,), np.float64, [low], [high], name="knee_motor")

    def before_step(self, action, physics: KneePhysics) -> None:
        """Applies the action, clipped to +-1 V, for the coming control period.

        Parameters
        ----------
        action : array_like
            Shape (1,): the motor command, V.
        physics : KneePhysics
            The environment's physics.
        """
        volts = float(action[0])
        physics.set_voltage(-1.0 if volts < -1.0 else 1.0 if volts > 1.0 else volts)

    def after_step(self, physics: KneePhysics) -> None:
        """Reads the encoders and the reference once per control step.

        Parameters
        ----------
        physics : KneePhysics
            The environment's physics, after the control period's physics steps.
        """
        self._read_encoders(physics)

    def _read_encoders(self, physics: KneePhysics, reset: bool = False) -> None:
        motor, knee, motor_speed, knee_speed, self._tip = physics.joint_readings()
        self._true_knee = knee
        # Once per control step, for the observation and the reward.
        self._reference = self.reference(physics.time())
        if not self._realistic_sensors:
            self._encoder = (motor, knee, motor_speed, knee_speed)
            return
        # A resolution of 0 is an ideal encoder on that joint.
        if self._motor_resolution > 0:
            motor = self._motor_resolution * round(motor / self._motor_resolution)
        if self._knee_resolution > 0:
            knee = self._knee_resolution * round(knee / self._knee_resolution)
        if reset:
            self._encoder = (motor, knee, 0.0, 0.0)
            return
        last_motor, last_knee, motor_rate, knee_rate = self._encoder
        rate = self._control_rate
        alpha = self._filter_alpha
        motor_rate += alpha * ((motor - last_motor) * rate - motor_rate)
        knee_rate += alpha * ((knee - last_knee) * rate - knee_rate)
        self._encoder = (motor, knee, motor_rate, knee_rate)

    def observed(self) -> tuple[float, ...]:
        """The last observation's values as floats (what ``get_observation`` wraps).

        Returns
        -------
        tuple of float
            One value per ``OBSERVATION_KEYS`` entry, in that order.
        """
        return self._encoder + self._reference + (self._tip,)

    def get_observation(self, physics: KneePhysics) -> dict[str, np.ndarray]:
        """The observation the controllers see, as read by the last ``after_step``.

        Parameters
        ----------
        physics : KneePhysics
            The environment's physics (not read again: the values are the last step's).

        Returns
        -------
        dict
            ``OBSERVATION_KEYS`` (in that order) -> a shape (1,) float64 array each.
        """
        return observation_of(self.observed())

    def step_readings(self, physics: KneePhysics) -> tuple[float, dict[str, np.ndarray]]:
        """``after_step``, ``get_reward`` and ``get_observation`` in one call, bit for bit.

        ``KneeEnvironment``'s control step, when the task keeps those three of this class
        and its ``get_termination`` (``steps_fused``).

        Parameters
        ----------
        physics : KneePhysics
            The environment's physics, after the control period's physics steps.

        Returns
        -------
        reward : float
            ``get_reward``'s.
        observation : dict
            ``get_observation``'s.
        """
        return self.step_reward(physics), observation_of(self.observed())

    def step_reward(self, physics: KneePhysics) -> float:
        """``after_step`` and ``get_reward`` in one call: ``step_readings`` without the
        observation's arrays (``KneeEnvironment.step_values`` reads ``observed``).

        Parameters
        ----------
        physics : KneePhysics
            The environment's physics, after the control period's physics steps.

        Returns
        -------
        float
            ``get_reward``'s.
        """
        self._read_encoders(physics)
        return tracking_reward(self._true_knee - self._reference[0])

    def get_reward(self, physics: KneePhysics) -> float:
        """``tracking_reward`` of the true (not the encoder's) knee angle's error.

        Parameters
        ----------
        physics : KneePhysics
            The environment's physics (not read again: the values are the last step's).

        Returns
        -------
        float
            In (0, 1].
        """
        return tracking_reward(self._true_knee - self._reference[0])


_FUSED_METHODS = ("after_step", "get_reward", "get_observation", "get_termination")
"""What ``KneeTask.step_readings`` stands for: a task must keep all four of ``KneeTask``."""


def steps_fused(task: control.Task) -> bool:
    """Whether ``KneeTask.step_readings`` may stand for ``task``'s calls after the physics.

    Parameters
    ----------
    task : dm_control.rl.control.Task
        The environment's task.

    Returns
    -------
    bool
        True for a ``KneeTask`` that keeps its ``after_step``, ``get_reward``,
        ``get_observation`` and ``get_termination`` (None: the knee never terminates).
    """
    return isinstance(task, KneeTask) and all(
        getattr(type(task), name) is getattr(KneeTask, name) for name in _FUSED_METHODS
    )


_COLUMN = (-1, 1)
"""The observation buffer's shape: one row per entry."""


def observation_of(values: Sequence[float]) -> dict[str, np.ndarray]:
    """The observation of ``KneeTask.observed``'s values: ``OBSERVATION_KEYS`` -> (1,) arrays.

    One fresh buffer per step (the observations of different steps share no memory), one
    row of it per entry: a contiguous column reshaped costs a third less than a transposed
    row. A plain dict keeps its keys' order and costs half an ``OrderedDict`` (0.33 against
    0.64 us for the 8 entries); ``KneeEnvironment`` flattens it in that order. The lengths
    agree by construction: a strict zip costs a fifth of the call.

    Parameters
    ----------
    values : sequence of float
        One value per ``OBSERVATION_KEYS`` entry, in that order.

    Returns
    -------
    dict
        Key -> a shape (1,) float64 array, rows of one new (8, 1) array.
    """
    column = np.array(values)
    column.shape = _COLUMN  # in place: a reshape's new array costs a tenth of the call
    return dict(zip(OBSERVATION_KEYS, column))  # noqa: B905


OBSERVATION_KEYS: tuple[str, ...] = (
    "motor_angle",
    "knee_angle",
    "motor_velocity",
    "knee_velocity",
    "reference",
    "reference_velocity",
    "reference_acceleration",
    "shank_tip_angle",
)
"""The observation's entries, in order: the encoders' angles and velocities (rad, rad/s:
the motor's, and the knee joint's), the reference and its two derivatives, and the shank
tip's angle (rad, exact: the knee joint's plus the flex; no sensor of the thesis's robot)."""


def load(
    task: str = "track_sine",
    *,
    fidelity: str | Fidelity = "full",
    params: KneeParams | None = None,
    seed: int | np.random.RandomState | None = None,
    environment_kwargs: dict[str, Any] | None = None,
    task_kwargs: dict[str, Any] | None = None,
) -> control.Environment:
    """A dm_control Environment for ``task`` on the knee at ``fidelity``.

    Parameters
    ----------
    task : str
        One of ``TASKS``.
    fidelity : str or Fidelity
        A fidelity level's name (``FIDELITIES``) or the level itself.
    params : KneeParams, optional
        The plant's parameters (default: ``KneeParams()``).
    seed : int or numpy.random.RandomState, optional
        The task's random state (the play hinges' start, the mesh gap's drift).
    environment_kwargs : dict, optional
        Passed to ``control.Environment`` (e.g. ``time_limit``; default: the task's
        default duration).
    task_kwargs : dict, optional
        The task's arguments (e.g. ``amplitude_deg`` for ``track_sine``;
        ``task_info(task).bounds`` lists them).

    Returns
    -------
    dm_control.rl.control.Environment
        The environment, not yet reset.

    Raises
    ------
    InvalidInputError
        If the task or the fidelity is unknown, ``params`` is not a ``KneeParams``, or a
        task argument is unknown or out of its range (checked before anything is built).

    Examples
    --------
    >>> import knee_testbed
    >>> env = knee_testbed.load("step", fidelity="ideal", seed=0, task_kwargs={"target_deg": 10})
    >>> time_step = env.reset()
    >>> list(time_step.observation)[:4]
    ['motor_angle', 'knee_angle', 'motor_velocity', 'knee_velocity']
    >>> env.action_spec().shape, env.control_timestep()
    ((1,), 0.001)
    >>> time_step = env.step([0.5])  # one control period at 0.5 V
    >>> time_step.reward  # the reference steps at 1 s: until then 0, and the knee hangs
    1.0
    """
    info = task_info(task)
    arguments = info.arguments.from_kwargs(task_kwargs)
    features = fidelity_features(fidelity)
    params = params or KneeParams()
    if not isinstance(params, KneeParams):
        raise InvalidInputError(
            f"expected KneeParams, got {type(params).__name__}", argument="params"
        )
    physics = KneePhysics.from_params(params, features)
    task_object = task_class(info.name)(params, features, random=seed, arguments=arguments)
    # legacy_step=False: one mj_step per physics step; the accessors read qpos and qvel,
    # which are current after it (derived quantities are one physics step old).
    kwargs = {
        "time_limit": info.default_duration,
        "n_sub_steps": params.n_sub_steps,
        "legacy_step": False,
    }
    kwargs.update(environment_kwargs or {})
    readings = task_object.step_readings if steps_fused(task_object) else None
    return KneeEnvironment(physics, task_object, readings=readings, **kwargs)


__all__ = [
    "OBSERVATION_KEYS",
    "KneeTask",
    "load",
    "observation_of",
    "steps_fused",
    "tracking_reward",
]
