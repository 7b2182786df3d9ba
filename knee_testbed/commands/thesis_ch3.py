"""``knee-testbed thesis ch3``: thesis chapter 3's describing-function position controller
(``knee_testbed.thesis.chapter3``)."""

from __future__ import annotations

import argparse
import os
import sys

from knee_testbed.commands.arguments import positive_number
from knee_testbed.thesis.ch3.cases import DEFAULT_OUT


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--out", default=str(DEFAULT_OUT), help=f"output folder (default {DEFAULT_OUT})"
    )
    parser.add_argument(
        "--no-study", action="store_true", help="skip the (k_p, tau, rate, voltage) study"
    )
    parser.add_argument(
        "--duration",
        type=positive_number(float, "--duration"),
        default=10.0,
        help="seconds per case (10)",
    )
    parser.add_argument(
        "--rate",
        type=positive_number(float, "--rate"),
        default=50_000.0,
        help="control rate of the cases, Hz (50000)",
    )
    parser.add_argument(
        "--step", type=positive_number(float, "--step"), default=1.0, help="step size, rad (1)"
    )
    parser.add_argument(
        "--study-duration",
        type=positive_number(float, "--study-duration"),
        default=2.0,
        help="seconds per study run (2)",
    )
    parser.add_argument(
        "--jobs",
        type=positive_number(int, "--jobs"),
        default=min(2, os.cpu_count() or 1),
        help="study processes",
    )


def run(args: argparse.Namespace) -> int:
    # Imported here: the parser is built without matplotlib (it writes to $HOME on import).
    from knee_testbed.thesis import chapter3

    result = chapter3(
        args.out,
        duration=args.duration,
        control_rate=args.rate,
        step=args.step,
        with_study=not args.no_study,
        study_duration=args.study_duration,
        jobs=args.jobs,
    )
    for f in result.findings:
        print(f"thesis ch3: {f['verdict']}: {f['claim']}", file=sys.stderr)
    print(f"thesis ch3: wrote {result.folder}")
    return 0
