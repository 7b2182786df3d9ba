"""``knee-testbed identify DIR``: the total dead-zone width from a run folder's encoder
log (``identified.json`` and ``identified.png`` written into it), from the command and
the motor encoder alone (``--motor-only``), or from a designed sweep across the gap run
now (``--excite``: DIR is the new folder). Where the log holds the simulator's gap in
force (``gap_low``, ``gap_high``), the true width is printed beside the estimate.
"""

from __future__ import annotations

import argparse
import math

from knee_testbed.commands.arguments import seed_number
from knee_testbed.params import FIDELITIES


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "folder", metavar="DIR", help="a run folder (with --excite: the new folder)"
    )
    parser.add_argument(
        "--motor-only",
        action="store_true",
        help="use the command and the motor encoder only (no output sensor)",
    )
    parser.add_argument(
        "--excite", action="store_true", help="run the identification sweep and write DIR"
    )
    parser.add_argument(
        "--fidelity",
        default="full",
        help=f"--excite: one of {', '.join(FIDELITIES)} (default full)",
    )
    parser.add_argument("--seed", type=seed_number, default=0, help="--excite: random seed")


def true_width_deg(log: dict) -> float | None:
    """The simulator's mean dead-zone width over the log (deg), when it was recorded."""
    if "gap_low" not in log or "gap_high" not in log:
        return None
    return math.degrees(float((log["gap_high"] - log["gap_low"]).mean()))


def run(args: argparse.Namespace) -> int:
    from knee_testbed.experiment import format_path
    from knee_testbed.identify import excite, identify_folder, save_excitation, write_identified
    from knee_testbed.params import validate_fidelity

    if args.excite:
        fidelity = validate_fidelity(args.fidelity)
        result = excite(fidelity, seed=args.seed, motor_only=args.motor_only)
        folder = save_excitation(result, args.folder)
        estimate, log = result.estimate, result.log
        print(f"sweep of {result.duration:.2f} s simulated on {fidelity} -> {format_path(folder)}")
    else:
        estimate, log = identify_folder(args.folder, motor_only=args.motor_only)
        write_identified(estimate, log, args.folder)
    print(estimate.summary())
    truth = true_width_deg(log)
    if truth is not None:
        print(
            f"true width in the log {truth:.3f} deg (error {estimate.total_gap_deg - truth:+.3f} deg)"
        )
    return 0
