"""A run's inputs resolved and validated before anything runs: parameters, duration,
controller, seed, video settings, the default output folder, and the command line
that repeats a run's config."""

from __future__ import annotations

import dataclasses
import datetime
import math
import shlex
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from knee_testbed.errors import InvalidInputError
from knee_testbed.params import KneeParams
from knee_testbed.task_registry import task_info
from knee_testbed.video.settings import VideoSettings


def command_line(config: Mapping[str, Any]) -> str:
    """The ``knee-testbed run`` command that repeats a run's config."""
    words = [
        "knee-testbed",
        "run",
        "--controller",
        config["controller"],
        "--task",
        config["task"],
        "--duration",
        repr(config["duration"]),
        "--fidelity",
        config["fidelity"],
        "--seed",
        str(config["seed"]),
    ]
    defaults = dataclasses.asdict(KneeParams())
    for key, value in config["params"].items():
        if defaults.get(key) != value:
            words += ["--set", f"{key}={value!r}"]
    for key, value in config.get("gain_overrides", {}).items():
        words += ["--gain", f"{key}={value!r}"]
    for key, value in (config.get("task_kwargs") or {}).items():
        words += ["--task-arg", f"{key}={value!r}"]
    if config.get("controller_params") is not None:
        design = {**defaults, **config["controller_params"]}
        for key, value in design.items():
            if config["params"].get(key) != value:
                words += ["--controller-set", f"{key}={value!r}"]
    video = config.get("video")
    if video is None:
        words.append("--no-video")
    else:
        default = VideoSettings()
        if video["fps"] != default.fps:
            words += ["--fps", repr(video["fps"])]
        if (video["width"], video["height"]) != (default.width, default.height):
            words += ["--video-size", f"{video['width']}x{video['height']}"]
    if config.get("timeseries", "csv") != "csv":
        words += ["--timeseries", config["timeseries"]]
    return shlex.join(words)


def resolve_params(params: KneeParams | Mapping[str, Any] | None) -> KneeParams:
    """KneeParams from None (the defaults), a KneeParams, or a mapping of overrides."""
    if params is None:
        return KneeParams()
    if isinstance(params, KneeParams):
        return params
    if isinstance(params, Mapping):
        return KneeParams().replace(**dict(params))
    raise InvalidInputError(
        f"expected KneeParams or a mapping, got {type(params).__name__}", argument="params"
    )


def resolve_duration(task: str, duration: float | None, control_period: float = 0.0) -> float:
    """The run's duration, s: the task's default, or ``duration`` checked.

    Parameters
    ----------
    task : str
        The task (its default duration when ``duration`` is None).
    duration : float, optional
        Simulated seconds: positive, at least one ``control_period``, at most 100000 s.
    control_period : float
        The controller's period, s.

    Returns
    -------
    float
        The duration, s.

    Raises
    ------
    InvalidInputError
        If the task is unknown (``argument="task"``) or the duration is not a number in
        range (``argument="duration"``).
    """
    if duration is None:
        return float(task_info(task).default_duration)
    if isinstance(duration, bool) or not isinstance(duration, (int, float, np.floating)):
        raise InvalidInputError(f"expected seconds, got {duration!r}", argument="duration")
    duration = float(duration)
    if not math.isfinite(duration) or duration <= 0:
        raise InvalidInputError(
            f"must be a positive number of seconds, got {duration:g}", argument="duration"
        )
    if duration > 1.0e5:
        raise InvalidInputError(f"at most 100000 s, got {duration:g}", argument="duration")
    if duration < control_period:
        raise InvalidInputError(
            f"{duration:g} s is shorter than one control period ({control_period:g} s)",
            argument="duration",
        )
    return duration


def resolve_task_kwargs(task: str, task_kwargs: Mapping[str, Any] | None) -> dict[str, float]:
    """The task's keyword arguments, checked against its declared ones without building it.

    Parameters
    ----------
    task : str
        The task.
    task_kwargs : mapping of str to float, optional
        Some of its arguments.

    Returns
    -------
    dict of str to float
        The given arguments, each a float in its range.

    Raises
    ------
    InvalidInputError
        If the task is unknown (``argument="task"``), or a key is unknown or its value
        not a number in range (``argument="task_kwargs"``, naming the key).
    """
    return task_info(task).check_arguments(task_kwargs)


def make_controller(
    controller: Any, params: KneeParams, gains: Mapping[str, Any] | None
) -> tuple[Any, str, dict[str, float], dict[str, float]]:
    """(policy, name, all gains, overridden gains) from a registry name or a policy object."""
    import controllers

    gains = dict(gains or {})
    if isinstance(controller, str):
        policy = controllers.make(controller, params, **gains)
        return policy, controller, dict(policy.gains), gains
    if not callable(controller):
        raise InvalidInputError(
            f"expected a registry name or a policy, got {controller!r}", argument="controller"
        )
    if gains:
        raise InvalidInputError(
            "give gains to the controller object itself, not to run_experiment", argument="gains"
        )
    name = getattr(controller, "name", "") or type(controller).__name__
    return controller, str(name), dict(getattr(controller, "gains", {}) or {}), {}


MAX_SEED = 2**32 - 1
"""The largest seed numpy's RandomState (dm_control's task random state) accepts."""


def validate_seed(seed: Any, name: str = "seed") -> int:
    """``seed`` as an int, checked.

    Parameters
    ----------
    seed : int
        An integer in [0, ``MAX_SEED``].
    name : str
        The argument's name in the error.

    Returns
    -------
    int
        The seed.

    Raises
    ------
    InvalidInputError
        If it is not an integer in range (``argument=name``).
    """
    if (
        isinstance(seed, bool)
        or not isinstance(seed, (int, np.integer))
        or not 0 <= seed <= MAX_SEED
    ):
        raise InvalidInputError(
            f"expected an integer in [0, {MAX_SEED}], got {seed!r}", argument=name
        )
    return int(seed)


def default_out(*parts: str) -> Path:
    """``renders/<parts joined by ->-<date>-<time to the millisecond>`` under the current
    folder, with a counter appended while that name (or a folder being written under it)
    exists: two runs started together never share a default folder."""
    now = datetime.datetime.now()
    stem = "-".join([*parts, now.strftime("%Y%m%d-%H%M%S-") + f"{now.microsecond // 1000:03d}"])
    renders = Path("renders")
    taken = {p.name for p in renders.iterdir()} if renders.is_dir() else set()
    name, counter = stem, 1
    while name in taken or any(t.startswith(f".{name}.") for t in taken):
        counter += 1
        name = f"{stem}-{counter}"
    return renders / name


def param_overrides(params: KneeParams) -> dict[str, float]:
    defaults = dataclasses.asdict(KneeParams())
    return {
        key: value for key, value in dataclasses.asdict(params).items() if defaults[key] != value
    }


def video_settings(video: bool | VideoSettings | None) -> VideoSettings | None:
    if video is None or video is False:
        return None
    if video is True:
        return VideoSettings()
    if isinstance(video, VideoSettings):
        return video
    raise InvalidInputError(
        f"expected True, False or VideoSettings, got {video!r}", argument="video"
    )
