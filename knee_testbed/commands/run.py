"""``knee-testbed run``: one experiment, written as a run folder; prints its metrics and path."""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from typing import Any

from knee_testbed.params import FIDELITIES
from knee_testbed.tasks import TASKS


def parse_assignments(items: Sequence[str] | None, option: str) -> dict[str, float]:
    """``["name=value", ...]`` -> {name: float(value)}; ValueError naming the option if malformed."""
    values: dict[str, float] = {}
    for item in items or ():
        name, sep, text = item.partition("=")
        name, text = name.strip(), text.strip()
        if not sep or not name or not text:
            raise ValueError(f"{option}: expected name=value, got {item!r}")
        try:
            value = float(text)
        except ValueError:
            raise ValueError(f"{option} {name}: expected a number, got {text!r}") from None
        if not math.isfinite(value):
            raise ValueError(f"{option} {name}: must be finite, got {text!r}")
        values[name] = value
    return values


def video_settings(args: argparse.Namespace) -> Any:
    """VideoSettings from --fps / --video-size / --msaa / --shadows, or False for --no-video."""
    from knee_testbed.video.settings import VideoSettings, parse_size

    if args.no_video:
        return False
    width, height = parse_size(args.video_size) if args.video_size else (640, 480)
    return VideoSettings(
        fps=args.fps, width=width, height=height, multisample=args.msaa, shadows=args.shadows
    )


def add_common_arguments(parser: argparse.ArgumentParser) -> None:
    """Options shared by ``run`` and ``compare``."""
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
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument(
        "--set",
        action="append",
        metavar="PARAM=VALUE",
        help="change a model parameter (repeatable; names and units: `knee-testbed list`)",
    )
    parser.add_argument(
        "--gain",
        action="append",
        metavar="NAME=VALUE",
        help="change a controller gain (repeatable)",
    )
    parser.add_argument(
        "--out", default=None, metavar="DIR", help="output folder (default renders/<name>-<time>)"
    )
    parser.add_argument("--no-video", action="store_true", help="skip video.mp4 (much faster)")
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


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--controller", default="pid", help="registry name (default pid; see `list`)"
    )
    parser.add_argument(
        "--controller-set",
        action="append",
        metavar="PARAM=VALUE",
        help="a nominal parameter the controller is designed for, when it differs from the"
        " plant's --set (repeatable)",
    )
    add_common_arguments(parser)


def run(args: argparse.Namespace) -> int:
    import controllers
    from knee_testbed.experiment import default_out, format_path, run_experiment

    if args.controller not in controllers.REGISTRY:
        raise ValueError(
            f"--controller: unknown controller {args.controller!r}; choose one of {', '.join(controllers.REGISTRY)}"
        )
    params = parse_assignments(args.set, "--set")
    gains = parse_assignments(args.gain, "--gain")
    design = None
    if args.controller_set:  # the controller's nominal parameters: the plant's, except these
        design = {**params, **parse_assignments(args.controller_set, "--controller-set")}
    video = video_settings(args)
    out = (
        args.out
        if args.out is not None
        else default_out(args.controller, args.task, f"seed{args.seed}")
    )
    result = run_experiment(
        args.controller,
        task=args.task,
        duration=args.duration,
        fidelity=args.fidelity,
        params=params,
        seed=args.seed,
        gains=gains,
        controller_params=design,
        out=out,
        video=video,
        progress=not args.quiet,
    )
    if not args.quiet:
        status = (
            f"diverged at t = {result.metrics['diverged_at']:.4g} s" if result.diverged else "ok"
        )
        print(
            f"{result.controller} on {args.task} ({args.fidelity}), {result.metrics['sim_time']:g} s: {status}"
        )
        print(result.summary())
    print(f"wrote {format_path(result.path)}")
    return 0
