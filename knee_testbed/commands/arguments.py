"""Argument helpers every sub-command shares: number types, ``name=value`` lists, the
run options of ``run`` and ``compare``, the video options, and the flag an error of the
library's names by its Python argument."""

from __future__ import annotations

import argparse
import math
from collections.abc import Mapping, Sequence
from typing import Any

from knee_testbed.commands.flags import UsageError
from knee_testbed.plant.params import FIDELITIES
from knee_testbed.runs.law_guard import LAW_TIMEOUT_S
from knee_testbed.runs.timeseries import FORMATS
from knee_testbed.tasks import TASKS

# What a command runs is imported inside its functions (start-up time): the CLI imports
# every command's module to build its parser, and `knee-testbed --help` takes 0.44 CPU s
# with them there against 1.07 s with them at the top.


def add_options(parser: Any, options: Mapping[str, Mapping[str, Any]]) -> None:
    """Adds each ``option: add_argument keywords`` of ``options`` to ``parser`` (or an
    argument group): a command's options as one table.

    Parameters
    ----------
    parser : argparse.ArgumentParser or argument group
        Where the options go.
    options : mapping
        Option -> the keyword arguments of ``add_argument``.
    """
    for option, keywords in options.items():
        parser.add_argument(option, **keywords)


def positive_option(kind: type, option: str, default: Any, help: str) -> dict[str, Any]:
    """The ``add_argument`` keywords of an option that takes a positive ``kind``.

    Parameters
    ----------
    kind : type
        ``int`` or ``float``: the option's value type.
    option : str
        The flag (``"--duration"``), named by the refusal of a bad value.
    default : object
        The option's default (not checked).
    help : str
        The option's help text.

    Returns
    -------
    dict of str to object
        ``type`` (a :func:`positive_number` parser), ``default`` and ``help``.
    """
    return {"type": positive_number(kind, option), "default": default, "help": help}


def assignment_options(set_help: str, gain_help: str, gain_metavar: str, task_help: str):
    """``--set``, ``--gain`` and ``--task-arg`` (each repeatable ``NAME=VALUE``) as an
    ``add_options`` table.

    Parameters
    ----------
    set_help : str
        The help of ``--set`` (a model parameter).
    gain_help : str
        The help of ``--gain`` (a controller gain).
    gain_metavar : str
        How ``--gain``'s value is shown (``"NAME=VALUE"``, ``"[CTRL.]GAIN=VALUE"``).
    task_help : str
        The help of ``--task-arg`` (a task argument).

    Returns
    -------
    dict of str to dict
        Option -> its ``add_argument`` keywords (``action="append"``, so each value is a
        list of ``NAME=VALUE`` strings, or None when not given).
    """
    return {
        "--set": {"action": "append", "metavar": "PARAM=VALUE", "help": set_help},
        "--gain": {"action": "append", "metavar": gain_metavar, "help": gain_help},
        "--task-arg": {"action": "append", "metavar": "NAME=VALUE", "help": task_help},
    }


def positive_number(kind: type, name: str, at_least: float = 0.0):
    """An argparse ``type``: a finite positive ``kind`` (int or float), at least ``at_least``.

    Parameters
    ----------
    kind : type
        ``int`` or ``float``: what the text is converted to.
    name : str
        The flag, named by the refusal.
    at_least : float, default 0.0
        The smallest value accepted; at 0 any positive value is.

    Returns
    -------
    callable
        ``parse(text) -> kind``, which raises ``argparse.ArgumentTypeError`` (argparse's
        one-line usage error) for text that is not a number, not finite, not positive or
        below ``at_least``.
    """

    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: expected a number, got {text!r}") from None
        if not (math.isfinite(value) and value > 0 and value >= at_least):
            bound = f"at least {at_least:g}" if at_least > 0 else "a positive number"
            raise argparse.ArgumentTypeError(f"{name}: must be {bound}, got {text!r}")
        return value

    return parse


def seed_number(text: str) -> int:
    """An argparse ``type`` for ``--seed``: an integer numpy's RandomState accepts.

    Parameters
    ----------
    text : str
        The option's value as typed.

    Returns
    -------
    int
        The seed, in [0, ``knee_testbed.runs.inputs.MAX_SEED``].

    Raises
    ------
    argparse.ArgumentTypeError
        If ``text`` is not an integer, or one out of range (argparse shows the reason).
    """
    from knee_testbed.runs.inputs import validate_seed

    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    try:
        return validate_seed(value, "--seed")
    except ValueError as error:
        reason = getattr(error, "reason", None) or str(error).removeprefix("--seed: ")
        raise argparse.ArgumentTypeError(reason) from None


def split_assignment(item: str, option: str, shape: str) -> tuple[str, str]:
    """``"name=value"`` -> (name, value text), stripped.

    Parameters
    ----------
    item : str
        One value of a repeatable option.
    option : str
        The flag, named by the refusal.
    shape : str
        The expected form, shown in the refusal (``"name=value"``).

    Returns
    -------
    tuple of str
        (name, value text), each stripped of surrounding blanks.

    Raises
    ------
    UsageError
        If ``item`` has no ``=``, or an empty name or value.
    """
    name, sep, text = item.partition("=")
    name, text = name.strip(), text.strip()
    if not sep or not name or not text:
        raise UsageError(f"{option}: expected {shape}, got {item!r}")
    return name, text


