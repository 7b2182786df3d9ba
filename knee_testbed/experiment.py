"""One experiment: a controller on a task, recorded, measured, and written as a run folder.

``run_experiment`` steps a ``knee_testbed.load`` environment with a controller for a
duration, records the timeseries (``knee_testbed.timeseries.COLUMNS``) once per control step, renders the video
while it runs (one frame per video frame), computes the metrics and, given ``out``,
writes the run folder:

- ``config.json``: everything needed to rerun it exactly (controller, all gains, task,
  duration, fidelity, seed, every parameter, video settings, package versions, the
  source's git commit and the command line); ``rerun(folder)`` repeats it;
- ``metrics.json``, ``timeseries.csv``, ``plot.png`` and ``video.mp4``.

The folder is written beside the target under a temporary name and renamed when
complete, so it is either complete or absent. An existing target may be replaced only
if it is a run folder (holds ``config.json``).

A run that diverges (dm_control's ``PhysicsError`` on a MuJoCo warning, a non-finite
command, a non-finite or absurd state such as |knee| > pi) stops there and is still
written, with ``"diverged": true``, the time and the reason in its metrics, and no
tracking numbers.

Its inputs are resolved and validated in ``knee_testbed.run_inputs``."""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from knee_testbed import metrics as metrics_module
from knee_testbed import timeseries as timeseries_module
from knee_testbed.errors import InvalidInputError, InvalidRunFolderError
from knee_testbed.output import CONFIG_FILE, check_out, provenance, staged_folder, write_json
from knee_testbed.params import Fidelity, KneeParams, fidelity_features
from knee_testbed.run_inputs import (
    command_line,
    make_controller,
    param_overrides,
    resolve_duration,
    resolve_params,
    resolve_task_kwargs,
    validate_seed,
    video_settings,
)
from knee_testbed.timeseries import Recorder
from knee_testbed.video.settings import VideoSettings

ABSURD_ANGLE = math.pi
"""|knee angle| beyond this (rad) is a diverged simulation, not a knee."""


ABSURD_SPEED = 1.0e3
"""|knee or motor velocity| beyond this (rad/s) is a diverged simulation."""


@dataclasses.dataclass
class Result:
    """A run: its metrics, its timeseries (``knee_testbed.timeseries.COLUMNS``), its config and folder."""

    metrics: dict[str, Any]
    timeseries: dict[str, np.ndarray]
    config: dict[str, Any]
    path: Path | None = None
    gap_ends: tuple[float, float] = (0.0, 0.0)

    @property
    def diverged(self) -> bool:
        return bool(self.metrics.get("diverged"))

    @property
    def controller(self) -> str:
        return str(self.config["controller"])

    @property
    def video_path(self) -> Path | None:
        if self.path is None or not (self.path / "video.mp4").is_file():
            return None
        return self.path / "video.mp4"

    def summary(self) -> str:
        """The metrics as aligned ``key value`` lines."""
        lines = []
        for key, value in self.metrics.items():
            text = f"{value:.6g}" if isinstance(value, float) else json.dumps(value)
            lines.append(f"  {key:<22} {text}")
        return "\n".join(lines)


class _DivergenceError(Exception):
    def __init__(self, time: float, reason: str) -> None:
        super().__init__(reason)
        self.time = time
        self.reason = reason


def _check_state(readings: tuple[float, ...], time_now: float) -> None:
    """Raises ``_DivergenceError`` if ``KneePhysics.readings()`` show a state no knee reaches."""
    knee, motor, _, knee_rate, motor_rate = readings[:5]
    # One chain of comparisons a step (a NaN fails each); the reason only when it fails.
    if (
        abs(knee) <= ABSURD_ANGLE
        and abs(knee_rate) <= ABSURD_SPEED
        and abs(motor_rate) <= ABSURD_SPEED
        and math.isfinite(motor)
    ):
        return
    if not all(math.isfinite(x) for x in (knee, motor, knee_rate, motor_rate)):
        raise _DivergenceError(time_now, "non-finite state")
    if abs(knee) > ABSURD_ANGLE:
        raise _DivergenceError(time_now, f"|knee angle| {abs(knee):.3g} rad > pi")
    raise _DivergenceError(time_now, f"speed above {ABSURD_SPEED:g} rad/s")


