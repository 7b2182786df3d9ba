"""Output folders that are complete or absent, replaced only when the testbed wrote them.

Every command that writes a folder (``run``, ``compare``, ``sweep``'s run folders,
``sweep-report``, ``thesis ch3``, ``thesis ch4``) writes it under a hidden temporary name
beside the target (``staged_folder``) and renames it when complete. The last file written
is ``manifest.json`` (``knee_testbed.runs.manifest``): every file the testbed put in the
folder, with its size and SHA-256.

An existing target is replaced only when it is empty, or when its manifest is the
testbed's and lists every file and folder in it, each unchanged since it was written. A
folder with anything else in it (a user's file, a foreign ``config.json``, an edited plot)
is refused with an ``UnsafeOutputError`` (a ``ValueError``) and left untouched, and so is
a target that is, holds or lies inside a path the command reads (``check_apart``). The
replace is one checked step (``replace_folder``): a file that appears in the old folder
while it is being replaced is never deleted.

While a folder is being written, its hidden staging folder is locked (``flock``) by the
writing process. A second process writing the same target is refused; staging folders
whose writer died (killed mid-run) are removed by the next write to the same target.
"""

from __future__ import annotations

import contextlib
import datetime
import fcntl
import functools
import importlib.metadata
import json
import math
import os
import platform
import re
import shutil
import subprocess
import tempfile
import time
import warnings
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from knee_testbed.errors import UnsafeOutputError
from knee_testbed.runs.manifest import (
    Fingerprint,
    changed_since,
    discard,
    foreign_entry,
    write_manifest,
)
from knee_testbed.runs.stop_signals import stops_held

CONFIG_FILE = "config.json"
"""A run folder's configuration: everything needed to rerun it."""


def to_jsonable(value: Any) -> Any:
    """``value`` with NaN and infinities as None, numpy scalars and arrays as Python values.

    Parameters
    ----------
    value : object
        A value to write as JSON: dicts, lists, tuples and arrays are converted item by
        item (dict keys become str); other values are returned as they are.

    Returns
    -------
    object
        The converted value: dicts, lists, bool, int, float (finite) or None in place of
        their numpy counterparts.
    """
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def write_json(path: Path, data: Any) -> None:
    """Writes ``data`` to ``path`` as indented JSON; NaN and infinities are written as null.

    Parameters
    ----------
    path : Path
        The file to write (replaced if it exists).
    data : object
        Anything ``to_jsonable`` turns into JSON.
    """
    path.write_text(json.dumps(to_jsonable(data), indent=2, allow_nan=False) + "\n")


def check_out(
    out: str | Path,
    reads: Sequence[str | Path] = (),
    seen: dict[str, Fingerprint] | None = None,
) -> Path:
    """The target folder as an absolute path, if it may be written.

    It may be written when it is new, empty, or a folder the testbed wrote and nobody
    changed (it will then be replaced), and when it is apart from every path the command
    reads. Nothing is written or created.

    Parameters
    ----------
    out : str or Path
        The target folder (``~`` is expanded).
    reads : sequence of str or Path, optional
        The folders and files the command reads: the target may be none of them, hold
        none of them, nor lie inside one (symbolic links resolved).
    seen : dict, optional
        Filled with the fingerprint of each entry of an existing target
        (:func:`foreign_entry`).

    Returns
    -------
    Path
        ``out`` as an absolute path.

    Raises
    ------
    UnsafeOutputError
        If ``out`` is empty, a symbolic link, an existing file, an unreadable folder, a
        folder holding anything the testbed did not write, or overlaps a path of
        ``reads`` (``argument="out"``).
    """
    if str(out).strip() == "":
        raise UnsafeOutputError("the path is empty", argument="out")
    target = Path(out).expanduser()
    check_apart(target, reads)
    if target.is_symlink():
        raise UnsafeOutputError(
            f"{str(target)!r} is a symbolic link; give the folder itself", argument="out"
        )
    if target.exists():
        if not target.is_dir():
            raise UnsafeOutputError(f"{str(target)!r} exists and is not a folder", argument="out")
        try:
            reason = foreign_entry(target, seen)
        except OSError as error:
            raise UnsafeOutputError(
                f"cannot read {str(target)!r}: {error.strerror}", argument="out"
            ) from None
        if reason is not None:
            raise UnsafeOutputError(
                f"{str(target)!r} is not a folder the testbed wrote ({reason});"
                " nothing was touched, choose a new path",
                argument="out",
            )
    return target.absolute()


