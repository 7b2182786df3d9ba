"""``knee-testbed model``: the MJCF of the plant, written (``--xml OUT.xml``) or checked
(``--check FILE.xml``).

``--xml`` writes the model exactly as the testbed builds it for a fidelity and parameter
set: the model holds what its MJCF says (6 significant digits), so the file compiles to
the same ``MjModel`` and plain MuJoCo steps the same knee, gap ends, friction and drift
included (the ``knee_testbed.drive_train`` engine plugin it declares; a C or C++ program
loads the plugin's library, whose path the file's header gives, with
``mj_loadPluginLibrary``). An existing OUT.xml is replaced only if the testbed wrote it
and it is unchanged (its first line carries the SHA-256 of the rest); anything else is
refused.

``--check`` loads an MJCF file with the plugin (one written here, or edited by hand) and
prints its plant: each play hinge's gap and gap ends, and the plugin's config. A config
out of range is a one-line refusal naming it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from knee_testbed.commands.arguments import parse_assignments
from knee_testbed.params import FIDELITIES


def add_arguments(parser: argparse.ArgumentParser) -> None:
    target = parser.add_mutually_exclusive_group(required=True)
    target.add_argument("--xml", metavar="OUT.xml", help="the file to write")
    target.add_argument("--check", metavar="FILE.xml", help="an MJCF file to load and describe")
    parser.add_argument(
        "--fidelity", default="full", help=f"one of {', '.join(FIDELITIES)} (default full)"
    )
    parser.add_argument("--set", action="append", metavar="PARAM=VALUE", help="model parameter")


def write(args: argparse.Namespace) -> int:
    from knee_testbed.model_file import write_model_xml
    from knee_testbed.params import fidelity_features

    fidelity = fidelity_features(args.fidelity)
    path = write_model_xml(args.xml, parse_assignments(args.set, "--set"), fidelity)
    print(f"wrote {path} ({fidelity})")
    return 0


def check(args: argparse.Namespace) -> int:
    from knee_testbed.model import describe_plant, load_mjcf

    plant = describe_plant(load_mjcf(Path(args.check).expanduser()))
    print(f"{args.check}: total gap {plant['total_gap_deg']:.4f} deg")
    for name, gap in plant["gaps_deg"].items():
        print(f"  {name:<14} {gap:8.4f} deg, {plant['gap_ends'][name]} ends")
    for key, value in plant["config"].items():
        print(f"  {key:<22} {value}")
    return 0


def run(args: argparse.Namespace) -> int:
    return write(args) if args.xml is not None else check(args)
