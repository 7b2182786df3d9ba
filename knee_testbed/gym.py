"""Gymnasium environments of the knee: ``import knee_testbed.gym`` registers them.

============================= ========== =================================== ==============
id                            task       reference (the id's arguments)      episode
============================= ========== =================================== ==============
``knee_testbed/TrackSine-v0`` track_sine 30 deg sine of period 2 s           2,000 steps
``knee_testbed/Step-v0``      step       a step to 20 deg at 0.2 s           2,000 steps
``knee_testbed/Hold-v0``      hold       30 deg, held against gravity        2,000 steps
============================= ========== =================================== ==============

An episode is ``EPISODE_STEPS`` control steps (2,000: 2 s at the nominal 1 kHz control
rate), and each id's reference moves within it (``TASK_ARGUMENTS``): the sine makes a
whole period, the step is taken at 0.2 s, the held angle is 30 deg from the hanging start.
gymnasium's ``TimeLimit`` ends the episode as ``truncated`` (the knee tasks never
terminate), and ``gymnasium.make(id, max_episode_steps=n)`` sets another length, the
episode's only limit. The reward of a step is the task's
(``knee_testbed.tasks.knee.tracking_reward`` of e = knee angle - reference, the simulated
knee joint's, not the encoder's): 1 while abs(e) <= 1 deg, else
0.1 ** ((abs(e) - 1 deg) / 10 deg) ** 2 (0.1 at 11 deg, 0.0001 at 21 deg).

Spaces: the action is a float32 Box of shape (1,) in [-1, 1], the motor command in volts.
The observation is a float32 vector in ``OBSERVATION_KEYS`` order, each entry divided by
its ``OBSERVATION_SCALES`` (``flatten=False``: the controllers' Dict, in rad and rad/s,
float64); ``observation_dict`` turns a vector back into that Dict. ``step`` refuses an
action that is not an array of one finite real number (``InvalidActionError``) and
``reset`` a seed that is not an integer in [0, 2**32 - 1] (``InvalidSeedError``).

Keyword arguments of ``gymnasium.make``: ``fidelity`` (``ideal``, ``sandwiched``,
``full``), ``params`` (a ``KneeParams``), ``seed``, ``render_mode`` (``None`` or
``"rgb_array"``: frames of the ``side`` camera, ``width`` x ``height``, the GL context
opened by the first ``render()``), ``flatten``, and the task's own arguments (e.g.
``amplitude_deg`` and ``period`` for track_sine). ``reset(seed=s)`` reseeds the task's
own random state, so the same seed gives the same episode (initial play positions, gap
drift, nothing else is random). Requires the ``gym`` extra: ``pip install knee-testbed[gym]``.
"""

from __future__ import annotations

import collections
import math
import numbers
from typing import Any

import gymnasium
import numpy as np

from knee_testbed.errors import InvalidInputError
from knee_testbed.plant.params import KneeParams
from knee_testbed.tasks.knee import OBSERVATION_KEYS, load
from knee_testbed.tasks.registry import task_info, task_names
from knee_testbed.video.camera import CameraRenderer

EPISODE_LENGTH = 2_000
"""Control steps of an episode of every registered id (2 s at the nominal 1 kHz control
rate): each task's ``gym_arguments`` make its reference move within it, so that a policy
that does nothing scores a small part of a good one's return (docs/gymnasium.md gives
the returns)."""


def register_environments() -> dict[str, str]:
    """Registers the gymnasium id of every task of the registry not registered yet.

    ``import knee_testbed.gym`` calls it; call it again after registering a task of your
    own (``knee_testbed.tasks.register``) to get its id.

    Returns
    -------
    dict of str to str
        Every task's gymnasium id -> the task (``task_info(task).gym_id``).
    """
    ids = {task_info(task).gym_id: task for task in task_names()}
    for env_id, task in ids.items():
        if env_id not in gymnasium.registry:
            # The dm_control episode has no end of its own: a user's max_episode_steps is
            # then the episode's length, not cut short at the task's default duration.
            gymnasium.register(
                id=env_id,
                entry_point="knee_testbed.gym:make_env",
                max_episode_steps=EPISODE_LENGTH,
                kwargs={"task": task, "duration": math.inf, **task_info(task).gym_arguments},
            )
    return ids


