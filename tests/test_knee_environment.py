"""``knee_testbed.load``'s environment steps as dm_control's ``control.Environment``, time
step for time step, bit for bit: on every task and fidelity, through a time limit and the
reset after it, with a task that overrides a step method, and flat."""

from __future__ import annotations

import collections
import math

import dm_env
import numpy as np
import pytest
from dm_control.rl import control

import controllers
import knee_testbed
from knee_testbed.plant.params import FIDELITIES, fidelity_features
from knee_testbed.tasks.environment import KneeEnvironment
from knee_testbed.tasks.knee import OBSERVATION_KEYS, steps_fused
from knee_testbed.tasks.track_sine import TrackSine


def dm_control_twin(task: str, fidelity: str, seed: int, **environment_kwargs):
    """The task built as ``load`` builds it, stepped by dm_control's own Environment."""
    knee_env = knee_testbed.load(task, fidelity=fidelity, seed=seed)
    kwargs = {
        "time_limit": knee_testbed.task_info(task).default_duration,
        "n_sub_steps": knee_env.physics.params.n_sub_steps,
        "legacy_step": False,
    }
    kwargs.update(environment_kwargs)
    return control.Environment(knee_env.physics, knee_env.task, **kwargs)


def assert_same_time_step(mine, theirs) -> None:
    assert mine.step_type == theirs.step_type
    assert mine.reward == theirs.reward and mine.discount == theirs.discount
    assert type(mine.reward) is type(theirs.reward)
    assert list(mine.observation) == list(theirs.observation)
    for key, value in theirs.observation.items():
        assert mine.observation[key].dtype == value.dtype
        assert np.array_equal(mine.observation[key], value), key


def step_both(mine, theirs, steps: int, law: str = "pid") -> list:
    """Steps both with one law each (fresh, the same gains), comparing every time step."""
    policies = controllers.make(law), controllers.make(law)
    time_steps = [mine.reset(), theirs.reset()]
    kinds = []
    for _ in range(steps):
        assert_same_time_step(*time_steps)
        assert np.array_equal(mine.physics.data.qpos, theirs.physics.data.qpos)
        kinds.append(time_steps[0].step_type)
        if time_steps[0].first():
            for policy in policies:
                policy.reset()
        time_steps = [
            env.step(policy(ts))
            for env, policy, ts in zip((mine, theirs), policies, time_steps, strict=True)
        ]
    return kinds


@pytest.mark.parametrize("fidelity", FIDELITIES)
@pytest.mark.parametrize("task", knee_testbed.TASKS)
def test_the_knee_environment_steps_as_dm_control_through_a_time_limit(task, fidelity):
    """The same time steps, state and types as ``control.Environment.step``, across the
    time limit's LAST and the reset after it."""
    limit = 0.05  # 50 control steps an episode
    mine = knee_testbed.load(
        task, fidelity=fidelity, seed=7, environment_kwargs={"time_limit": limit}
    )
    assert isinstance(mine, KneeEnvironment) and isinstance(mine, control.Environment)
    assert steps_fused(mine.task)
    theirs = dm_control_twin(task, fidelity, 7, time_limit=limit)
    kinds = step_both(mine, theirs, 130)
    assert kinds.count(dm_env.StepType.LAST) == 2
    assert kinds[0].first() and kinds[50].last() and kinds[51].first()


def test_a_task_that_overrides_a_step_method_is_stepped_by_dm_control_s_step():
    """A subclass's own reward is used: the fused step stands only for ``KneeTask``'s."""

    class Halved(TrackSine):
        def get_reward(self, physics):
            return 0.5 * super().get_reward(physics)

    env = knee_testbed.load("track_sine", seed=2)
    task = Halved(env.task.params, fidelity_features("full"), random=2)
    assert not steps_fused(task)
    mine = KneeEnvironment(env.physics, task, readings=None, n_sub_steps=4, legacy_step=False)
    twin = knee_testbed.load("track_sine", seed=2)
    twin_task = Halved(twin.task.params, fidelity_features("full"), random=2)
    theirs = control.Environment(twin.physics, twin_task, n_sub_steps=4, legacy_step=False)
    step_both(mine, theirs, 40)
    assert 0 < mine.step([0.0]).reward <= 0.5


