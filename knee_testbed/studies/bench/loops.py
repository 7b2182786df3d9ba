"""The control step's cost, loop by loop, against the bare physics of the same trajectory.

Full-fidelity knee, PID (Table 4.4) at 1 kHz on ``track_sine``, 4 physics steps of
0.25 ms per control step. Every round starts each loop from one saved state (the
environment's reset with its random state restored, ``mujoco.mj_setState`` for the bare
loops) and times a chunk of ``chunk`` simulated seconds of it with ``time.thread_time``:

- ``bare_replay``: ``mujoco.mj_step`` replaying the commands the environment loop gave,
  the same trajectory (checked bit for bit): the physics alone, the reference;
- ``float_pid``: ``PIDLaw`` on plain Python floats reading the knee angle and writing
  ``ctrl``, then ``mj_step``: the least a Python policy's loop costs;
- ``env_fixed``: ``env.step`` with the same actions given in advance (no policy);
- ``env_pid``: ``env.step`` with the PID policy (``controllers.make("pid")``);
- ``env_floats``: the environment's float interface beside dm_control's
  (``KneeEnvironment.step_values``) with the PID policy's (``float_command``): the same
  trajectory (checked bit for bit), without the observation's and the action's arrays;
- ``run_experiment``: one whole run of ``run_duration`` s (set-up, recording and metrics
  included), against the bare replay of that run's own commands in the same round.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

import controllers
from knee_testbed.plant.readings import chain_sum
from knee_testbed.runs.experiment import run_experiment
from knee_testbed.studies.bench.cpu import (
    CpuLoop,
    Report,
    interleave,
    per_step_row,
    thread_seconds,
)
from knee_testbed.tasks.knee import load

STATE = mujoco.mjtState.mjSTATE_INTEGRATION
"""The state a bare loop restores: everything ``mj_step`` integrates, the plugin's too."""


class Episode:
    """One environment and its saved start: the state every loop of a round starts from.

    Parameters
    ----------
    task, fidelity : str
        The task and the fidelity level.
    seed : int
        The task's seed.
    """

    def __init__(self, task: str = "track_sine", fidelity: str = "full", seed: int = 0) -> None:
        self.env = load(
            task, fidelity=fidelity, seed=seed, environment_kwargs={"time_limit": math.inf}
        )
        physics = self.env.physics
        self.model, self.data = physics.model.ptr, physics.data.ptr
        self.motor = physics.motor_actuator()
        self.n_sub = physics.params.n_sub_steps
        self.control_period = physics.params.control_period
        layout = physics.readings_layout()
        self.knees, self.motor_q = layout.knee_count, layout.motor
        self.random_state = self.env.task.random.get_state()
        self.first = self.env.reset()
        self.start = np.empty(mujoco.mj_stateSize(self.model, STATE))
        mujoco.mj_getState(self.model, self.data, self.start, STATE)

    def reset(self):
        """The environment reset to the saved start (its random state restored).

        Returns
        -------
        dm_env.TimeStep
            The first time step, the same every time.
        """
        self.env.task.random.set_state(self.random_state)
        return self.env.reset()

    def reset_values(self):
        """``reset`` on the environment's float interface (``KneeEnvironment.reset_values``).

        Returns
        -------
        dm_env.TimeStep
            The first time step, its observation as floats, the same every time.
        """
        self.env.task.random.set_state(self.random_state)
        return self.env.reset_values()

    def restore(self) -> None:
        """The bare model set to the saved start (``mj_setState``, then ``mj_forward``)."""
        mujoco.mj_setState(self.model, self.data, self.start, STATE)
        mujoco.mj_forward(self.model, self.data)

    def steps(self, seconds: float) -> int:
        """Control steps in ``seconds`` of simulated time.

        Parameters
        ----------
        seconds : float
            Simulated time, s.

        Returns
        -------
        int
            At least 1.
        """
        return max(1, int(round(seconds / self.control_period)))


def bare_replay(episode: Episode, commands: list[float]) -> tuple[float, float]:
    """``mj_step`` replaying ``commands`` from the saved start: CPU seconds and the motor
    angle before the last step.

    Parameters
    ----------
    episode : Episode
        The model and its start.
    commands : list of float
        One clipped command per control step, V.

    Returns
    -------
    tuple of float
        The loop's ``time.thread_time`` (s) and the motor angle (rad) after all but the
        last command (a run's last recorded row).
    """
    episode.restore()
    model, data, n_sub, motor = episode.model, episode.data, episode.n_sub, episode.motor
    ctrl, qpos = data.ctrl, data.qpos
    seen: list[float] = []

    def loop() -> None:
        for volts in commands[:-1]:
            ctrl[motor] = volts
            mujoco.mj_step(model, data, n_sub)
        seen.append(float(qpos[episode.motor_q]))
        ctrl[motor] = commands[-1]
        mujoco.mj_step(model, data, n_sub)

    return thread_seconds(loop), seen[0]


