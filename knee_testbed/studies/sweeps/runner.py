"""The parent side of a sweep: the sweep folder (checked, locked, recovered after a kill) and the resumable loop over an executor."""

from __future__ import annotations

import contextlib
import dataclasses
import os
import shutil
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from knee_testbed.errors import InvalidInputError, InvalidRunFolderError, UnsafeOutputError
from knee_testbed.plant.params import KneeParams
from knee_testbed.runs.folders import held_lock, provenance, staged_folder, write_json
from knee_testbed.runs.progress import progress_bar
from knee_testbed.runs.safe_read import read_config, read_json
from knee_testbed.runs.schemas import RunMetrics, SweepFile
from knee_testbed.runs.timeseries import check_format
from knee_testbed.studies.sweeps.expand import DEFAULT_MAX_RUNS
from knee_testbed.studies.sweeps.results import (
    FAILED,
    RESULTS_FILE,
    SPEC_FILE,
    STATUSES,
    ResultsFile,
    atomic_write,
    columns_for,
    fsync_dir,
    make_row,
    one_line,
)
from knee_testbed.studies.sweeps.runs import RUNS_DIR, RunSpec
from knee_testbed.studies.sweeps.spec import SweepSpec
from knee_testbed.studies.sweeps.worker import ERRORS_DIR, execute_run, run_payload

LOCK_FILE = ".sweep.lock"

DEFAULT_TIMESERIES = "npz"
"""The runs' timeseries format of a new sweep: ``timeseries.npz`` costs 0.35 CPU s to write
with a 20 s PID run against 0.50 s for ``timeseries.csv`` (both exact; measured in-process);
``load_result`` reads either."""


@dataclasses.dataclass
class SweepSummary:
    """What a ``run_sweep`` call did.

    Parameters
    ----------
    folder : Path
        The sweep folder, absolute.
    total : int
        The sweep's runs.
    already_done : int
        Runs that had a row in results.csv at the start (after ``retry_failed`` dropped
        the failed ones).
    recovered : int
        Runs whose folder was complete but whose row was missing: their row was written
        from the folder, without running them.
    ran : int
        Runs executed by this call.
    counts : dict of str to int
        Rows of results.csv at the end, by status (``ok``, ``diverged``, ``error``).
    wall_time : float
        This call's wall time, s.
    repaired_lines : int, default 0
        Lines of results.csv dropped when it was read (a torn last line, a stray row).
    """

    folder: Path
    total: int
    already_done: int
    recovered: int
    ran: int
    counts: dict[str, int]
    wall_time: float
    repaired_lines: int = 0

    def line(self) -> str:
        """The summary in one line.

        Returns
        -------
        str
            ``"8 of 8 runs done (7 ok, 1 diverged, 0 error); ran 3 now in 41.2 s"``.
        """
        counts = ", ".join(f"{self.counts.get(s, 0)} {s}" for s in STATUSES)
        done = self.already_done + self.recovered + self.ran
        return (
            f"{done} of {self.total} runs done ({counts}); ran {self.ran} now"
            f" in {self.wall_time:.1f} s"
        )


def describe_spec_difference(old: Mapping[str, Any], new: Mapping[str, Any]) -> str:
    """Which keys of two specs' ``to_dict`` differ, for the refusal of a different sweep.

    Parameters
    ----------
    old : mapping
        The spec stored in sweep.json.
    new : mapping
        The spec given now.

    Returns
    -------
    str
        The differing top-level keys, sorted and comma-separated (``"axes, seeds"``), or
        ``"?"`` when none differs.
    """
    keys = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
    return ", ".join(keys) or "?"


