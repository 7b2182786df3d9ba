"""A benchmark's runs on the sweep machinery: each cell a sweep run (``RunSpec``, its stable
id), executed on a local pool or Dask, its row appended to a resumable results.csv.

The cells folder holds ``benchmark.json`` (the suite, its hash, the controllers and the
stamp of what ran them), ``results.csv`` (one complete row per finished cell, as a
sweep's: ``knee_testbed.studies.sweeps.results.ResultsFile``) and ``traces/<id>.npz``
(the knee's angle over the first seed of the nominal plant, for the card's plot). Killed
at any moment, the same call runs only the cells without a row. A folder that holds
another suite, other controllers or runs of another plant or library is refused.
"""

from __future__ import annotations

import io
import json
import os
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from knee_testbed.errors import InvalidInputError, UnsafeOutputError
from knee_testbed.plant.params import KneeParams
from knee_testbed.runs.experiment import run_experiment
from knee_testbed.runs.folders import held_lock
from knee_testbed.studies.benchmark.metrics import CELL_KEYS, cell_metrics
from knee_testbed.studies.benchmark.suite import Cell
from knee_testbed.studies.sweeps.results import ResultsFile, atomic_write, make_row, one_line
from knee_testbed.studies.sweeps.runs import RunSpec

SPEC_FILE = "benchmark.json"
RESULTS_FILE = "results.csv"
TRACES_DIR = "traces"
TRACE_STEP_S = 0.02
"""The card's plot samples the knee every 20 ms (50 Hz: the laws' limit cycles at 4 Hz show)."""

COLUMNS: list[str] = [
    "run_id", "index", "status", "error", "controller", "task", "fidelity", "duration",
    "seed", "plant", "task_name", "diverged", "diverged_at", *CELL_KEYS, "elapsed",
]  # fmt: skip
"""results.csv's header: the cell, its status, its metrics and the run's wall time."""


def run_spec(index: int, controller: str, cell: Cell) -> RunSpec:
    """The sweep run of one cell for one controller (its id: a hash of its full spec).

    Parameters
    ----------
    index : int
        Its position among the benchmark's runs.
    controller : str
        The controller's label (a registry name, a reference or a policy's name).
    cell : Cell
        The cell.

    Returns
    -------
    RunSpec
        With the cell's task, fidelity, duration, seed, parameters and task arguments.
    """
    return RunSpec(
        index=index,
        controller=controller,
        task=cell.task,
        fidelity=cell.fidelity,
        duration=cell.duration,
        seed=cell.seed,
        params=dict(cell.params),
        gains={},
        task_kwargs=dict(cell.task_arguments),
        controller_params="plant",
    )


def run_cell(payload: Mapping[str, Any]) -> dict[str, Any]:
    """Runs one cell (in a worker); never raises.

    Parameters
    ----------
    payload : mapping
        ``controller`` (a name, a reference or a policy object), the cell's
        ``task``, ``task_kwargs``, ``duration``, ``fidelity``, ``params``, ``seed``, and
        ``trace`` (whether to return the knee's trace).

    Returns
    -------
    dict
        ``status`` (``ok``, ``diverged`` or ``error``), ``error`` (one line), ``metrics``
        (``cell_metrics``), ``elapsed`` (s), and ``trace`` (t, reference, knee angle, u
        every ``TRACE_STEP_S``) when asked.
    """

    start = time.perf_counter()
    outcome: dict[str, Any] = {}
    try:
        result = run_experiment(
            payload["controller"],
            task=payload["task"],
            duration=payload["duration"],
            fidelity=payload["fidelity"],
            params=KneeParams().replace(**payload["params"]),
            seed=payload["seed"],
            task_kwargs=payload["task_kwargs"],
            video=False,
        )
        metrics = cell_metrics(result)
        outcome["metrics"] = metrics
        outcome["status"] = "diverged" if metrics["diverged"] else "ok"
        reason = result.metrics.get("divergence", "")
        outcome["error"] = (
            one_line(f"diverged at t = {metrics['diverged_at']} s: {reason}")
            if metrics["diverged"]
            else ""
        )
        series = result.timeseries
        if payload.get("trace") and len(series["t"]) > 1:
            every = max(1, int(round(TRACE_STEP_S / (series["t"][1] - series["t"][0]))))
            keys = ("t", "reference", "knee_angle", "u")
            outcome["trace"] = {key: np.asarray(series[key][::every]).copy() for key in keys}
    except Exception as error:  # a cell that raised is a row, not a crashed benchmark
        outcome = {
            "status": "error",
            "error": one_line(f"{type(error).__name__}: {error}"),
            "metrics": {},
        }
    outcome["elapsed"] = time.perf_counter() - start
    return outcome