def test_the_flat_observation_is_dm_control_s_of_the_ordered_observation():
    """Flat: dm_control's flattening of the observation as an OrderedDict, in
    ``OBSERVATION_KEYS`` order, with its spec."""
    mine = knee_testbed.load(
        "step", seed=4, environment_kwargs={"flat_observation": True, "time_limit": math.inf}
    )
    keyed = knee_testbed.load("step", seed=4, environment_kwargs={"time_limit": math.inf})
    policies = controllers.make("pid"), controllers.make("pid")
    flat_step, keyed_step = mine.reset(), keyed.reset()
    for _ in range(30):
        expected = control.flatten_observation(collections.OrderedDict(keyed_step.observation))
        assert list(flat_step.observation) == ["observations"]
        assert np.array_equal(flat_step.observation["observations"], expected["observations"])
        assert np.array_equal(
            expected["observations"],
            np.concatenate([keyed_step.observation[key] for key in OBSERVATION_KEYS]),
        )
        assert flat_step.reward == keyed_step.reward
        flat_step = mine.step(policies[0](keyed_step))
        keyed_step = keyed.step(policies[1](keyed_step))
    spec = mine.observation_spec()["observations"]
    assert spec.shape == (len(OBSERVATION_KEYS),) and spec.dtype == np.float64


def test_the_observation_spec_is_dm_control_s():
    mine = knee_testbed.load("hold", seed=1)
    theirs = dm_control_twin("hold", "full", 1)
    mine.reset(), theirs.reset()
    assert mine.observation_spec() == theirs.observation_spec()
    assert list(mine.observation_spec()) == list(OBSERVATION_KEYS)


@pytest.mark.parametrize("fidelity", FIDELITIES)
@pytest.mark.parametrize("task", knee_testbed.TASKS)
def test_the_float_interface_steps_the_same_episode_as_step(task, fidelity):
    """``step_values`` with the policy's ``float_command``: the same state, rewards,
    discounts and step types as ``step`` with the policy, the observation's values as
    floats, through a time limit and the reset after it."""
    limit = 0.05
    kwargs = {"fidelity": fidelity, "seed": 5, "environment_kwargs": {"time_limit": limit}}
    arrays, floats = knee_testbed.load(task, **kwargs), knee_testbed.load(task, **kwargs)
    policies = controllers.make("pid"), controllers.make("pid")
    keyed, valued = arrays.reset(), floats.reset_values()
    for _ in range(130):
        assert valued.step_type == keyed.step_type
        assert valued.reward == keyed.reward and valued.discount == keyed.discount
        assert type(valued.observation) is tuple
        assert all(type(value) is float for value in valued.observation)
        assert valued.observation == tuple(keyed.observation[key][0] for key in OBSERVATION_KEYS)
        assert np.array_equal(floats.physics.data.qpos, arrays.physics.data.qpos)
        if keyed.first():
            for policy in policies:
                policy.reset()
        action = policies[0](keyed)
        command = policies[1].float_command(valued.observation)
        assert command == float(action[0])
        keyed, valued = arrays.step(action), floats.step_values(command)


def test_the_float_interface_of_a_task_that_overrides_a_step_method_is_its_step():
    class Halved(TrackSine):
        def get_reward(self, physics):
            return 0.5 * super().get_reward(physics)

    def built():
        env = knee_testbed.load("track_sine", seed=2)
        task = Halved(env.task.params, fidelity_features("full"), random=2)
        return KneeEnvironment(env.physics, task, n_sub_steps=4, legacy_step=False)

    arrays, floats = built(), built()
    keyed, valued = arrays.reset(), floats.reset_values()
    for _ in range(20):
        assert valued.reward == keyed.reward
        assert valued.observation == tuple(float(v[0]) for v in keyed.observation.values())
        keyed, valued = arrays.step([0.3]), floats.step_values(0.3)
    assert 0 < valued.reward <= 0.5