def check_apart(target: str | Path, reads: Sequence[str | Path]) -> None:
    """Refuses a target that is, holds or lies inside a path the command reads.

    Parameters
    ----------
    target : str or Path
        The folder to be written (it need not exist).
    reads : sequence of str or Path
        The folders and files read; both sides are compared with symbolic links resolved.

    Raises
    ------
    UnsafeOutputError
        Naming the path read (``argument="out"``).
    """
    where = Path(os.path.realpath(Path(target).expanduser()))
    for read in reads:
        source = Path(os.path.realpath(Path(read).expanduser()))
        if source == where:
            relation = "is"
        elif where in source.parents:
            relation = "holds"
        elif source in where.parents:
            relation = "lies inside"
        else:
            continue
        raise UnsafeOutputError(
            f"{str(target)!r} {relation} {str(read)!r}, which this command reads;"
            " choose a path apart from its inputs",
            argument="out",
        )


# ---------------------------------------------------------------------------
# Staging: one locked hidden folder per writer.


def _staging_pattern(name: str, suffix: str) -> re.Pattern[str]:
    return re.compile(rf"^\.{re.escape(name)}\.\d{{20}}-[A-Za-z0-9_]+\.{suffix}$")


def _make_staging(target: Path, suffix: str) -> Path:
    """A hidden sibling of ``target`` whose name sorts by creation time."""
    prefix = f".{target.name}.{time.time_ns():020d}-"
    return Path(tempfile.mkdtemp(prefix=prefix, suffix=f".{suffix}", dir=target.parent))


def _lock(folder: Path) -> int | None:
    """An exclusive lock on ``folder`` (its descriptor), or None if another process holds it."""
    fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        return None
    return fd


@contextlib.contextmanager
def held_lock(path: Path, holder: str, argument: str) -> Iterator[None]:
    """An exclusive ``flock`` on the file ``path`` (created if absent) for the block.

    Parameters
    ----------
    path : Path
        The lock file, in the folder it guards.
    holder : str
        Who else would hold it, for the refusal ("another sweep").
    argument : str
        The argument the refusal names.

    Yields
    ------
    None

    Raises
    ------
    UnsafeOutputError
        If another process holds the lock: "<holder> is running in <the folder>".
    """
    handle = open(path, "a")  # noqa: SIM115 - held for the block
    try:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise UnsafeOutputError(
                f"{holder} is running in {str(path.parent)!r}", argument=argument
            ) from None
        yield
    finally:
        handle.close()


def _claim(target: Path, staging: Path) -> None:
    """Removes staging folders of dead writers to ``target``; UnsafeOutputError if a live writer
    started before this one."""
    partial = _staging_pattern(target.name, "partial")
    old = _staging_pattern(target.name, "old")
    for sibling in sorted(target.parent.iterdir()):
        if sibling == staging or not sibling.is_dir() or sibling.is_symlink():
            continue
        if partial.match(sibling.name):
            try:
                fd = _lock(sibling)
            except OSError:
                continue
            if fd is None:
                if sibling.name < staging.name:
                    raise UnsafeOutputError(
                        f"another knee-testbed process is writing {str(target)!r};"
                        " wait for it or choose another path",
                        argument="out",
                    )
                continue
            try:
                shutil.rmtree(sibling, ignore_errors=True)
            finally:
                os.close(fd)
        elif old.match(sibling.name):
            _remove_old(sibling)


def _remove_old(trash: Path) -> None:
    """Removes a replaced folder set aside by a writer that died, if the testbed wrote all
    of it (anything else in it is kept, and the folder with it)."""
    aside = trash / "old"
    seen: dict[str, Fingerprint] = {}
    try:
        kept = os.path.lexists(aside) and (
            foreign_entry(aside, seen) is not None or discard(aside, seen)
        )
        if not kept:
            trash.rmdir()
    except OSError:
        return