ENV_IDS: dict[str, str] = register_environments()
"""Registered gymnasium id -> testbed task, of the tasks registered at import."""

SUITE_ENV_ID = "knee_testbed/Benchmark-v0"
"""The id whose episodes are the cells of a benchmark suite (``SuiteEnv``)."""

if SUITE_ENV_ID not in gymnasium.registry:
    gymnasium.register(
        id=SUITE_ENV_ID, entry_point="knee_testbed.gym:SuiteEnv", kwargs={"suite": "v1"}
    )

TASK_ARGUMENTS: dict[str, dict[str, float]] = {
    env_id: dict(task_info(task).gym_arguments) for env_id, task in ENV_IDS.items()
}
"""Registered gymnasium id -> its task arguments where they are not the task's defaults
(each task's ``gym_arguments``: the 2 s sine, the step at 0.2 s)."""

EPISODE_STEPS: dict[str, int] = dict.fromkeys(ENV_IDS, EPISODE_LENGTH)
"""Registered gymnasium id -> its ``max_episode_steps`` (``EPISODE_LENGTH``)."""

ANGLE_SCALE = math.radians(30.0)
"""rad: the observation's unit of angle, the amplitude of TrackSine-v0's reference and
Hold-v0's angle (30 deg)."""

RATE_SCALE = math.pi
"""1/s: the observation's unit of rate, TrackSine-v0's angular frequency (2 pi / 2 s)."""

OBSERVATION_SCALES: dict[str, float] = {
    key: ANGLE_SCALE * RATE_SCALE**order
    for key, order in zip(OBSERVATION_KEYS, (0, 0, 1, 1, 0, 1, 2, 0), strict=True)
}
"""Observation entry -> the physical value that is 1 in the flat observation: 30 deg for
angles (0.5236 rad), 30 deg x pi/s for velocities (1.645 rad/s), 30 deg x pi^2/s^2 for
the reference's acceleration (5.168 rad/s^2): TrackSine-v0's reference and its two
derivatives then span [-1, 1], and the motor's velocity under the PID law about [-3, 3]."""

_SCALES = np.array([OBSERVATION_SCALES[key] for key in OBSERVATION_KEYS])

RENDER_MODES = ("rgb_array",)

SEED_LIMIT = 2**32 - 1
"""The largest seed: the task's ``numpy.random.RandomState`` takes 32 bits."""


class InvalidActionError(InvalidInputError, gymnasium.error.InvalidAction):
    """An action that is not an array of one finite real number (volts).

    gymnasium's :class:`~gymnasium.error.InvalidAction` and, as the testbed's errors
    are, an :class:`~knee_testbed.errors.InvalidInputError` (a ``ValueError``).

    Parameters
    ----------
    reason : str
        What is wrong with the action.
    argument : str, optional
        ``"action"``.
    """


class InvalidSeedError(InvalidInputError, gymnasium.error.Error):
    """A seed that is not an integer in [0, 2**32 - 1].

    gymnasium's :class:`~gymnasium.error.Error` (what ``gymnasium.Env.reset`` raises for
    a bad seed) and an :class:`~knee_testbed.errors.InvalidInputError` (a ``ValueError``).

    Parameters
    ----------
    reason : str
        What is wrong with the seed.
    argument : str, optional
        ``"seed"``.
    """


def checked_action(action: Any) -> np.ndarray:
    """The action as the task takes it, or an ``InvalidActionError``.

    Parameters
    ----------
    action : numpy.ndarray, list or tuple
        One real, finite number: the motor command, V (clipped to +-1 V by the task).

    Returns
    -------
    numpy.ndarray of float64, shape (1,)
        The command.

    Raises
    ------
    InvalidActionError
        If ``action`` is a scalar, None or a string, not of shape (1,), not real (complex,
        strings, booleans, objects) or not finite.
    """
    if not isinstance(action, (np.ndarray, list, tuple)):
        raise InvalidActionError(
            f"expected an array of shape (1,) (the command in V), got {type(action).__name__}"
            f" {action!r:.40}",
            argument="action",
        )
    try:
        array = np.asarray(action)
    except ValueError as error:  # a ragged list
        raise InvalidActionError(f"not an array: {error}", argument="action") from error
    if array.dtype.kind not in "iuf":
        raise InvalidActionError(
            f"expected real numbers, got an array of {array.dtype}", argument="action"
        )
    if array.shape != (1,):
        raise InvalidActionError(f"expected shape (1,), got {array.shape}", argument="action")
    volts = float(array[0])
    if not math.isfinite(volts):
        raise InvalidActionError(f"expected a finite command, got {volts}", argument="action")
    return np.array([volts])


