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
import hashlib
import os
import tempfile
from pathlib import Path

from knee_testbed.commands.arguments import parse_assignments
from knee_testbed.commands.flags import UsageError
from knee_testbed.params import FIDELITIES

MARKER = "<!-- written by knee-testbed model; sha256 of the rest: "


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``--xml OUT.xml`` or ``--check FILE.xml`` (one of them), ``--fidelity`` and ``--set``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The sub-command's parser, filled in place.
    """
    target = parser.add_mutually_exclusive_group(required=True)
    target.add_argument("--xml", metavar="OUT.xml", help="the file to write")
    target.add_argument("--check", metavar="FILE.xml", help="an MJCF file to load and describe")
    parser.add_argument(
        "--fidelity", default="full", help=f"one of {', '.join(FIDELITIES)} (default full)"
    )
    parser.add_argument("--set", action="append", metavar="PARAM=VALUE", help="model parameter")


def header(fidelity: str) -> str:
    """The comment that says where the file comes from and what it needs to load.

    Parameters
    ----------
    fidelity : str
        The fidelity level's name, stated in the comment.

    Returns
    -------
    str
        An XML comment (``<!-- ... -->``) ending in a newline, naming the plugin library's
        path on this machine.
    """
    from knee_testbed import plant_library

    lines = [
        f"knee-testbed model, fidelity {fidelity}; every parameter's value and source:"
        " models/README.md of knee-testbed.",
        "The gap ends (Modelica's ElastoBacklash), the mount's load-dependent dry friction and"
        " the mesh gap's drift are the knee_testbed.drive_train engine plugin's (its config"
        " below): load its library with mj_loadPluginLibrary before this file, e.g."
        f" {plant_library.library_path()}.",
    ]
    body = "\n       ".join(lines)
    return f"<!-- {body} -->\n"


def replaceable(path: Path) -> bool:
    """Whether ``path`` is absent, or a file this command wrote that nobody changed.

    Parameters
    ----------
    path : Path
        The file ``--xml`` names.

    Returns
    -------
    bool
        True when nothing is there, or a regular file (not a symbolic link) whose first
        line is ``MARKER`` with the SHA-256 of the rest, and the rest still has it.
    """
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


def write(args: argparse.Namespace) -> int:
    """Writes the MJCF of ``--fidelity`` and ``--set`` to ``--xml``, atomically.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments; ``args.xml`` is the file to write.

    Returns
    -------
    int
        The exit status: 0.

    Raises
    ------
    UsageError
        If the path is empty, is not :func:`replaceable`, or its folder cannot be written;
        or a ``--set`` value is malformed.
    KneeTestbedError
        ``InvalidInputError`` for an unknown fidelity or parameter, a value out of
        range, or a time step that cannot carry the springs (one line naming the flag,
        exit status 2).
    """
    from knee_testbed.model import build_spec, compile_model
    from knee_testbed.params import fidelity_features
    from knee_testbed.run_inputs import resolve_params

    params = resolve_params(parse_assignments(args.set, "--set"))
    fidelity = fidelity_features(args.fidelity)
    path = Path(args.xml).expanduser()
    if str(args.xml).strip() == "":
        raise UsageError("--xml: the path is empty")
    if not replaceable(path):
        raise UsageError(
            f"--xml: {str(path)!r} exists and is not an unchanged file of `knee-testbed model`;"
            " nothing was touched, choose a new path"
        )
    spec = build_spec(params, fidelity)
    compile_model(spec, params, fidelity)  # the stability check, and what to_xml writes
    rest = header(fidelity.name) + spec.to_xml()
    text = f"{MARKER}{hashlib.sha256(rest.encode()).hexdigest()} -->\n{rest}"
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent or ".")
    except OSError as error:
        raise UsageError(f"--xml: cannot write {str(path)!r}: {error.strerror or error}") from None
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


def check(args: argparse.Namespace) -> int:
    """Loads ``--check``'s MJCF with the plugin and prints its gaps, gap ends and plugin config.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments; ``args.check`` is the file to load.

    Returns
    -------
    int
        The exit status: 0.

    Raises
    ------
    KneeTestbedError
        ``ModelFileError`` if the file does not load as the knee's plant,
        ``PlantLibraryError`` if the plugin library does not load (one line, exit
        status 2).
    """
    from knee_testbed.model import describe_plant, load_mjcf

    plant = describe_plant(load_mjcf(Path(args.check).expanduser()))
    print(f"{args.check}: total gap {plant['total_gap_deg']:.4f} deg")
    for name, gap in plant["gaps_deg"].items():
        print(f"  {name:<14} {gap:8.4f} deg, {plant['gap_ends'][name]} ends")
    for key, value in plant["config"].items():
        print(f"  {key:<22} {value}")
    return 0


def run(args: argparse.Namespace) -> int:
    """Runs :func:`write` with ``--xml``, else :func:`check`.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments of :func:`add_arguments`.

    Returns
    -------
    int
        The exit status: that of :func:`write` or :func:`check` (0).
    """
    return write(args) if args.xml is not None else check(args)