def check_folder(out: Path, spec: SweepSpec) -> bool:
    """Whether ``out`` holds this sweep already (resume); nothing is written.

    Parameters
    ----------
    out : Path
        The sweep folder; it may not exist yet.
    spec : SweepSpec
        The sweep to run in it.

    Returns
    -------
    bool
        True when ``out/sweep.json`` holds this spec (resume); False when ``out`` is
        absent or empty (hidden files aside: the lock, a ``sweep.json`` being written when
        a first start was killed).

    Raises
    ------
    UnsafeOutputError
        If ``out`` is a file, its sweep.json is unreadable or holds a different sweep, or
        it holds other files and no sweep.json (``argument="out"``).
    """
    if out.exists() and not out.is_dir():
        raise UnsafeOutputError(f"{str(out)!r} exists and is not a folder", argument="out")
    spec_file = out / SPEC_FILE
    if os.path.lexists(spec_file):
        try:
            stored = read_json(spec_file, SweepFile)["spec"]
        except InvalidRunFolderError as error:
            raise UnsafeOutputError(
                f"{error.reason}; choose another folder", argument="out"
            ) from None
        if stored != spec.to_dict():
            differ = describe_spec_difference(stored, spec.to_dict())
            raise UnsafeOutputError(
                f"{str(out)!r} holds a different sweep (differs in: {differ}); choose another folder",
                argument="out",
            )
        return True
    # Hidden files: the lock, or a sweep.json being written when a first start was killed.
    if out.is_dir() and any(not p.name.startswith(".") for p in out.iterdir()):
        raise UnsafeOutputError(
            f"{str(out)!r} is not empty and holds no {SPEC_FILE}", argument="out"
        )
    return False


def sweep_timeseries(folder: Path, resuming: bool, asked: str | None = None) -> str:
    """The format the sweep's runs write their timeseries in: a resumed sweep keeps its own.

    Parameters
    ----------
    folder : Path
        The sweep folder, checked by ``check_folder``.
    resuming : bool
        Whether ``folder`` holds the sweep already (its sweep.json names the format; one
        written before sweeps named it was written with CSV).
    asked : str, optional
        ``"csv"``, ``"npz"`` or ``"parquet"``; default: the folder's, or
        ``DEFAULT_TIMESERIES`` for a new sweep.

    Returns
    -------
    str
        The format.

    Raises
    ------
    InvalidInputError
        If ``asked`` is not a format, or is not the format of the sweep being resumed
        (``argument="timeseries"``).
    knee_testbed.runs.tables.MissingExtraError
        If it is ``"parquet"`` and pyarrow is not installed.
    """
    if asked is not None:
        check_format(asked)
    if not resuming:
        return asked or DEFAULT_TIMESERIES
    started = read_json(folder / SPEC_FILE, SweepFile, error=UnsafeOutputError, argument="out")
    stored = started.get("timeseries", "csv")
    if asked is not None and asked != stored:
        raise InvalidInputError(
            f"the sweep in {str(folder)!r} writes its runs' timeseries as {stored}; resume it"
            f" with {stored} or without naming the format",
            argument="timeseries",
        )
    return stored


def _clean_staging(folder: Path) -> None:
    """Removes what a kill left half-written: run folders being staged by a worker, and
    temporary files of an atomic rewrite."""
    runs_dir = folder / RUNS_DIR
    if runs_dir.is_dir():
        for path in runs_dir.iterdir():
            if path.name.startswith(".") and path.name.endswith((".partial", ".old")):
                shutil.rmtree(path, ignore_errors=True)
    for path in [*folder.glob(".*.tmp"), *folder.glob(f"{ERRORS_DIR}/.*.tmp")]:
        with contextlib.suppress(OSError):
            path.unlink()


def _recover(folder: Path, run: RunSpec) -> dict[str, Any] | None:
    """The outcome of a run whose folder is complete but whose row is missing."""
    run_dir = folder / run.folder
    try:
        config = read_config(run_dir / "config.json", kinds=("run",))
        metrics = read_json(run_dir / "metrics.json", RunMetrics)
    except InvalidRunFolderError:  # damaged: the run is made again
        return None
    expected = {
        "controller": run.controller,
        "task": run.task,
        "fidelity": run.fidelity,
        "duration": run.duration,
        "seed": run.seed,
        "params": dataclasses.asdict(KneeParams().replace(**run.params)),
        "task_kwargs": dict(run.task_kwargs),
    }
    if any(config.get(key) != value for key, value in expected.items()):
        return None
    if any(config.get("gains", {}).get(k) != v for k, v in run.gains.items()):
        return None
    status = "diverged" if metrics.get("diverged") else "ok"
    error = ""
    if status == "diverged":
        error = f"diverged at t = {metrics.get('diverged_at')} s: {metrics.get('divergence', '')}"
    return {"status": status, "error": error, "metrics": metrics, "elapsed": None}