def checked_seed(seed: Any) -> int | None:
    """The seed as an int (None stays None), or an ``InvalidSeedError``.

    Parameters
    ----------
    seed : int or None
        A Python or numpy integer in [0, 2**32 - 1], or None.

    Returns
    -------
    int or None
        The seed.

    Raises
    ------
    InvalidSeedError
        If ``seed`` is not an integer (a float, a string, a bool) or out of range.
    """
    if seed is None:
        return None
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise InvalidSeedError(
            f"expected an integer in [0, 2**32 - 1], got {type(seed).__name__} {seed!r:.40}",
            argument="seed",
        )
    if not 0 <= seed <= SEED_LIMIT:
        raise InvalidSeedError(f"expected an integer in [0, 2**32 - 1], got {seed}", "seed")
    return int(seed)


class KneeEnv(gymnasium.Env):
    """A knee task (a dm_control ``Environment``) as a gymnasium environment.

    Parameters
    ----------
    env : dm_control.rl.control.Environment
        The knee's environment (``knee_testbed.load``).
    render_mode : str or None
        None or ``"rgb_array"``.
    width, height : int
        The frames' size, px.
    flatten : bool
        The scaled float32 vector (True) or the controllers' Dict (False).
    """

    def __init__(
        self, env: Any, render_mode: str | None, width: int, height: int, flatten: bool
    ) -> None:
        self._env = env
        self.render_mode = render_mode
        self._flatten = flatten
        self._camera = CameraRenderer(env.physics.model.ptr, width, height, "side")
        self._started = False
        self.metadata = {"render_modes": list(RENDER_MODES), "render_fps": 1.0 / self.dt}
        self.action_space = gymnasium.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        if flatten:
            shape = (len(OBSERVATION_KEYS),)
            self.observation_space = gymnasium.spaces.Box(-np.inf, np.inf, shape, np.float32)
        else:
            self.observation_space = gymnasium.spaces.Dict(
                collections.OrderedDict(
                    (key, gymnasium.spaces.Box(-np.inf, np.inf, (1,), np.float64))
                    for key in OBSERVATION_KEYS
                )
            )

    @property
    def dt(self) -> float:
        """The control period, s: one ``step``.

        Returns
        -------
        float
            ``1 / control_rate`` (0.001 s at the nominal rate).
        """
        return self._env.control_timestep()

    def _observation(self, observation: Any) -> Any:
        """The dict of arrays (Dict space), or the values as floats scaled (Box space)."""
        if not self._flatten:
            return observation
        return (np.array(observation) / _SCALES).astype(np.float32)

    def _knee_step(self, volts: np.ndarray) -> Any:
        """The environment's step: on floats for the Box space (``step_values``: the same
        episode, without the observation's arrays), dm_control's for the Dict space."""
        if self._flatten:
            return self._env.step_values(float(volts[0]))
        return self._env.step(volts)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Starts an episode; a seed reseeds the task's own random state.

        Parameters
        ----------
        seed : int, optional
            The episode's seed, in [0, 2**32 - 1]: the same seed gives the same episode
            (the play hinges' start, the mesh gap's drift).
        options : dict, optional
            None or empty: the knee's episodes take no options.

        Returns
        -------
        tuple
            (observation, info), as gymnasium's ``Env.reset``.

        Raises
        ------
        InvalidSeedError
            If ``seed`` is not an integer in [0, 2**32 - 1].
        InvalidInputError
            If ``options`` holds anything.
        """
        seed = checked_seed(seed)
        if options:
            raise InvalidInputError(
                f"the knee's episodes take no options, got {options!r:.60}", argument="options"
            )
        super().reset(seed=seed)
        if seed is not None:
            self._env.task.random.seed(seed)
        time_step = self._env.reset_values() if self._flatten else self._env.reset()
        self._started = True
        return self._observation(time_step.observation), {}

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """One control period at the command ``action``.

        Parameters
        ----------
        action : numpy.ndarray
            Shape (1,): the motor command, V (clipped to +-1 V).

        Returns
        -------
        tuple
            (observation, reward, terminated, truncated, info), as gymnasium's ``Env.step``.

        Raises
        ------
        InvalidActionError
            If ``action`` is not an array of one finite real number (``checked_action``).
        gymnasium.error.ResetNeeded
            If no episode was started, or the last one ended.
        """
        volts = checked_action(action)
        if not self._started:
            raise gymnasium.error.ResetNeeded("call reset() before step()")
        time_step = self._knee_step(volts)
        terminated = time_step.last() and time_step.discount == 0.0
        truncated = time_step.last() and not terminated
        self._started = not time_step.last()
        observation = self._observation(time_step.observation)
        return observation, float(time_step.reward), terminated, truncated, {}

    def render(self) -> np.ndarray | None:
        """The ``side`` camera's frame of the current state (``render_mode="rgb_array"``).

        Returns
        -------
        numpy.ndarray of uint8 or None
            Shape (height, width, 3); None without a render mode.

        Raises
        ------
        GLUnavailableError
            If no offscreen GL context can be made (``knee_testbed.video.gl``).
        """
        if self.render_mode is None:
            gymnasium.logger.warn("render() without a render_mode: pass render_mode='rgb_array'")
            return None
        return self._camera.render(self._env.physics.data.ptr)

    def close(self) -> None:
        """Frees the GL context, if a frame opened one."""
        self._camera.close()


def _checked_size(value: Any, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
        raise InvalidInputError(f"expected a positive integer of pixels, got {value!r}", name)
    return int(value)


def make_env(
    task: str = "track_sine",
    *,
    fidelity: str = "full",
    params: KneeParams | None = None,
    seed: int | None = None,
    render_mode: str | None = None,
    width: int = 640,
    height: int = 480,
    flatten: bool = True,
    duration: float | None = None,
    **task_kwargs: Any,
) -> gymnasium.Env:
    """A gymnasium environment of ``task`` on the knee (what ``gymnasium.make`` calls).

    Parameters
    ----------
    task : str
        One of ``knee_testbed.TASKS`` (default ``track_sine``).
    fidelity : str or Fidelity
        A fidelity level's name or the level itself (default ``full``).
    params : KneeParams, optional
        The plant's parameters (default: nominal).
    seed : int, optional
        The task's seed (``reset(seed=...)`` reseeds it).
    render_mode : str, optional
        None (default) or ``"rgb_array"``: frames of the ``side`` camera.
    width, height : int
        The frames' size, pixels (default 640 x 480).
    flatten : bool
        The float32 vector scaled by ``OBSERVATION_SCALES`` (default) instead of the
        controllers' Dict (rad, rad/s, float64).
    duration : float, optional
        The dm_control episode's simulated seconds, ending it as ``truncated`` (default:
        the task's default duration). The registered ids pass ``math.inf``: their
        ``max_episode_steps`` is the episode's only limit.
    **task_kwargs : float
        The task's own arguments (e.g. ``amplitude_deg`` for track_sine).

    Returns
    -------
    KneeEnv
        The environment, not yet reset.

    Raises
    ------
    InvalidInputError
        If ``render_mode`` is not supported, ``width`` or ``height`` is not a positive
        integer, ``duration`` is not a positive number, or as ``knee_testbed.load`` (an
        unknown task or fidelity, a bad task argument).
    """
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise InvalidInputError(
            f"{render_mode!r} is not supported; use None or 'rgb_array'"
            " (frames are rendered offscreen)",
            argument="render_mode",
        )
    size = _checked_size(width, "width"), _checked_size(height, "height")
    environment_kwargs = None
    if duration is not None:
        if isinstance(duration, bool) or not isinstance(duration, (int, float)):
            raise InvalidInputError(
                f"expected a number of seconds, got {duration!r}", argument="duration"
            )
        if not duration > 0:
            raise InvalidInputError(f"must be positive, got {duration!r}", argument="duration")
        environment_kwargs = {"time_limit": float(duration)}
    env = load(
        task,
        fidelity=fidelity,
        params=params,
        seed=seed,
        environment_kwargs=environment_kwargs,
        task_kwargs=task_kwargs,
    )
    return KneeEnv(env, render_mode, *size, flatten=bool(flatten))


class SuiteEnv(gymnasium.Env):
    """Each episode one cell of a benchmark suite: its task and arguments, its plant (the
    fidelity and parameters) and its seed, for the cell's duration (then ``truncated``).

    ``reset`` draws the cell from the environment's generator (``reset(seed=s)`` seeds
    it) or takes ``options={"cell": i}``, an index into ``cells``; ``info`` names the cell.
    Spaces, reward and observation scales are those of every knee id (``KneeEnv``).

    Parameters
    ----------
    suite : str or Path
        A suite's name or file (``knee_testbed.studies.benchmark.suite.load_suite``).
    """

    def __init__(self, suite: Any = "v1") -> None:
        # Late: `import knee_testbed.gym` stays without the benchmark's suites and scoring.
        from knee_testbed.studies.benchmark.suite import load_suite

        self.cells = load_suite(suite).cells()
        self._env: KneeEnv | None = None
        self.action_space = gymnasium.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        shape = (len(OBSERVATION_KEYS),)
        self.observation_space = gymnasium.spaces.Box(-np.inf, np.inf, shape, np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Starts the episode of a cell, drawn or given (``options={"cell": i}``).

        Parameters
        ----------
        seed : int, optional
            Seeds the draw of the cells, in [0, 2**32 - 1].
        options : dict, optional
            ``{"cell": i}``: run cell ``i`` of ``cells``.

        Returns
        -------
        tuple
            (observation, info), ``info`` the cell's index, ``task``, ``plant``, ``seed``.

        Raises
        ------
        InvalidSeedError
            If ``seed`` is not an integer in [0, 2**32 - 1].
        InvalidInputError
            If ``options`` holds anything but a valid ``cell``.
        """
        super().reset(seed=checked_seed(seed))
        options = dict(options or {})
        index = options.pop("cell", int(self.np_random.integers(len(self.cells))))
        if options or not (isinstance(index, numbers.Integral) and 0 <= index < len(self.cells)):
            raise InvalidInputError(f"expected {{'cell': 0..{len(self.cells) - 1}}}", "options")
        cell = self.cells[index]
        self.close()
        self._env = make_env(
            cell.task,
            fidelity=cell.fidelity,
            params=KneeParams().replace(**cell.params),
            duration=cell.duration,
            **cell.task_arguments,
        )
        observation, _ = self._env.reset(seed=cell.seed)
        return observation, {
            "cell": index,
            "task": cell.task_name,
            "plant": cell.plant,
            "seed": cell.seed,
        }

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """One control period of the current cell (``KneeEnv.step``).

        Parameters
        ----------
        action : numpy.ndarray
            Shape (1,): the motor command, V.

        Returns
        -------
        tuple
            (observation, reward, terminated, truncated, info).
        """
        if self._env is None:
            raise gymnasium.error.ResetNeeded("call reset() before step()")
        return self._env.step(action)

    def close(self) -> None:
        """Closes the current cell's environment."""
        if self._env is not None:
            self._env.close()


