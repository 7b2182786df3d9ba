"""The run loop's observers: blocks of rows that tile the run, the outcome once, nothing per
step; a diverged run's last block carries its divergence."""

from __future__ import annotations

import math

import numpy as np
import pytest
from dm_control.rl import control

import controllers
import knee_testbed
from knee_testbed.runs.loop import BLOCK_S, ControlLoop, LoopOutcome, RunObserver
from knee_testbed.runs.observers import RunTable
from knee_testbed.runs.rows import Block


class Watcher(RunObserver):
    """Keeps every block and outcome it is given."""

    def __init__(self) -> None:
        self.blocks: list[Block] = []
        self.outcomes: list[LoopOutcome] = []
        self.closed = 0

    def rows(self, block: Block) -> None:
        self.blocks.append(block)

    def end(self, outcome: LoopOutcome) -> None:
        self.outcomes.append(outcome)

    def close(self) -> None:
        self.closed += 1


def loop_of(law: str = "pid", **kwargs) -> ControlLoop:
    env = knee_testbed.load(
        "track_sine", seed=3, environment_kwargs={"time_limit": math.inf}, **kwargs
    )
    return ControlLoop(env, controllers.make(law), law, law_timeout=None)


def test_observers_get_half_second_blocks_that_tile_the_run_and_the_outcome_once():
    loop = loop_of()
    loop.reset()
    steps = 2300
    watcher, table = Watcher(), RunTable(steps, None)
    outcome = loop.run(steps, [watcher, table])
    per_block = int(round(BLOCK_S / loop.period))
    assert [block.count for block in watcher.blocks] == [per_block] * 4 + [300]
    assert [block.first for block in watcher.blocks] == [0, 500, 1000, 1500, 2000]
    assert watcher.outcomes == [outcome] and outcome.rows == steps and outcome.divergence is None
    series = table.table.columns()
    assert np.array_equal(np.concatenate([b.times() for b in watcher.blocks]), series["t"])
    knee = np.concatenate([b.readings["knee_angle"] for b in watcher.blocks])
    assert np.array_equal(knee, series["knee_angle"])
    assert all(block.divergence is None for block in watcher.blocks)


def test_a_diverged_run_ends_with_a_cut_block_that_carries_its_divergence():
    """A law that returns NaN after 0.7 s: the second block stops there, says why, and the
    observers get no block after it."""

    class Blows:
        def __init__(self) -> None:
            self.law, self.steps = controllers.make("pid"), 0

        def reset(self) -> None:
            self.law.reset()

        def __call__(self, time_step):
            self.steps += 1
            return np.array([math.nan]) if self.steps > 700 else self.law(time_step)

    env = knee_testbed.load("track_sine", environment_kwargs={"time_limit": math.inf})
    loop = ControlLoop(env, Blows(), "blows", law_timeout=None)
    loop.reset()
    watcher = Watcher()
    outcome = loop.run(2000, [watcher])
    assert [block.count for block in watcher.blocks] == [500, 200]
    assert watcher.blocks[0].divergence is None
    assert watcher.blocks[-1].divergence == outcome.divergence
    assert outcome.divergence.reason == "non-finite controller output"
    assert outcome.divergence.time == 700 * loop.period and outcome.rows == 700


def _stepped_by_hand(policy, task: str, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """The commands and knee angles of ``policy`` on dm_control's ``Environment.step``."""
    knee_env = knee_testbed.load(task, seed=3)
    env = control.Environment(knee_env.physics, knee_env.task, n_sub_steps=4, legacy_step=False)
    time_step = env.reset()
    policy.reset()
    commands, knees = [], []
    for _ in range(steps):
        knees.append(env.physics.joint_readings()[1])
        action = policy(time_step)
        commands.append(float(action[0]))
        time_step = env.step(action)
    return np.array(commands), np.array(knees)


@pytest.mark.parametrize("law", sorted(controllers.REGISTRY))
@pytest.mark.parametrize("task", ["track_sine", "step"])
def test_every_registered_law_on_the_float_path_steps_as_dm_control_bit_for_bit(law, task):
    """The loop steps a registered law on ``float_command``; its commands and states are
    those of the law called on dm_control's time steps, bit for bit."""
    env = knee_testbed.load(task, seed=3, environment_kwargs={"time_limit": math.inf})
    loop = ControlLoop(env, controllers.make(law), law, law_timeout=None)
    assert loop.on_floats and controllers.REGISTRY[law].reads_floats
    loop.reset()
    steps, table = 700, RunTable(700, None)
    assert loop.run(steps, [table]).divergence is None
    series = table.table.columns()
    commands, knees = _stepped_by_hand(controllers.make(law), task, steps)
    assert np.array_equal(series["u"], commands)
    assert np.array_equal(series["knee_angle"], knees)


def test_a_controller_whose_own_control_reads_arrays_gets_dm_control_s_observation():
    """A subclass defining ``control`` gets arrays (``reads_floats`` off) on the float path,
    one keeping its own ``__call__`` the time steps, and both step as dm_control does."""

    class Doubled(controllers.PID):
        def control(self, observation):
            assert observation["knee_angle"].shape == (1,)
            return 0.5 * float((observation["knee_angle"] * 2)[0]) + super().control(observation)

    class OwnCall(controllers.PID):
        def __call__(self, time_step):
            assert time_step.reward is None or 0 < time_step.reward <= 1
            return super().__call__(time_step)

    assert not Doubled.reads_floats and OwnCall.reads_floats
    for policy, on_floats in ((Doubled(), True), (OwnCall(), False)):
        env = knee_testbed.load("track_sine", seed=3, environment_kwargs={"time_limit": math.inf})
        loop = ControlLoop(env, policy, "mine", law_timeout=None)
        assert loop.on_floats is on_floats
        loop.reset()
        table = RunTable(300, None)
        loop.run(300, [table])
        commands, _ = _stepped_by_hand(type(policy)(), "track_sine", 300)
        assert np.array_equal(table.table.columns()["u"], commands)