def float_pid(episode: Episode, steps: int) -> float:
    """``PIDLaw`` on floats and ``mj_step``, from the saved start: CPU seconds.

    Parameters
    ----------
    episode : Episode
        The model and its start.
    steps : int
        Control steps.

    Returns
    -------
    float
        ``time.thread_time`` of the loop, s.
    """
    episode.restore()
    model, data, n_sub, motor, knees = (
        episode.model, episode.data, episode.n_sub, episode.motor, episode.knees,
    )  # fmt: skip
    law = controllers.make("pid").law
    reference = episode.env.task.reference
    ctrl, qpos = data.ctrl, data.qpos

    def loop() -> None:
        for _ in range(steps):
            knee = chain_sum(qpos.tolist()[:knees])
            ctrl[motor] = law(reference(data.time)[0], knee)
            mujoco.mj_step(model, data, n_sub)

    return thread_seconds(loop)


def env_loop(episode: Episode, steps: int, actions: list[np.ndarray] | None) -> tuple:
    """``env.step`` from the saved start, with the PID policy or with ``actions``.

    Parameters
    ----------
    episode : Episode
        The environment and its start.
    steps : int
        Control steps.
    actions : list of numpy.ndarray, optional
        The actions to give, one per step; None: the PID policy's.

    Returns
    -------
    tuple
        ``time.thread_time`` of the loop (s), the actions given and the final ``qpos``.
    """
    env = episode.env
    time_step = episode.reset()
    given: list[np.ndarray] = []
    if actions is None:
        policy = controllers.make("pid")

        def loop() -> None:
            nonlocal time_step
            record = given.append
            for _ in range(steps):
                action = policy(time_step)
                record(action)
                time_step = env.step(action)

    else:
        given = actions

        def loop() -> None:
            for action in actions:
                env.step(action)

    seconds = thread_seconds(loop)
    return seconds, given, episode.data.qpos.copy()


def env_floats_loop(episode: Episode, steps: int) -> tuple[float, np.ndarray]:
    """``env.step_values`` from the saved start with the PID policy's ``float_command``.

    Parameters
    ----------
    episode : Episode
        The environment and its start.
    steps : int
        Control steps.

    Returns
    -------
    tuple
        ``time.thread_time`` of the loop (s) and the final ``qpos``.
    """
    env = episode.env
    policy = controllers.make("pid")
    time_step = episode.reset_values()

    def loop() -> None:
        nonlocal time_step
        command, step = policy.float_command, env.step_values
        for _ in range(steps):
            time_step = step(command(time_step.observation))

    seconds = thread_seconds(loop)
    return seconds, episode.data.qpos.copy()


def bare_physics_us(chunk: float = 2.0, rounds: int = 5) -> float:
    """The bare replay's CPU microseconds per control step: the reference of a section.

    The PID episode's commands from the saved start through the environment once, then
    ``mj_step`` replaying them ``rounds`` times.

    Parameters
    ----------
    chunk : float, default 2.0
        Simulated seconds replayed per round.
    rounds : int, default 5
        Rounds (at least 1).

    Returns
    -------
    float
        The median over the rounds, us.
    """
    import statistics

    episode = Episode()
    steps = episode.steps(chunk)
    _, actions, _ = env_loop(episode, steps, None)
    commands = [min(max(float(a[0]), -1.0), 1.0) for a in actions]
    seconds = [bare_replay(episode, commands)[0] for _ in range(max(1, rounds))]
    return statistics.median(seconds) / steps * 1e6