def _missing_parents(target: Path) -> list[Path]:
    missing = []
    parent = target.parent
    while not parent.exists():
        missing.append(parent)
        parent = parent.parent
    return missing


@contextlib.contextmanager
def staged_folder(out: str | Path, reads: Sequence[str | Path] = ()) -> Iterator[Path]:
    """A locked temporary folder beside ``out``, renamed to ``out`` when the block completes.

    Everything is checked before the block runs: the target may be replaced (``check_out``),
    its parent is writable, no other process is writing it. Staging folders of writers
    that died are removed. When the block completes, ``manifest.json`` is written last and
    the folder renamed to ``out``; an existing testbed folder there is replaced in one
    checked step (:func:`replace_folder`). On any error the temporary folder (and any
    parent folders created for it) is removed and ``out`` is untouched.

    Parameters
    ----------
    out : str or Path
        The target folder.
    reads : sequence of str or Path, optional
        The paths the block reads: ``out`` must be apart from each (``check_apart``).

    Yields
    ------
    Path
        The staging folder to write into.

    Raises
    ------
    UnsafeOutputError
        If ``check_out`` refuses ``out`` (before the block, or at the replace if the
        target changed meanwhile), if its parent cannot be created or written, or if
        another process started writing the same target first.
    """
    target = check_out(out, reads)
    created: list[Path] = []
    try:
        for folder in reversed(_missing_parents(target)):
            try:
                folder.mkdir()
            except FileExistsError:  # another writer made it meanwhile: it is not ours to remove
                continue
            created.append(folder)
        staging = _make_staging(target, "partial")
    except OSError as error:
        _remove_created(created)
        raise UnsafeOutputError(
            f"cannot write {str(target)!r}: {error.strerror or error}", argument="out"
        ) from None
    fd = _lock(staging)
    try:
        _claim(target, staging)
        yield staging
        write_manifest(staging)
        os.chmod(staging, 0o755)
        replace_folder(staging, target)
    except BaseException:
        with stops_held():  # a second stop must not leave the staging folder half removed
            shutil.rmtree(staging, ignore_errors=True)
            _remove_created(created)
        raise
    finally:
        if fd is not None:
            os.close(fd)


def replace_folder(staging: Path, target: Path) -> None:
    """Renames the finished ``staging`` to ``target``, replacing a folder the testbed wrote.

    The old folder is checked (``check_out``, each entry fingerprinted), renamed aside into
    a hidden ``.<name>.<time>-<random>.old/`` where no path reaches it, and checked again
    there (``changed_since``: ``lstat`` only, a few milliseconds): anything that appeared or
    changed in between, and it is renamed back as it was and the write refused. Once
    ``staging`` is in, the old entries are removed one by one, each only while it is the one
    checked (``manifest.discard``); anything that appeared after the last check (through a
    descriptor opened before the move) is kept in ``.<name>.<time>-<random>.kept/``, which
    nothing removes, with a warning.

    Parameters
    ----------
    staging : Path
        The finished folder.
    target : Path
        Where it goes: absent, or a folder ``check_out`` accepts.

    Raises
    ------
    UnsafeOutputError
        If the old folder is refused or changed during the replace (it is then back in
        place, untouched), or a rename fails (naming where the old folder is kept).
    """
    if not (target.exists() or target.is_symlink()):
        _rename(staging, target)
        return
    seen: dict[str, Fingerprint] = {}
    check_out(target, seen=seen)
    trash = _make_staging(target, "old")
    aside = trash / "old"
    _rename(target, aside)
    try:
        changed = changed_since(aside, seen)
    except OSError as error:
        changed = f"it cannot be read: {error.strerror}"
    if changed is not None:
        _put_back(aside, target, trash, f"changed while it was being replaced ({changed})")
    try:
        os.replace(staging, target)
    except OSError as error:
        _put_back(aside, target, trash, f"could not be replaced: {error.strerror}")
    if not discard(aside, seen):
        trash.rmdir()
        return
    warnings.warn(
        f"files appeared in {str(target)!r} while it was being replaced; they are kept in"
        f" {_keep(trash)}",
        stacklevel=3,
    )