def _payload(controller: Any, cell: Cell, trace: bool) -> dict[str, Any]:
    return {
        "controller": controller,
        "task": cell.task,
        "task_kwargs": dict(cell.task_arguments),
        "duration": cell.duration,
        "fidelity": cell.fidelity,
        "params": dict(cell.params),
        "seed": cell.seed,
        "trace": trace,
    }


def traced(cell: Cell, first: Cell) -> bool:
    """Whether a cell's trace goes on the card's plot: the first plant and seed of its task.

    Parameters
    ----------
    cell : Cell
        A cell.
    first : Cell
        The suite's first cell (its plant and seed are the traced ones).

    Returns
    -------
    bool
        True on the suite's first plant with its first seed.
    """
    return cell.plant == first.plant and cell.seed == first.seed


def check_cells_folder(folder: Path, spec: Mapping[str, Any]) -> None:
    """Refuses a cells folder that holds another benchmark, or files that are not one.

    Parameters
    ----------
    folder : Path
        The cells folder; it may not exist yet.
    spec : mapping
        What ``benchmark.json`` holds for this benchmark.

    Raises
    ------
    UnsafeOutputError
        ``argument="cells"``: a file, a folder holding another suite, controller set or
        stamp (naming the keys that differ), or a non-empty folder without
        ``benchmark.json``.
    """
    if folder.exists() and not folder.is_dir():
        raise UnsafeOutputError(f"{str(folder)!r} exists and is not a folder", argument="cells")
    path = folder / SPEC_FILE
    if path.exists():
        try:
            stored = json.loads(path.read_text())
        except (OSError, ValueError):
            raise UnsafeOutputError(
                f"{str(path)!r} is unreadable; choose another folder", "cells"
            ) from None
        if stored != spec:
            differ = sorted(k for k in set(stored) | set(spec) if stored.get(k) != spec.get(k))
            raise UnsafeOutputError(
                f"{str(folder)!r} holds another benchmark (differs in: {', '.join(differ)});"
                " remove it or choose another folder",
                argument="cells",
            )
    elif folder.is_dir() and any(not p.name.startswith(".") for p in folder.iterdir()):
        raise UnsafeOutputError(f"{str(folder)!r} is not empty and holds no {SPEC_FILE}", "cells")