def text_assignments(items: Sequence[str] | None, option: str) -> dict[str, str]:
    """``["NAME=VALUE", ...]`` -> {name: value text}, each name once (the sweep's options).

    Parameters
    ----------
    items : sequence of str or None
        The option's values (None when it was not given).
    option : str
        The flag, named by the refusal.

    Returns
    -------
    dict of str to str
        Name -> value text, in the order given; empty for None.

    Raises
    ------
    UsageError
        If an item is malformed (:func:`split_assignment`) or a name is given twice.
    """
    values: dict[str, str] = {}
    for item in items or ():
        name, text = split_assignment(item, option, "NAME=VALUE")
        if name in values:
            raise UsageError(f"{option} {name}: given twice")
        values[name] = text
    return values


def parse_assignments(items: Sequence[str] | None, option: str) -> dict[str, float]:
    """``["name=value", ...]`` -> {name: float(value)}.

    Parameters
    ----------
    items : sequence of str or None
        The option's values (None when it was not given).
    option : str
        The flag, named by the refusal.

    Returns
    -------
    dict of str to float
        Name -> value; empty for None. A name given twice keeps its last value.

    Raises
    ------
    UsageError
        If an item is malformed (:func:`split_assignment`), or its value is not a finite
        number.
    """
    values: dict[str, float] = {}
    for item in items or ():
        name, text = split_assignment(item, option, "name=value")
        try:
            value = float(text)
        except ValueError:
            raise UsageError(f"{option} {name}: expected a number, got {text!r}") from None
        if not math.isfinite(value):
            raise UsageError(f"{option} {name}: must be finite, got {text!r}")
        values[name] = value
    return values


def video_settings(args: argparse.Namespace) -> Any:
    """VideoSettings from --fps / --video-size / --msaa / --shadows, or False for --no-video.

    The options are checked with or without --no-video: a bad value is never ignored.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments holding ``fps``, ``video_size`` (``"WxH"`` or None: 640x480),
        ``msaa``, ``shadows`` and ``no_video`` (:func:`add_common_arguments`).

    Returns
    -------
    VideoSettings or bool
        The settings, or False with ``--no-video``.

    Raises
    ------
    InvalidInputError
        If a setting is out of range (argument ``fps``, ``width``, ``height``,
        ``multisample`` or ``size``; the command line shows its flag).
    """
    from knee_testbed.video.settings import VideoSettings, parse_size

    width, height = parse_size(args.video_size) if args.video_size else (640, 480)
    # A bad field names its argument (fps, width, multisample): the CLI shows its flag.
    settings = VideoSettings(
        fps=args.fps, width=width, height=height, multisample=args.msaa, shadows=args.shadows
    )
    return False if args.no_video else settings


def add_executor_arguments(parser: Any) -> None:
    """``--workers``, ``--scheduler`` and ``--dask-local``: where a study's runs execute.

    Parameters
    ----------
    parser : argparse.ArgumentParser or argument group
        Filled in place.
    """
    parser.add_argument(
        "--workers", type=int, default=None, help="local worker processes (default: the cores)"
    )
    parser.add_argument(
        "--scheduler", default=None, metavar="tcp://HOST:PORT", help="a Dask scheduler to use"
    )
    parser.add_argument(
        "--dask-local", type=int, default=None, metavar="N", help="start a local Dask cluster of N"
    )


def add_common_arguments(parser: argparse.ArgumentParser) -> None:
    """Options shared by ``run`` and ``compare``.

    ``--task``, ``--duration``, ``--fidelity``, ``--seed``, ``--set``, ``--gain``,
    ``--task-arg``, ``--out``, ``--no-video``, ``--timeseries``, the video options
    (``--fps``, ``--video-size``, ``--msaa``, ``--shadows``), ``--quiet`` and
    ``--law-timeout``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The sub-command's parser, filled in place.
    """
    parser.add_argument(
        "--task", default="track_sine", help=f"one of {', '.join(TASKS)} (default track_sine)"
    )
    parser.add_argument(
        "--duration",
        type=float,
        default=None,
        help="simulated seconds (default: the task's, see `list`)",
    )
    parser.add_argument(
        "--fidelity", default="full", help=f"one of {', '.join(FIDELITIES)} (default full)"
    )
    parser.add_argument("--seed", type=seed_number, default=0, help="random seed (default 0)")
    add_options(
        parser,
        assignment_options(
            set_help="change a model parameter (repeatable; names and units: `knee-testbed list`)",
            gain_help="change a controller gain (repeatable)",
            gain_metavar="NAME=VALUE",
            task_help="a task argument, e.g. amplitude_deg=10 for track_sine (repeatable;"
            " see `list`)",
        ),
    )
    parser.add_argument(
        "--out", default=None, metavar="DIR", help="output folder (default renders/<name>-<time>)"
    )
    parser.add_argument("--no-video", action="store_true", help="skip video.mp4 (much faster)")
    parser.add_argument(
        "--timeseries",
        choices=FORMATS,
        default="csv",
        help="timeseries.csv (text that reads back exactly, default), timeseries.npz (float64,"
        " about 45 %% of the CSV's size) or timeseries.parquet (exact, with units; needs the"
        " [analysis] extra)",
    )
    parser.add_argument("--fps", type=float, default=25.0, help="video frame rate (default 25)")
    parser.add_argument(
        "--video-size", default=None, metavar="WxH", help="video frame size (default 640x480)"
    )
    parser.add_argument(
        "--msaa",
        type=int,
        default=0,
        help="multisampling samples: 0, 2, 4, 8 (default 0; 4 is about 3x slower)",
    )
    parser.add_argument(
        "--shadows", action="store_true", help="render shadows (5-7x slower in software GL)"
    )
    parser.add_argument(
        "--quiet", action="store_true", help="no progress bars; print only the folder"
    )
    parser.add_argument(
        "--law-timeout",
        type=float,
        default=LAW_TIMEOUT_S,
        metavar="S",
        help=f"seconds a controller may take for one step before its run fails"
        f" (default {LAW_TIMEOUT_S:g}; inf: no limit)",
    )