class _Round:
    """The loops of one round, in order, and the checks that tie them to one trajectory.

    ``env_pid`` runs first and records the actions the others give or replay; each loop
    returns its CPU seconds (``interleave``'s ``CpuLoop``).
    """

    def __init__(self, episode: Episode, steps: int, run_duration: float) -> None:
        self.episode, self.steps, self.run_duration = episode, steps, run_duration
        self.checks = {
            "replay": True,
            "fixed": True,
            "floats": True,
            "run_replay": True,
            "run_start": True,
        }

    def loops(self) -> dict[str, CpuLoop]:
        """The loops by row name, in the order a round runs them."""
        return {
            "env_pid": self.env_pid,
            "env_fixed": self.env_fixed,
            "env_floats": self.env_floats,
            "bare_replay": self.replay,
            "float_pid": lambda: float_pid(self.episode, self.steps),
            "run_experiment": self.run,
            "run_replay": self.run_replay,
        }

    def env_pid(self) -> float:
        seconds, self.actions, self.qpos = env_loop(self.episode, self.steps, None)
        self.commands = [min(max(float(a[0]), -1.0), 1.0) for a in self.actions]
        return seconds

    def env_fixed(self) -> float:
        seconds, _, qpos = env_loop(self.episode, self.steps, self.actions)
        self.checks["fixed"] &= bool(np.array_equal(qpos, self.qpos))
        return seconds

    def env_floats(self) -> float:
        seconds, qpos = env_floats_loop(self.episode, self.steps)
        self.checks["floats"] &= bool(np.array_equal(qpos, self.qpos))
        return seconds

    def replay(self) -> float:
        seconds, _ = bare_replay(self.episode, self.commands)
        self.checks["replay"] &= bool(np.array_equal(self.episode.data.qpos, self.qpos))
        return seconds

    def run(self) -> float:
        done: dict = {}
        seconds = thread_seconds(
            lambda: done.update(
                run=run_experiment("pid", duration=self.run_duration, seed=0, video=False)
            )
        )
        self.result = done["run"]
        self.run_commands = self.result.timeseries["u"].tolist()
        shared = min(self.steps, len(self.run_commands))
        self.checks["run_start"] &= self.run_commands[:shared] == self.commands[:shared]
        return seconds

    def run_replay(self) -> float:
        seconds, motor = bare_replay(self.episode, self.run_commands)
        last = float(self.result.timeseries["motor_angle"][-1])
        self.checks["run_replay"] &= motor == last
        return seconds


def bench_loops(chunk: float = 2.0, run_duration: float = 100.0, rounds: int = 5) -> Report:
    """The loops of the module docstring, ``rounds`` interleaved rounds.

    Parameters
    ----------
    chunk : float, default 2.0
        Simulated seconds of each step loop per round.
    run_duration : float, default 100.0
        Simulated seconds of each ``run_experiment`` (and of its bare replay).
    rounds : int, default 5
        Rounds (at least 1).

    Returns
    -------
    Report
        Rows ``bare_replay``, ``float_pid``, ``env_floats``, ``env_fixed``, ``env_pid`` (against the
        chunk's bare replay) and ``run_experiment`` (against its own bare replay), each
        with ``us_min``, ``us_median``, ``x_bare``, ``x_bare_of_min`` and
        ``overhead_us`` (``cpu.per_step_row``); facts ``chunk_steps``, ``run_steps``,
        ``rounds``, ``physics_steps_per_control_step`` and the checks
        ``replay_bit_identical`` (the replay ends in the environment loop's state, every
        round), ``fixed_actions_bit_identical`` (so does the loop of given actions),
        ``floats_bit_identical`` (and the float interface's loop),
        ``run_replay_bit_identical`` (the replay of a run's commands reaches its last
        recorded motor angle) and ``run_starts_as_env`` (the run's first commands are the
        environment loop's).
    """
    episode = Episode()
    steps, run_steps = episode.steps(chunk), episode.steps(run_duration)
    round_ = _Round(episode, steps, run_duration)
    times = interleave(round_.loops(), rounds)
    report = Report()
    for name in ("bare_replay", "float_pid", "env_floats", "env_fixed", "env_pid"):
        report.rows[name] = per_step_row(times[name], steps, times["bare_replay"])
    report.rows["run_experiment"] = per_step_row(
        times["run_experiment"], run_steps, times["run_replay"]
    )
    checks = round_.checks
    report.facts.update(
        chunk_steps=float(steps),
        run_steps=float(run_steps),
        rounds=float(len(times["bare_replay"])),
        physics_steps_per_control_step=float(episode.n_sub),
        replay_bit_identical=float(checks["replay"]),
        fixed_actions_bit_identical=float(checks["fixed"]),
        floats_bit_identical=float(checks["floats"]),
        run_replay_bit_identical=float(checks["run_replay"]),
        run_starts_as_env=float(checks["run_start"]),
    )
    report.notes.append(
        "CPU us per control step (min, median of the rounds); x_bare: the median of the"
        " rounds' ratios to the bare replay of the same trajectory (run_experiment's: of"
        " its own commands)"
    )
    return report