def run_experiment(
    controller: Any = "pid",
    task: str = "track_sine",
    duration: float | None = None,
    fidelity: str | Fidelity = "full",
    params: KneeParams | Mapping[str, Any] | None = None,
    seed: int = 0,
    *,
    gains: Mapping[str, Any] | None = None,
    controller_params: KneeParams | Mapping[str, Any] | None = None,
    task_kwargs: Mapping[str, Any] | None = None,
    out: str | Path | None = None,
    video: bool | VideoSettings = True,
    timeseries: str = "csv",
    progress: bool = False,
    on_progress: Callable[[float], None] | None = None,
) -> Result:
    """Runs ``controller`` (a registry name or a policy) on ``task`` and measures it.

    ``duration`` defaults to the task's; ``params`` is a ``KneeParams`` or a mapping of
    overrides of the defaults; ``gains`` override the controller's defaults;
    ``controller_params`` are the nominal parameters a named controller is designed for
    (default: the plant's own, ``params``): a robustness study gives the nominal ones
    here and the perturbed plant in ``params``. With
    ``out`` the run folder is written there (with ``video.mp4`` unless ``video`` is
    False; a ``VideoSettings`` sets fps, size and quality) and the timeseries as
    ``timeseries.csv`` or, with ``timeseries="npz"``, ``timeseries.npz``. ``fidelity`` is
    a level's name or a ``Fidelity``; the config records its name.

    Raises
    ------
    InvalidInputError
        On bad input (naming the argument: ``task``, ``fidelity``, ``duration``, ``seed``,
        ``task_kwargs``...), before anything is simulated or written.
    UnsafeOutputError
        If ``out`` is a folder the testbed did not write.
    """
    from knee_testbed.tasks import load, validate_task

    validate_task(task)
    features = fidelity_features(fidelity)
    if timeseries not in timeseries_module.FORMATS:
        raise InvalidInputError(
            f"choose one of {', '.join(timeseries_module.FORMATS)}, got {timeseries!r}",
            argument="timeseries",
        )
    plant = resolve_params(params)
    duration = resolve_duration(task, duration, plant.control_period)
    seed = validate_seed(seed)
    design = plant if controller_params is None else resolve_params(controller_params)
    policy, name, all_gains, gain_overrides = make_controller(controller, design, gains)
    settings = video_settings(video) if out is not None else None
    task_kwargs = resolve_task_kwargs(task, task_kwargs)
    env = load(
        task,
        fidelity=features,
        params=plant,
        seed=seed,
        environment_kwargs={"time_limit": math.inf},
        task_kwargs=task_kwargs,
    )
    config: dict[str, Any] = {
        "kind": "run",
        "controller": name,
        "gains": all_gains,
        "gain_overrides": gain_overrides,
        "task": task,
        "task_kwargs": task_kwargs,
        "duration": duration,
        "fidelity": features.name,
        "seed": seed,
        "params": dataclasses.asdict(plant),
        "param_overrides": param_overrides(plant),
        "controller_params": None if controller_params is None else param_overrides(design),
        "video": settings.to_dict() if settings else None,
        "timeseries": timeseries,
    }
    if isinstance(controller, str):
        config["command"] = command_line(config)
    else:  # a Python object: no command line can rebuild it
        origin = f"{type(controller).__module__}.{type(controller).__qualname__}"
        config["command"] = None
        config["python_policy"] = origin
        config["rerun"] = (
            f"the run used the Python policy {origin}; repeat it with"
            " knee_testbed.rerun(folder, controller=<the same policy>)"
        )
    config.update(provenance("run"))
    if out is None:
        return _simulate(env, policy, name, duration, config, None, None, progress, on_progress)
    with staged_folder(out) as staging:
        result = _simulate(
            env, policy, name, duration, config, staging, settings, progress, on_progress
        )
        _write_folder(result, staging, timeseries)
    result.path = check_out(out)
    return result