def run_cells(
    spec: Mapping[str, Any],
    runs: Sequence[tuple[RunSpec, Any, Cell, bool]],
    folder: Path,
    executor: Any,
    on_row: Callable[[dict[str, str]], None] | None = None,
) -> dict[str, dict[str, Any]]:
    """Runs the cells without a row on ``executor``, appending each row as it arrives.

    Parameters
    ----------
    spec : mapping
        ``benchmark.json``'s content (written on a first start).
    runs : sequence of (RunSpec, controller, Cell, bool)
        Every run: its spec, the controller as the worker takes it, its cell, whether
        its trace is kept.
    folder : Path
        The cells folder (checked by ``check_cells_folder``).
    executor : Executor
        Where the cells run (``knee_testbed.runs.executors``).
    on_row : callable, optional
        Called with each row appended.

    Returns
    -------
    dict of str to dict
        Run id -> its row (every run's, done before or now) with ``trace`` added (the
        arrays, or None).

    Raises
    ------
    UnsafeOutputError
        If the folder cannot be written or another benchmark runs in it.
    """
    try:
        (folder / TRACES_DIR).mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise UnsafeOutputError(
            f"cannot write {str(folder)!r}: {error.strerror or error}", "cells"
        ) from None
    with held_lock(folder / ".benchmark.lock", "another benchmark", "cells"):
        if not (folder / SPEC_FILE).exists():
            atomic_write(folder / SPEC_FILE, json.dumps(spec, indent=1, sort_keys=True) + "\n")
        results = ResultsFile(folder / RESULTS_FILE, COLUMNS)
        results.load([run.run_id for run, *_ in runs])
        by_id = {
            run.run_id: (run, controller, cell, trace) for run, controller, cell, trace in runs
        }
        todo = [
            entry for entry in runs
            if entry[0].run_id not in results.rows or (entry[3] and _trace(folder, entry[0]) is None
                                                        and results.rows[entry[0].run_id]["status"] == "ok")
        ]  # fmt: skip
        results.remove(entry[0].run_id for entry in todo)
        try:
            payloads = [(run.run_id, _payload(c, cell, trace)) for run, c, cell, trace in todo]
            for run_id, outcome in executor.map_unordered(run_cell, payloads):
                run, _, cell, _ = by_id[run_id]
                row = _record(folder, run, cell, outcome)
                results.append(row)
                if on_row is not None:
                    on_row(row)
        finally:
            results.close()
        return {
            rid: {**row, "trace": _trace(folder, by_id[rid][0])}
            for rid, row in results.rows.items()
        }


def _record(folder: Path, run: RunSpec, cell: Cell, outcome: Any) -> dict[str, str]:
    """A finished run's results.csv row, its trace saved first (a worker's exception is an
    ``error`` row)."""
    if isinstance(outcome, BaseException):
        outcome = {
            "status": "error",
            "error": one_line(f"{type(outcome).__name__}: {outcome}"),
            "metrics": {},
        }
    if outcome.get("trace") is not None:
        buffer = io.BytesIO()
        np.savez(buffer, **outcome["trace"])
        _atomic_bytes(folder / TRACES_DIR / f"{run.run_id}.npz", buffer.getvalue())
    metrics = dict(outcome.get("metrics") or {})
    return make_row(
        run,
        {**outcome, "metrics": {**metrics, "plant": cell.plant, "task_name": cell.task_name}},
        COLUMNS,
    )


def _trace(folder: Path, run: RunSpec) -> dict[str, np.ndarray] | None:
    path = folder / TRACES_DIR / f"{run.run_id}.npz"
    try:
        with np.load(path) as data:
            return {key: data[key] for key in ("t", "reference", "knee_angle", "u")}
    except (OSError, KeyError, ValueError):
        return None


def _atomic_bytes(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def parse_row(row: Mapping[str, str]) -> dict[str, Any]:
    """A results.csv row's metrics as numbers (None for an empty cell).

    Parameters
    ----------
    row : mapping of str to str
        The row.

    Returns
    -------
    dict
        ``status``, ``error``, ``diverged`` (bool) and each of ``CELL_KEYS`` as float
        (``gap_jerks`` as int), or None.

    Raises
    ------
    InvalidInputError
        If a metric's cell is not a number.
    """
    out: dict[str, Any] = {"status": row["status"], "error": row.get("error", "")}
    out["diverged"] = row["status"] == "diverged"
    for key in ("diverged_at", *CELL_KEYS):
        text = row.get(key, "")
        try:
            out[key] = None if text == "" else (int(text) if key == "gap_jerks" else float(text))
        except ValueError:
            raise InvalidInputError(
                f"results.csv: {key} = {text!r} is not a number", "cells"
            ) from None
    return out