def _write_shipped(folder: Path, run: RunSpec, files: Mapping[str, bytes]) -> None:

    with staged_folder(folder / run.folder) as staging:
        for name, data in files.items():
            path = staging / name
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(data)


def prepare(
    spec: SweepSpec, out: str | Path, max_runs: int = DEFAULT_MAX_RUNS
) -> tuple[Path, list[RunSpec], list[str], bool]:
    """Validates everything that can be checked without running; nothing is written.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    out : str or Path
        The sweep folder (``~`` is expanded).
    max_runs : int, default DEFAULT_MAX_RUNS
        Runs at most.

    Returns
    -------
    folder : Path
        ``out``, absolute.
    runs : list of RunSpec
        Every run, in order (``SweepSpec.expand``).
    columns : list of str
        results.csv's header (``columns_for``).
    resuming : bool
        Whether ``folder`` already holds this sweep (``check_folder``).

    Raises
    ------
    UnsafeOutputError
        If ``out`` is empty, or ``check_folder`` refuses it.
    InvalidInputError
        If the sweep has more than ``max_runs`` runs or a run's values are refused.
    """
    if str(out).strip() == "":
        raise UnsafeOutputError("the path is empty", argument="out")
    runs = spec.expand(max_runs)
    folder = Path(out).expanduser().absolute()
    resuming = check_folder(folder, spec)
    return folder, runs, columns_for(spec), resuming


def run_remaining(
    spec: SweepSpec,
    out: str | Path,
    executor: Any,
    *,
    retry_failed: bool = False,
    progress: bool = False,
    command: str = "",
    on_row: Callable[[dict[str, str]], None] | None = None,
    prepared: tuple[Path, list[RunSpec], list[str], bool] | None = None,
    run_plots: bool = False,
    timeseries: str | None = None,
) -> SweepSummary:
    """Runs the sweep's remaining runs on ``executor`` into ``out``, appending results.csv.

    The folder is locked for the call. On a first start sweep.json is written; on every
    start what a kill left half-written is removed, results.csv is read (a torn last
    line dropped), rows are written for complete run folders that lack one, and only the
    runs without a row are submitted. Each finished run's row is appended (its
    traceback in ``errors/<id>.txt`` if it raised) as it arrives. ``knee_testbed.run_sweep``
    (``knee_testbed.studies.sweeps.study``) chooses the executor for a caller.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    out : str or Path
        The sweep folder: new, empty, or holding this sweep.
    executor : Executor
        Where the runs execute (``knee_testbed.runs.executors``); not closed here.
    retry_failed : bool, default False
        Drop the rows of runs that raised or diverged and run them again.
    progress : bool, default False
        Show the progress on stderr (``knee_testbed.runs.progress``).
    command : str, default ""
        The command that resumes the sweep, recorded in sweep.json on a first start.
    on_row : callable, optional
        Called with each row appended (recovered ones included), in this process.
    prepared : tuple, optional
        A ``prepare(spec, out)`` result, not to check the folder and expand twice.
    run_plots : bool, default False
        Each run folder gets its plot.png (the sweep's report draws its own plots).
    timeseries : str, optional
        The runs' timeseries format (``sweep_timeseries``: a new sweep's default is
        ``DEFAULT_TIMESERIES``, a resumed one keeps its own), recorded in sweep.json.

    Returns
    -------
    SweepSummary
        What was done, and the folder.

    Raises
    ------
    UnsafeOutputError
        If ``prepare`` refuses ``out``, the folder cannot be created, another sweep is
        running in it, or a shipped run folder cannot be written.
    InvalidInputError
        As ``prepare`` raises (too many runs, a run's values refused), or as
        ``sweep_timeseries`` (a format other than the resumed sweep's).
    InvalidRunFolderError
        If results.csv has no header or other columns than this sweep's.
    """

    start = time.perf_counter()
    folder, runs, columns, resuming = prepared or prepare(spec, out)
    timeseries = sweep_timeseries(folder, resuming, timeseries)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise UnsafeOutputError(
            f"cannot write {str(folder)!r}: {error.strerror or error}", argument="out"
        ) from None
    with held_lock(folder / LOCK_FILE, "another sweep", "out"):
        by_id = {run.run_id: run for run in runs}
        if not resuming:
            _write_spec_file(folder, spec, list(by_id), columns, command, timeseries)
        (folder / RUNS_DIR).mkdir(exist_ok=True)
        _clean_staging(folder)
        results = ResultsFile(folder / RESULTS_FILE, columns)
        results.load(by_id)
        retry: set[str] = set()
        if retry_failed:
            retry = {rid for rid, row in results.rows.items() if row["status"] in FAILED}
            results.remove(retry)
        already = len(results.rows)
        try:
            recovered = _recover_rows(folder, runs, retry, results, on_row)
            todo = [run for run in runs if run.run_id not in results.rows]
            payloads = [
                (run.run_id, run_payload(run, folder, spec.video, run_plots, timeseries))
                for run in todo
            ]
            _run_payloads(executor, payloads, folder, by_id, results, progress, on_row)
        finally:
            results.close()
        final = {s: 0 for s in STATUSES}
        for row in results.rows.values():
            final[row["status"]] += 1
        return SweepSummary(
            folder=folder,
            total=len(runs),
            already_done=already,
            recovered=recovered,
            ran=len(todo),
            counts=final,
            wall_time=time.perf_counter() - start,
            repaired_lines=results.repaired,
        )


