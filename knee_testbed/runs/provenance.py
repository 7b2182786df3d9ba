"""The command lines that repeat a run or a comparison (a sweep's is
``knee_testbed.studies.sweeps.command``, built with the same words).

Each is built from the call's resolved Python values (a run's config, a comparison's
controllers and gains), never from ``sys.argv``: a call from
Python or an in-process ``cli.main(argv)`` records the same command as the console does.
Parameters and gains are written with ``repr``, so the command reproduces the floats bit
for bit.
"""

from __future__ import annotations

import dataclasses
import shlex
from collections.abc import Mapping, Sequence
from typing import Any

from knee_testbed.plant.params import KneeParams
from knee_testbed.video.settings import VideoSettings


def assignments(option: str, values: Mapping[str, Any]) -> list[str]:
    """``option key=repr(value)`` for each entry: the words of ``--set`` and ``--gain``.

    Parameters
    ----------
    option : str
        The option, e.g. ``"--set"``.
    values : mapping of str to object
        Name -> value; ``repr`` writes a float back bit for bit.

    Returns
    -------
    list of str
        Two words per entry, in the mapping's order.
    """
    words: list[str] = []
    for key, value in values.items():
        words += [option, f"{key}={value!r}"]
    return words


def _param_words(params: Mapping[str, Any], option: str = "--set") -> list[str]:
    """``--set name=value`` for each parameter that differs from the defaults."""
    defaults = dataclasses.asdict(KneeParams())
    return assignments(option, {k: v for k, v in params.items() if defaults.get(k) != v})


def _video_words(video: Mapping[str, Any] | None) -> list[str]:
    if video is None:
        return ["--no-video"]
    default = VideoSettings()
    words: list[str] = []
    if video["fps"] != default.fps:
        words += ["--fps", repr(video["fps"])]
    if (video["width"], video["height"]) != (default.width, default.height):
        words += ["--video-size", f"{video['width']}x{video['height']}"]
    return words


def _timeseries_words(timeseries: str) -> list[str]:
    return [] if timeseries == "csv" else ["--timeseries", timeseries]


def run_command(config: Mapping[str, Any]) -> str:
    """The ``knee-testbed run`` command that repeats a run's config.

    Parameters
    ----------
    config : mapping
        A run's config.json as ``run_experiment`` builds it (its controller a registry
        name or a ``package.module:name`` reference).

    Returns
    -------
    str
        The command, shell-quoted.
    """
    words = ["knee-testbed", "run", "--controller", config["controller"], "--task", config["task"]]
    words += ["--duration", repr(config["duration"]), "--fidelity", config["fidelity"]]
    words += ["--seed", str(config["seed"]), *_param_words(config["params"])]
    words += assignments("--gain", config.get("gain_overrides", {}))
    words += assignments("--task-arg", config.get("task_kwargs") or {})
    if config.get("controller_params") is not None:
        design = {**dataclasses.asdict(KneeParams()), **config["controller_params"]}
        differs = {k: v for k, v in design.items() if config["params"].get(k) != v}
        words += assignments("--controller-set", differs)
    words += _video_words(config.get("video"))
    words += _timeseries_words(config.get("timeseries", "csv"))
    return shlex.join(words)


def compare_command(
    *,
    controllers: Sequence[str],
    task: str,
    duration: float,
    fidelity: str,
    seed: int,
    seeds: int,
    params: KneeParams,
    gains: Mapping[str, Mapping[str, float]],
    task_kwargs: Mapping[str, Any],
    video: VideoSettings | None,
    timeseries: str,
    run_plots: bool = False,
) -> str:
    """The ``knee-testbed compare`` command that repeats a comparison.

    Parameters
    ----------
    controllers : sequence of str
        The compared controllers' names (registry names or references).
    task, duration, fidelity, seed, seeds, task_kwargs, timeseries
        As the comparison resolved them; ``seeds`` is the number of seeds.
    params : KneeParams
        The plant's parameters.
    gains : mapping
        Controller -> its gain overrides.
    video : VideoSettings or None
        The runs' video settings as given (None: no video).
    run_plots : bool, default False
        Whether each run folder got its plot.png (``--run-plots``).

    Returns
    -------
    str
        The command, shell-quoted; every gain is written for its controller (``pid.kp``).
    """
    words = ["knee-testbed", "compare", "--controllers", ",".join(controllers)]
    words += ["--task", task, "--duration", repr(duration), "--fidelity", fidelity]
    words += ["--seed", str(seed), *_param_words(dataclasses.asdict(params))]
    for name, overrides in gains.items():
        words += assignments("--gain", {f"{name}.{k}": v for k, v in overrides.items()})
    words += assignments("--task-arg", task_kwargs)
    words += _timeseries_words(timeseries)
    if seeds != 1:
        words += ["--seeds", str(seeds)]
    if run_plots:
        words.append("--run-plots")
    words += _video_words(video.to_dict() if video else None)
    return shlex.join(words)