def _simulate(
    env: Any,
    policy: Any,
    name: str,
    duration: float,
    config: dict[str, Any],
    folder: Path | None,
    settings: VideoSettings | None,
    progress: bool,
    on_progress: Callable[[float], None] | None,
) -> Result:
    from dm_control.rl.control import PhysicsError
    from tqdm import tqdm

    from knee_testbed.video.frames import FrameInfo
    from knee_testbed.video.recorder import VideoRecorder
    from knee_testbed.video.settings import frame_steps

    physics, task = env.physics, env.task
    h = env.control_timestep()
    n = int(round(duration / h))
    table = Recorder(n, folder)
    play_velocity = np.zeros(n)
    gap = tuple(float(x) for x in physics.nominal_gap_ends("mount_play"))
    has_clamp = physics.has_clamp()
    limit = float(physics.model.actuator_ctrlrange[physics.motor_actuator(), 1])

    time_step = env.reset()
    if hasattr(policy, "reset"):
        policy.reset()
    recorder = None
    if folder is not None and settings is not None:
        recorder = VideoRecorder(
            physics, folder / "video.mp4", settings, name, frame_steps(duration, h, settings.fps)
        )
    divergence: _DivergenceError | None = None
    rows = n
    wall = 0.0
    bar = tqdm(total=round(duration, 3), unit="sim s", desc=name, disable=not progress, leave=False)
    report_every = max(1, int(round(1.0 / h)))
    read, clock, add = physics.readings, time.perf_counter, table.add
    readings = read()
    try:
        for k in range(n):
            start = clock()
            t = k * h
            action = policy(time_step)
            if not isinstance(action, np.ndarray) or action.shape != (1,):
                action = np.asarray(action, dtype=float).reshape(-1)
            u_raw = float(action[0])
            wall += clock() - start
            if not math.isfinite(u_raw):
                divergence = _DivergenceError(t, "non-finite controller output")
                rows = k
                break
            u = min(max(u_raw, -limit), limit)
            seen = time_step.observation
            reference = float(seen["reference"][0])
            (knee, motor, play, knee_rate, motor_rate, play_rate, contact, low, high, tip,
             preload) = readings  # fmt: skip
            add(
                (
                    t,
                    reference,
                    knee,
                    motor,
                    play,
                    u,
                    knee_rate,
                    motor_rate,
                    contact,
                    float(seen["motor_angle"][0]),
                    float(seen["knee_angle"][0]),
                    float(seen["motor_velocity"][0]),
                    float(seen["knee_velocity"][0]),
                    low,
                    high,
                    tip,
                    preload,
                )
            )
            play_velocity[k] = play_rate
            if recorder is not None and recorder.due(k):
                info = FrameInfo(
                    t, reference, knee, u, play, gap, contact, preload if has_clamp else None
                )
                recorder.record(physics, info, k)
            start = clock()
            try:
                time_step = env.step(action)
            except PhysicsError as error:
                divergence = _DivergenceError(t + h, f"MuJoCo: {error}")
            else:
                readings = read()
                try:
                    _check_state(readings, t + h)
                except _DivergenceError as caught:
                    divergence = caught
            wall += clock() - start
            if divergence is not None:
                rows = k + 1
                break
            if (k + 1) % report_every == 0:
                bar.update(round(report_every * h, 3))
                if on_progress is not None:
                    on_progress((k + 1) * h)
        if divergence is None:
            bar.update(max(0.0, round(n * h - bar.n, 3)))
    finally:
        bar.close()
        if recorder is not None:
            recorder.close()
    series = table.columns()
    table.discard_file()
    step = task.arguments.step_target()
    if divergence is None:
        metrics = metrics_module.compute_metrics(
            series,
            sim_time=n * h,
            wall_time=wall,
            step=step,
            command_limit=limit,
            play_velocity=play_velocity[:rows] if "mount_play" in physics.play_joints() else None,
        )
        metrics.update(diverged=False, diverged_at=None)
    else:
        metrics = dict.fromkeys(metrics_module.TRACKING_KEYS)
        metrics.update(
            sim_time=divergence.time,
            wall_time=wall,
            realtime_factor=divergence.time / wall if wall > 0 else None,
        )
        if step is not None:
            metrics.update(dict.fromkeys(metrics_module.STEP_KEYS))
        metrics.update(diverged=True, diverged_at=divergence.time, divergence=divergence.reason)
    if recorder is not None:
        metrics["video_frames"] = recorder.frames
        metrics["render_time"] = recorder.render_time
    return Result(metrics=metrics, timeseries=series, config=config, gap_ends=gap)