def _write_spec_file(
    folder: Path,
    spec: SweepSpec,
    run_ids: list[str],
    columns: list[str],
    command: str,
    timeseries: str,
) -> None:
    """sweep.json of a first start: provenance, the spec, the run ids, the columns."""
    meta = {
        **provenance("sweep"),
        "format": 1,
        "spec": spec.to_dict(),
        "n_runs": len(run_ids),
        "run_ids": run_ids,
        "columns": columns,
        "command": command,
        "timeseries": timeseries,
    }
    tmp = folder / f".{SPEC_FILE}.tmp"
    write_json(tmp, meta)
    os.replace(tmp, folder / SPEC_FILE)
    fsync_dir(folder)


def _recover_rows(
    folder: Path,
    runs: list[RunSpec],
    retry: set[str],
    results: ResultsFile,
    on_row: Callable[[dict[str, str]], None] | None,
) -> int:
    """Rows for the complete run folders a kill left without one; returns their count."""
    recovered = 0
    for run in runs:
        if run.run_id in results.rows or run.run_id in retry:
            continue
        outcome = _recover(folder, run)
        if outcome is not None:
            row = make_row(run, outcome, results.columns)
            results.append(row)
            recovered += 1
            if on_row:
                on_row(row)
    return recovered


def _run_payloads(
    executor: Any,
    payloads: list[tuple[str, dict[str, Any]]],
    folder: Path,
    by_id: dict[str, RunSpec],
    results: ResultsFile,
    progress: bool,
    on_row: Callable[[dict[str, str]], None] | None,
) -> None:
    """Runs the payloads on ``executor``, each outcome's row appended as it arrives."""
    bar = progress_bar(len(payloads), "sweep", "runs", enabled=progress)
    counts = {s: 0 for s in STATUSES}
    for row in results.rows.values():
        counts[row["status"]] += 1
    try:
        for run_id, outcome in executor.map_unordered(execute_run, payloads):
            row = _record_outcome(folder, by_id[run_id], outcome, results)
            counts[row["status"]] += 1
            if on_row:
                on_row(row)
            bar.set_postfix_str(
                f"{counts['diverged']} diverged, {counts['error']} error", refresh=False
            )
            bar.update()
    finally:
        bar.close()


def _record_outcome(
    folder: Path, run: RunSpec, outcome: Any, results: ResultsFile
) -> dict[str, str]:
    """A finished run's files (shipped ones, its traceback) and its row, appended."""
    if isinstance(outcome, BaseException):
        outcome = {
            "status": "error",
            "error": one_line(f"{type(outcome).__name__}: {outcome}"),
            "metrics": {},
        }
    if outcome.get("files"):
        _write_shipped(folder, run, outcome["files"])
    if outcome.get("traceback"):
        errors = folder / ERRORS_DIR
        errors.mkdir(exist_ok=True)
        atomic_write(errors / f"{run.run_id}.txt", outcome["traceback"])
    row = make_row(run, outcome, results.columns)
    results.append(row)
    return row
