"""Tasks registered once, by a decorator beside each class: ``TASKS``, ``task_info`` and
the gymnasium ids all come from the registry, and a task added by the decorator (here,
in a test) is known everywhere without another table to edit."""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import math
import pkgutil
import subprocess
import sys

import gymnasium
import numpy as np
import pytest

import knee_testbed
import knee_testbed.gym
import knee_testbed.tasks
from knee_testbed.errors import InvalidInputError
from knee_testbed.runs.inputs import resolve_task_kwargs
from knee_testbed.tasks import registry
from knee_testbed.tasks.knee import KneeTask
from knee_testbed.tasks.registry import TaskArguments, argument, register, task_info

SWAY_ID = "knee_testbed/Sway-v0"


@pytest.fixture
def sway():
    """Registers a task of the test's own, ``sway``, by the decorator; removed afterwards."""
    tasks, infos = dict(registry._TASKS), dict(registry.TASK_INFO)

    @dataclasses.dataclass(frozen=True)
    class SwayArguments(TaskArguments):
        """``sway``: r(t) = A sin(pi t)."""

        amplitude_deg: float = argument(5.0, "deg", 0.0, 10.0, "amplitude A", "a small sway")

    @register(
        "sway",
        kind="tracking",
        arguments=SwayArguments,
        default_duration=2.0,
        gym_id=SWAY_ID,
        doc="sway gently about the hanging position",
    )
    class Sway(KneeTask):
        def reference(self, t: float) -> tuple[float, float, float]:
            a = math.radians(self.arguments.amplitude_deg)
            return a * math.sin(math.pi * t), a * math.pi * math.cos(math.pi * t), 0.0

    yield Sway
    registry._TASKS.clear()
    registry._TASKS.update(tasks)
    registry.TASK_INFO.clear()
    registry.TASK_INFO.update(infos)
    gymnasium.registry.pop(SWAY_ID, None)


def test_a_task_added_by_the_decorator_is_in_tasks_task_info_and_load(sway):
    # Listed with its kind's tasks (KINDS order), wherever TASKS is read.
    expected = ("chirp", "gait", "track_sine", "sway", "step", "disturbance", "hold")
    assert knee_testbed.TASKS == knee_testbed.tasks.TASKS == registry.TASKS == expected
    assert tuple(registry.TASK_INFO) == expected
    info = task_info("sway")
    assert (info.kind, info.default_duration, info.gym_id) == ("tracking", 2.0, SWAY_ID)
    # Its own argument, then the start every task takes (one declaration, the registry's).
    assert info.argument_names == ("amplitude_deg", "start_spread") and sway.info is info
    assert "amplitude_deg : float, default 5" in inspect.getdoc(info.arguments)
    env = knee_testbed.load("sway", fidelity="ideal", task_kwargs={"amplitude_deg": np.int64(3)})
    assert env.task.info is info and env.task.arguments.amplitude_deg == 3.0
    time_step = env.reset()
    assert time_step.observation["reference"][0] == 0.0
    assert env._step_limit * env.control_timestep() == pytest.approx(2.0)
    with pytest.raises(InvalidInputError, match=r'task_kwargs\["amplitude_deg"\]: 11 deg'):
        resolve_task_kwargs("sway", {"amplitude_deg": 11})


def test_a_task_added_by_the_decorator_gets_its_gymnasium_id(sway):
    ids = knee_testbed.gym.register_environments()
    assert ids[SWAY_ID] == "sway" and SWAY_ID in gymnasium.registry
    assert gymnasium.registry[SWAY_ID].max_episode_steps == knee_testbed.gym.EPISODE_LENGTH
    env = gymnasium.make(SWAY_ID, fidelity="ideal", amplitude_deg=2.0)
    observation, _ = env.reset(seed=0)
    assert observation.shape == (len(knee_testbed.tasks.OBSERVATION_KEYS),)
    env.step(np.zeros(1))
    env.close()


def test_a_task_added_by_the_decorator_runs_through_run_experiment(sway):
    result = knee_testbed.run_experiment("pid", "sway", 0.2, fidelity="ideal", video=False)
    assert result.config["task"] == "sway" and result.metrics["diverged"] is False


def test_the_registered_ids_are_the_tasks():
    assert knee_testbed.gym.ENV_IDS == {
        "knee_testbed/TrackSine-v0": "track_sine",
        "knee_testbed/Step-v0": "step",
        "knee_testbed/Hold-v0": "hold",
        "knee_testbed/Chirp-v0": "chirp",
        "knee_testbed/Disturbance-v0": "disturbance",
        "knee_testbed/Gait-v0": "gait",
    }
    for env_id, task in knee_testbed.gym.ENV_IDS.items():
        assert task_info(task).gym_id == env_id
        assert gymnasium.registry[env_id].kwargs["task"] == task


@pytest.mark.parametrize(
    ("changes", "needle"),
    [
        ({"name": "step"}, "registered already"),
        ({"name": "not a name"}, "not an identifier"),
        ({"kind": "juggling"}, "kind 'juggling'"),
        ({"gym_id": "knee_testbed/Step-v0"}, "malformed or taken"),
        ({"gym_id": "Sway"}, "malformed or taken"),
        ({"default_duration": 0.0}, "default_duration"),
        ({"arguments": dict}, "TaskArguments dataclass"),
    ],
)
def test_a_registration_that_would_make_the_registry_ambiguous_is_refused(changes, needle):
    @dataclasses.dataclass(frozen=True)
    class Arguments(TaskArguments):
        """No arguments."""

    facts = {
        "name": "sway",
        "kind": "tracking",
        "arguments": Arguments,
        "default_duration": 1.0,
        "gym_id": SWAY_ID,
        "doc": "-",
    }
    facts.update(changes)
    before = registry.task_names()
    with pytest.raises(ValueError, match=needle):
        register(facts.pop("name"), **facts)(type("Sway", (KneeTask,), {}))
    assert registry.task_names() == before


def test_an_arguments_class_belongs_to_one_task():
    with pytest.raises(ValueError, match="already belongs to task 'hold'"):
        register(
            "hold_again",
            kind="hold",
            arguments=task_info("hold").arguments,
            default_duration=1.0,
            gym_id="knee_testbed/HoldAgain-v0",
            doc="-",
        )(type("HoldAgain", (KneeTask,), {}))


def test_every_module_of_the_package_but_the_base_the_environment_and_the_registry_is_one_task():
    package = knee_testbed.tasks
    modules = {m.name for m in pkgutil.iter_modules(package.__path__)}
    modules -= {"knee", "environment", "registry"}
    homes = {registry.task_class(task).__module__ for task in knee_testbed.TASKS}
    assert homes == {f"{package.__name__}.{name}" for name in modules}
    for name in modules:  # each task's arguments live beside its class
        module = importlib.import_module(f"{package.__name__}.{name}")
        assert any(
            info.arguments.__module__ == module.__name__ for info in registry.TASK_INFO.values()
        )


def test_the_task_facts_are_known_without_dm_controls_suite_nor_building_a_task():
    code = (
        "import sys, knee_testbed; "
        "info = knee_testbed.task_info('track_sine'); "
        "print(info.gym_id, ','.join(knee_testbed.TASKS), "
        "any(m.startswith('dm_control.suite') for m in sys.modules))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert done.stdout.split() == [
        "knee_testbed/TrackSine-v0",
        "chirp,gait,track_sine,step,disturbance,hold",
        "False",
    ]