def observation_dict(env: gymnasium.Env, observation: Any) -> dict[str, np.ndarray]:
    """An observation as the Dict the controllers read (rad, rad/s), scale undone.

    Parameters
    ----------
    env : gymnasium.Env
        The environment that gave it (``make_env``, or any wrapper of it).
    observation : numpy.ndarray or dict
        A flat observation (a Dict observation is returned as it is).

    Returns
    -------
    collections.OrderedDict of str to numpy.ndarray
        ``OBSERVATION_KEYS`` -> a shape (1,) float64 array each.
    """
    if isinstance(env.unwrapped.observation_space, gymnasium.spaces.Dict):
        return observation
    values = np.asarray(observation, dtype=np.float64) * _SCALES
    return collections.OrderedDict(zip(OBSERVATION_KEYS, values.reshape(-1, 1), strict=True))


__all__ = [
    "ENV_IDS",
    "EPISODE_LENGTH",
    "EPISODE_STEPS",
    "OBSERVATION_KEYS",
    "OBSERVATION_SCALES",
    "TASK_ARGUMENTS",
    "InvalidActionError",
    "InvalidSeedError",
    "KneeEnv",
    "SUITE_ENV_ID",
    "SuiteEnv",
    "checked_action",
    "checked_seed",
    "make_env",
    "register_environments",
    "observation_dict",
]
