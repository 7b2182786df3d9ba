"""``KneeEnvironment``: dm_control's ``control.Environment`` with the knee task's control
step in one call.

``Environment.step`` calls the task four times after the physics (``after_step``,
``get_reward``, ``get_observation``, ``get_termination``), each dispatch a share of a
control step whose physics costs 13 us. When the task keeps ``KneeTask``'s four
(``knee_testbed.tasks.knee.steps_fused``), ``load`` gives this environment the task's
``step_readings``: the same encoder reading, reward and observation in one call, and no
termination (``KneeTask`` never terminates). Every other step (a task that overrides one
of the four, the step that resets) is ``control.Environment.step`` itself. A flat
observation is the observation's arrays concatenated in the task's order, as dm_control
flattens an ``OrderedDict`` (it sorts the keys of any other mapping). A test holds this
environment to ``control.Environment``, time step for time step, bit for bit.

Beside dm_control's interface, ``reset_values`` and ``step_values`` take the command as a
float and give the observation as floats (``KneeTask.observed``: one per
``OBSERVATION_KEYS`` entry, in that order) in the same ``TimeStep``: the same episode bit
for bit, without the observation's arrays and the action's, for a policy on floats
(``controllers.Controller.float_command``).
"""

from __future__ import annotations

import collections
from collections.abc import Callable, Mapping
from typing import Any

import dm_env
import numpy as np
from dm_control.rl import control
from dm_env import specs

_MID, _LAST = dm_env.StepType.MID, dm_env.StepType.LAST
_new_time_step = tuple.__new__
"""A ``TimeStep`` from its four fields: what its generated ``__new__`` does, without that
Python frame (0.1 us of the step)."""


def flat(observation: Mapping[str, np.ndarray]) -> collections.OrderedDict:
    """dm_control's flat observation of ``observation``, in its keys' order.

    Parameters
    ----------
    observation : mapping of str to numpy.ndarray
        The task's observation.

    Returns
    -------
    collections.OrderedDict
        ``{"observations": the arrays raveled and concatenated}``, as
        ``control.flatten_observation`` gives for an ``OrderedDict``.
    """
    return control.flatten_observation(collections.OrderedDict(observation))


class KneeEnvironment(control.Environment):
    """A ``control.Environment`` whose control step reads, rewards and observes in one call.

    Parameters
    ----------
    physics : KneePhysics
        The knee's physics.
    task : KneeTask
        The task.
    readings : callable, optional
        ``readings(physics) -> (reward, observation)``: the task's ``after_step``,
        ``get_reward`` and ``get_observation`` in one, for a task whose
        ``get_termination`` always returns None (``KneeTask.step_readings``). None:
        every step is ``control.Environment.step``.
    flat_observation : bool
        Each observation as ``{"observations": one array}`` (``flat``).
    **kwargs
        ``control.Environment``'s others (``time_limit``, ``n_sub_steps``,
        ``legacy_step``, ...).
    """

    def __init__(
        self,
        physics: Any,
        task: Any,
        readings: Callable[[Any], tuple[float, Any]] | None = None,
        flat_observation: bool = False,
        **kwargs: Any,
    ) -> None:
        super().__init__(physics, task, flat_observation=False, **kwargs)
        self.flat_observation = bool(flat_observation)
        self._fused = readings is not None
        self._readings = None if self.flat_observation else readings

    def reset(self) -> dm_env.TimeStep:
        """Starts a new episode: ``control.Environment.reset``'s first time step.

        Returns
        -------
        dm_env.TimeStep
            The first time step (reward and discount None).
        """
        return self._flattened(super().reset())

    def step(self, action: Any) -> dm_env.TimeStep:
        """Updates the environment with ``action``: ``control.Environment.step``'s time step.

        Parameters
        ----------
        action : array_like
            The motor command, shape (1,), V.

        Returns
        -------
        dm_env.TimeStep
            The next time step (after the time limit's last, the first of a new episode).
        """
        if self._reset_next_step:
            return self.reset()
        if self._readings is None:
            return self._flattened(super().step(action))
        return self._control_step(action, self._readings)

    def reset_values(self) -> dm_env.TimeStep:
        """``reset``, the observation as floats.

        Returns
        -------
        dm_env.TimeStep
            The first time step; its observation the task's values (``KneeTask.observed``).
        """
        time_step = super().reset()
        return time_step._replace(observation=self._values(time_step.observation))

    def step_values(self, command: float) -> dm_env.TimeStep:
        """``step`` with the command as a float, the observation as floats.

        The same episode as ``step([command])``, bit for bit: the same state, reward,
        discount and step type, the observation's values as ``KneeTask.observed`` gives
        them (a float each, in ``OBSERVATION_KEYS`` order).

        Parameters
        ----------
        command : float
            The motor command, V.

        Returns
        -------
        dm_env.TimeStep
            The next time step (after the time limit's last, the first of a new episode),
            its observation a tuple of floats.
        """
        if self._reset_next_step:
            return self.reset_values()
        if not self._fused:
            time_step = super().step((command,))
            return time_step._replace(observation=self._values(time_step.observation))
        return self._control_step((command,), self._reward_and_values)

    def _control_step(
        self, action: Any, readings: Callable[[Any], tuple[float, Any]]
    ) -> dm_env.TimeStep:
        """``control.Environment.step``'s calls with the task's after the physics in one
        (``readings``), and no termination: the knee task's control step."""
        task, physics = self._task, self._physics
        task.before_step(action, physics)
        physics.step(self._n_sub_steps)
        reward, observation = readings(physics)
        self._step_count += 1
        kind = _MID
        if self._step_count >= self._step_limit:
            self._reset_next_step, kind = True, _LAST
        return _new_time_step(dm_env.TimeStep, (kind, reward, 1.0, observation))

    def _reward_and_values(self, physics: Any) -> tuple[float, tuple[float, ...]]:
        """``readings`` of ``step_values``: the reward and the observation's values."""
        return self._task.step_reward(physics), self._task.observed()

    def _values(self, observation: Mapping[str, np.ndarray]) -> tuple[float, ...]:
        """An observation's values as floats: the task's own when it is a knee task's."""
        if self._fused:
            return self._task.observed()
        return tuple(float(value.ravel()[0]) for value in observation.values())

    def observation_spec(self) -> Mapping[str, specs.Array]:
        """The observation's spec: an ``Array`` per entry, named by its key.

        Returns
        -------
        collections.OrderedDict
            Key -> ``dm_env.specs.Array`` of its shape and dtype, in the observation's
            order (the flat observation's one entry when flat).
        """
        observation = self._task.get_observation(self._physics)
        if self.flat_observation:
            observation = flat(observation)
        return collections.OrderedDict(
            (key, specs.Array(value.shape, value.dtype, name=key))
            for key, value in observation.items()
        )

    def _flattened(self, time_step: dm_env.TimeStep) -> dm_env.TimeStep:
        if not self.flat_observation:
            return time_step
        return time_step._replace(observation=flat(time_step.observation))


__all__ = ["KneeEnvironment", "flat"]
