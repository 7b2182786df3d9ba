"""gymnasium: the registered environments pass check_env, reseed, flatten and render."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")
from gymnasium.utils.env_checker import check_env  # noqa: E402

import knee_testbed  # noqa: E402
import knee_testbed.gym  # noqa: E402
from knee_testbed.tasks import OBSERVATION_KEYS  # noqa: E402

GUIDE = Path(__file__).resolve().parents[1] / "docs" / "gymnasium.md"


def test_every_task_is_registered():
    assert set(knee_testbed.gym.ENV_IDS.values()) == set(knee_testbed.TASKS)
    for env_id in knee_testbed.gym.ENV_IDS:
        assert env_id in gymnasium.registry


@pytest.mark.parametrize("fidelity", knee_testbed.FIDELITIES)
def test_check_env_passes(fidelity):
    env = gymnasium.make("knee_testbed/Step-v0", fidelity=fidelity)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # unbounded angle spaces are by design
        check_env(env.unwrapped)


def _rollout(env, seed: int, n: int = 300) -> np.ndarray:
    observations = [env.reset(seed=seed)[0]]
    for k in range(n):
        observations.append(env.step(np.array([0.6 * np.sin(0.02 * k)]))[0])
    return np.array(observations)


@pytest.mark.parametrize("fidelity", knee_testbed.FIDELITIES)
def test_same_seed_same_episode_on_one_env(fidelity):
    env = gymnasium.make("knee_testbed/TrackSine-v0", fidelity=fidelity)
    first = _rollout(env, 7)
    _rollout(env, 8)
    np.testing.assert_array_equal(_rollout(env, 7), first)
    assert not np.array_equal(_rollout(env, 8)[0], first[0])  # the play positions differ


def test_flat_observation_in_the_testbeds_order_and_back():
    env = gymnasium.make("knee_testbed/Hold-v0", fidelity="ideal")
    observation, _ = env.reset(seed=0)
    assert observation.shape == (len(OBSERVATION_KEYS),)
    as_dict = knee_testbed.gym.observation_dict(env, observation)
    assert list(as_dict) == list(OBSERVATION_KEYS)
    np.testing.assert_array_equal(np.concatenate(list(as_dict.values())), observation)


def test_task_arguments_and_truncation():
    env = gymnasium.make("knee_testbed/TrackSine-v0", fidelity="ideal", amplitude_deg=5.0)
    assert env.unwrapped._env.task.amplitude == pytest.approx(np.radians(5.0))
    env = gymnasium.make("knee_testbed/Step-v0", fidelity="ideal")  # a 10 s episode
    env.reset(seed=0)
    steps, terminated, truncated = 0, False, False
    while not (terminated or truncated):
        _, _, terminated, truncated, _ = env.step(np.zeros(1))
        steps += 1
    assert truncated and not terminated and steps == int(round(10.0 / env.unwrapped.dt))
    with pytest.raises(ValueError, match="task_kwargs"):
        gymnasium.make("knee_testbed/Step-v0", no_such_argument=1)


def test_rgb_array_frames():
    env = gymnasium.make(
        "knee_testbed/Hold-v0", fidelity="ideal", render_mode="rgb_array", width=96, height=64
    )
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (64, 96, 3) and frame.dtype == np.uint8 and frame.std() > 0
    assert env.metadata["render_fps"] == pytest.approx(1000.0)
    with pytest.raises(ValueError, match="render_mode"):
        gymnasium.make("knee_testbed/Hold-v0", render_mode="human")


def test_the_guides_example_runs():
    text = GUIDE.read_text()
    example = re.search(r"```python\n(import gymnasium.*?)```", text, re.S)
    assert example, "docs/gymnasium.md has a gymnasium example"
    namespace: dict = {}
    exec(compile(example.group(1), "docs/gymnasium.md example", "exec"), namespace)
    assert namespace["returns"]["pid"] > namespace["returns"]["random"]