def _put_back(aside: Path, target: Path, trash: Path, why: str) -> None:
    """The old folder renamed back to ``target``, and the write refused saying ``why``; if
    it cannot be put back, it is kept where nothing removes it, and the message says where."""
    try:
        os.replace(aside, target)
    except OSError as error:
        kept = _keep(trash) / aside.name
        raise UnsafeOutputError(
            f"{str(target)!r} {why}, and cannot be put back ({error.strerror}); it is kept"
            f" in {kept}",
            argument="out",
        ) from None
    trash.rmdir()
    raise UnsafeOutputError(
        f"{str(target)!r} {why}; it was put back as it was and the new folder not written",
        argument="out",
    )


def _keep(trash: Path) -> Path:
    """``trash`` renamed ``.kept``: a name no cleanup removes (the old name if that fails)."""
    kept = trash.with_name(trash.name[: -len(".old")] + ".kept")
    try:
        os.replace(trash, kept)
    except OSError:
        return trash
    return kept


def _rename(source: Path, destination: Path) -> None:
    """``os.replace`` that fails in the testbed's words."""
    try:
        os.replace(source, destination)
    except OSError as error:
        raise UnsafeOutputError(
            f"cannot rename {str(source)!r} to {str(destination)!r}: {error.strerror}",
            argument="out",
        ) from None


def _remove_created(created: list[Path]) -> None:
    for folder in reversed(created):
        with contextlib.suppress(OSError):
            folder.rmdir()


PACKAGES: tuple[str, ...] = (
    "knee-testbed",
    "mujoco",
    "dm-control",
    "numpy",
    "scipy",
    "matplotlib",
    "mediapy",
    "imageio-ffmpeg",
    "pillow",
    "tqdm",
)
"""Distributions whose versions go into config.json."""


# Once per process: the packages a process has imported cannot change under it, and the
# metadata look-ups cost 0.1 CPU s, a tenth of a 20 s run in a sweep's worker.
@functools.cache
def package_versions() -> dict[str, str | None]:
    """Python, platform and the installed versions of the packages a run depends on.

    Read once per process (the same dict every call: copy it before changing it).

    Returns
    -------
    dict of str to str or None
        ``python``, each distribution of ``PACKAGES`` (None when not installed),
        ``mujoco_library`` (the loaded MuJoCo library's version) and ``platform``.
    """
    versions: dict[str, str | None] = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = None
    versions["mujoco_library"] = mujoco.mj_versionString()
    versions["platform"] = platform.platform()
    return versions


# Once per process: the code a process runs is what it imported, and two git processes a
# run cost 30-40 ms of CPU (each run of a sweep's worker paid them).
@functools.cache
def source_revision() -> dict[str, Any] | None:
    """The git commit of the source tree this package runs from, and whether it is modified.

    Read at the first call in a process (the modules it runs are imported by then), the
    same dict every call after it.

    Returns
    -------
    dict or None
        ``{"commit": str, "modified": bool}`` (modified: tracked files differ from the
        commit), or None when the package does not run from a git checkout or git fails.
    """
    root = Path(__file__).resolve().parents[2]  # knee_testbed/runs/folders.py -> the checkout
    if not (root / ".git").exists():
        return None
    try:
        commit = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout.strip()
        status = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    return {"commit": commit, "modified": bool(status.strip())}


def provenance(kind: str) -> dict[str, Any]:
    """What every config.json and sweep.json records of where it came from.

    Parameters
    ----------
    kind : str
        The output's kind (``"run"``, ``"sweep"``), stored as it is.

    Returns
    -------
    dict
        ``kind``, ``versions`` (``package_versions()``), ``source``
        (``source_revision()``) and ``created`` (the time now, UTC, ISO 8601 to the
        second).
    """
    return {
        "kind": kind,
        "versions": dict(package_versions()),
        "source": None if (source := source_revision()) is None else dict(source),
        "created": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
    }
