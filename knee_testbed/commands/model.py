"""``knee-testbed model --xml OUT.xml``: the MJCF of the model exactly as the testbed builds
it for a fidelity and parameter set, to the 6 significant digits MuJoCo's XML writer keeps
(``models/scene.xml`` holds only the nominal values
that the builder then edits: play ranges, inertias, damping, friction, solver options).

The gap ends of ``sandwiched`` and ``full`` are not in any MJCF element: the testbed
applies Modelica's ElastoBacklash law at each play hinge's range before every physics
step (``knee_testbed.contact``), and the mount's friction limit follows the mesh load.
The written file says so in its header, with the values; opened in MuJoCo's viewer alone
its play hinges are free. ``knee-testbed view`` shows the testbed's own physics.

An existing OUT.xml is replaced only if the testbed wrote it and it is unchanged (its
first line carries the SHA-256 of the rest); anything else is refused.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import tempfile
from pathlib import Path

from knee_testbed.commands.arguments import parse_assignments
from knee_testbed.params import FIDELITIES

MARKER = "<!-- written by knee-testbed model; sha256 of the rest: "


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--xml", required=True, metavar="OUT.xml", help="the file to write")
    parser.add_argument(
        "--fidelity", default="full", help=f"one of {', '.join(FIDELITIES)} (default full)"
    )
    parser.add_argument("--set", action="append", metavar="PARAM=VALUE", help="model parameter")


def header(params, fidelity: str) -> str:
    """The comment that says what the MJCF cannot: the contact law and friction in force."""
    from knee_testbed.params import fidelity_features

    features = fidelity_features(fidelity)
    lines = [f"knee-testbed model, fidelity {fidelity}; every parameter: models/README.md."]
    if features.elastic_gap_ends:
        lines.append(
            "Gap ends (not expressible in MJCF): before every physics step the testbed applies"
            " Modelica's ElastoBacklash law at each play hinge's range,"
            f" tau = K x + clip(D x', +-|K x|), K = {params.contact_stiffness:g} N m/rad,"
            f" D = {params.contact_damping:g} N m s/rad (knee_testbed.contact);"
            " these play hinges are therefore unlimited here."
        )
    else:
        lines.append("Gap ends: the play hinge's joint limits (rigid, inelastic).")
    if features.dry_friction:
        lines.append(
            f"Mount friction limit = {params.mount_friction:g} N m +"
            f" {params.mount_friction_coefficient:g} x |mesh torque|, updated every step."
        )
    body = "\n       ".join(lines)
    return f"<!-- {body} -->\n"


def replaceable(path: Path) -> bool:
    """Whether ``path`` is absent, or a file this command wrote that nobody changed."""
    if not path.exists() and not path.is_symlink():
        return True
    if path.is_symlink() or not path.is_file():
        return False
    text = path.read_text(errors="replace")
    first, _, rest = text.partition("\n")
    if not first.startswith(MARKER):
        return False
    digest = first[len(MARKER) :].removesuffix(" -->")
    return hashlib.sha256(rest.encode()).hexdigest() == digest


def run(args: argparse.Namespace) -> int:
    from knee_testbed.model import build_spec, compile_model
    from knee_testbed.params import validate_fidelity
    from knee_testbed.run_inputs import resolve_params

    params = resolve_params(parse_assignments(args.set, "--set"))
    fidelity = validate_fidelity(args.fidelity)
    path = Path(args.xml).expanduser()
    if str(args.xml).strip() == "":
        raise ValueError("--xml: the path is empty")
    if not replaceable(path):
        raise ValueError(
            f"--xml: {str(path)!r} exists and is not an unchanged file of `knee-testbed model`;"
            " nothing was touched, choose a new path"
        )
    spec = build_spec(params, fidelity)
    compile_model(spec, params, fidelity)  # the stability check, and what to_xml writes
    rest = header(params, fidelity) + spec.to_xml()
    text = f"{MARKER}{hashlib.sha256(rest.encode()).hexdigest()} -->\n{rest}"
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent or ".")
    except OSError as error:
        raise ValueError(f"--xml: cannot write {str(path)!r}: {error.strerror or error}") from None
    try:
        with os.fdopen(fd, "w") as handle:
            handle.write(text)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    print(f"wrote {path} ({fidelity})")
    return 0