def _write_folder(result: Result, folder: Path, timeseries: str) -> None:
    from knee_testbed.reports.run_plots import plot_run

    write_json(folder / CONFIG_FILE, result.config)
    write_json(folder / "metrics.json", result.metrics)
    timeseries_module.write(folder, result.timeseries, timeseries)
    plot_run(result, folder / "plot.png")


def load_result(folder: str | Path) -> Result:
    """A run folder read back (config, metrics, timeseries: CSV or NPZ)."""
    folder = Path(folder)
    try:
        config = json.loads((folder / CONFIG_FILE).read_text())
        metrics = json.loads((folder / "metrics.json").read_text())
    except (OSError, ValueError) as error:
        raise InvalidRunFolderError(f"{folder}: not a run folder ({error})") from None
    series = timeseries_module.read(timeseries_module.find(folder))
    return Result(
        metrics=metrics, timeseries=series, config=config, path=folder, gap_ends=_gap_ends(config)
    )


def _gap_ends(config: Mapping[str, Any]) -> tuple[float, float]:
    """The mount play hinge's gap ends of a run, from the model its config builds."""
    from knee_testbed.physics import KneePhysics

    try:
        physics = KneePhysics.from_params(
            KneeParams(**config["params"]), fidelity_features(config["fidelity"])
        )
    except (KeyError, TypeError, ValueError):  # a config of another version: no gap lines
        return (math.nan, math.nan)
    low, high = physics.gap_ends("mount_play")
    return (float(low), float(high))


def rerun(
    config: str | Path | Mapping[str, Any],
    *,
    controller: Any = None,
    out: str | Path | None = None,
    video: bool | VideoSettings | None = None,
    progress: bool = False,
) -> Result:
    """Repeats a run from its config.json (or folder): same parameters, gains, seed.

    A run of a Python policy (not a registry name) needs that policy again as ``controller``.
    """
    if not isinstance(config, Mapping):
        path = Path(config)
        try:
            config = json.loads((path / CONFIG_FILE if path.is_dir() else path).read_text())
        except (OSError, ValueError) as error:
            raise InvalidRunFolderError(
                f"{path}: no readable {CONFIG_FILE} ({error})", argument="config"
            ) from None
    if config.get("kind", "run") != "run":
        raise InvalidRunFolderError(
            f"the folder holds a {config.get('kind')!r}, not a run", argument="config"
        )
    if controller is None:
        if config.get("python_policy"):
            raise InvalidInputError(config["rerun"], argument="controller")
        controller = config["controller"]
    gains = config["gains"] if isinstance(controller, str) else None
    if video is None:
        video = VideoSettings(**config["video"]) if config.get("video") else False
    return run_experiment(
        controller,
        task=config["task"],
        duration=config["duration"],
        fidelity=config["fidelity"],
        params=KneeParams(**config["params"]),
        seed=config["seed"],
        gains=gains,
        controller_params=config.get("controller_params"),
        task_kwargs=config.get("task_kwargs") or {},
        out=out,
        video=video,
        timeseries=config.get("timeseries", "csv"),
        progress=progress,
    )


def format_path(path: Path) -> str:
    """``path`` relative to the current folder when inside it, else absolute."""
    try:
        return str(path.relative_to(Path.cwd()))
    except ValueError:
        return str(path)


__all__ = [
    "Result",
    "format_path",
    "load_result",
    "rerun",
    "run_experiment",
]
