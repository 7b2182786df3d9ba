"""results.csv: one complete line per finished run (its parameters and metrics), written by the parent process alone, flushed and fsync'ed; read back with a torn last line dropped."""

from __future__ import annotations

import contextlib
import csv
import io
import math
import os
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from knee_testbed.errors import InvalidRunFolderError
from knee_testbed.sweep.runs import RunSpec
from knee_testbed.sweep.spec import SweepSpec
from knee_testbed.task_registry import task_info

SPEC_FILE = "sweep.json"


RESULTS_FILE = "results.csv"


STATUSES: tuple[str, ...] = ("ok", "diverged", "error")


FAILED: frozenset[str] = frozenset({"diverged", "error"})


WALL_COLUMNS: tuple[str, ...] = ("wall_time", "realtime_factor", "elapsed")
"""Columns that depend on the machine and its load, not on the run: excluded when
comparing the rows of two executors."""


def columns_for(spec: SweepSpec) -> list[str]:
    """results.csv's header for ``spec``: ids, the run's spec, its metrics, wall times."""
    from knee_testbed.metrics import METRICS, TRACKING_KEYS

    names = ["run_id", "index", "status", "error", "controller", "task", "fidelity"]
    names += ["duration", "seed"]
    param_columns = list(spec.params) + [a.key for a in spec.axes if a.kind == "param"]
    gain_columns = [f"gain.{name.rpartition('.')[2]}" for name in spec.gains]
    gain_columns += [a.column for a in spec.axes if a.kind == "gain"]
    task_columns = [f"task.{name}" for name in spec.task_kwargs]
    task_columns += [a.column for a in spec.axes if a.kind == "task"]
    for column in [*param_columns, *gain_columns, *task_columns]:
        if column not in names:
            names.append(column)
    names += [*TRACKING_KEYS, "sim_time"]
    added = {key for task in spec.tasks for key in task_info(task).metrics}
    names += [key for key in METRICS if key in added]
    names += ["diverged_at", "run_dir", *WALL_COLUMNS]
    return names


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ""
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, np.floating):
        return _cell(float(value))
    return str(value)


def one_line(text: str, limit: int = 400) -> str:
    """``text`` on one line, at most ``limit`` characters."""
    line = " ".join(str(text).split())
    return line if len(line) <= limit else line[: limit - 3] + "..."


def make_row(run: RunSpec, outcome: Mapping[str, Any], columns: Sequence[str]) -> dict[str, str]:
    """The results.csv row of a finished run (``outcome`` from ``execute_run`` or a folder)."""
    metrics = outcome.get("metrics") or {}
    values: dict[str, Any] = {
        "run_id": run.run_id,
        "index": run.index,
        "status": outcome["status"],
        "error": one_line(outcome.get("error") or ""),
        "controller": run.controller,
        "task": run.task,
        "fidelity": run.fidelity,
        "duration": run.duration,
        "seed": run.seed,
        "run_dir": run.folder if outcome["status"] != "error" else "",
        "elapsed": outcome.get("elapsed"),
    }
    values.update(run.params)
    values.update({f"gain.{k}": v for k, v in run.gains.items()})
    values.update({f"task.{k}": v for k, v in run.task_kwargs.items()})
    for key in columns:
        if key not in values and key in metrics:
            values[key] = metrics[key]
    return {key: _cell(values.get(key)) for key in columns}


def format_line(row: Mapping[str, str], columns: Sequence[str]) -> str:
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerow([row.get(key, "") for key in columns])
    return buffer.getvalue()


def fsync_dir(folder: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def atomic_write(path: Path, text: str) -> None:
    """Writes ``text`` to ``path`` through a temporary file, fsync and rename."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", newline="") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    fsync_dir(path.parent)


class ResultsFile:
    """results.csv: read back tolerating a truncated last line; appended one fsync'ed line
    at a time (a single ``write`` on an ``O_APPEND`` descriptor)."""

    def __init__(self, path: Path, columns: Sequence[str]) -> None:
        self.path = path
        self.columns = list(columns)
        self.rows: dict[str, dict[str, str]] = {}
        self.repaired = 0
        self._fd: int | None = None

    def load(self, valid_ids: Iterable[str]) -> None:
        """Reads the existing rows (creating the file with its header if absent)."""
        header = format_line(dict(zip(self.columns, self.columns, strict=True)), self.columns)
        if not self.path.exists():
            atomic_write(self.path, header)
            return
        data = self.path.read_bytes()
        text = data.decode("utf-8", errors="replace")
        lines = text.splitlines(keepends=True)
        if not lines or not lines[0].endswith("\n"):
            raise InvalidRunFolderError(
                f"{self.path}: no header line; remove the file to start over"
            )
        found = next(csv.reader([lines[0]]))
        if found != self.columns:
            raise InvalidRunFolderError(
                f"{self.path}: its columns differ from this sweep's (written by another version?)"
            )
        valid = set(valid_ids)
        kept = [header]
        dropped = 0
        for line in lines[1:]:
            if not line.endswith("\n"):  # a line cut short by a kill: the run is redone
                dropped += 1
                continue
            cells = next(csv.reader([line]), [])
            row = dict(zip(self.columns, cells, strict=False))
            run_id = row.get("run_id", "")
            if (
                len(cells) != len(self.columns)
                or run_id not in valid
                or run_id in self.rows
                or row.get("status") not in STATUSES
            ):
                dropped += 1
                continue
            self.rows[run_id] = row
            kept.append(line)
        if dropped:
            self.repaired = dropped
            atomic_write(self.path, "".join(kept))

    def remove(self, run_ids: Iterable[str]) -> None:
        """Drops rows (to retry their runs), rewriting the file atomically."""
        drop = set(run_ids) & set(self.rows)
        if not drop:
            return
        for run_id in drop:
            del self.rows[run_id]
        lines = [format_line(dict(zip(self.columns, self.columns, strict=True)), self.columns)]
        lines += [format_line(row, self.columns) for row in self.rows.values()]
        atomic_write(self.path, "".join(lines))

    def append(self, row: Mapping[str, str]) -> None:
        """Appends one complete row, durably."""
        if row["run_id"] in self.rows:
            raise RuntimeError(f"results.csv: run {row['run_id']} written twice")
        if self._fd is None:
            self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)
        data = format_line(row, self.columns).encode("utf-8")
        written = os.write(self._fd, data)
        if written != len(data):  # pragma: no cover - regular files write fully
            raise OSError(f"results.csv: short write ({written} of {len(data)} bytes)")
        os.fsync(self._fd)
        self.rows[row["run_id"]] = dict(row)

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def read_results(folder: str | Path) -> tuple[list[str], list[dict[str, str]]]:
    """(columns, rows) of a sweep folder's results.csv, without a truncated last line."""
    path = Path(folder) / RESULTS_FILE
    if not path.is_file():
        raise InvalidRunFolderError(
            f"no {RESULTS_FILE} in {folder} (not a sweep folder?)", argument="folder"
        )
    text = path.read_text(encoding="utf-8", errors="replace")
    lines = text.splitlines(keepends=True)
    if lines and not lines[-1].endswith("\n"):
        lines = lines[:-1]
    reader = csv.reader(lines)
    columns = next(reader, [])
    rows = [
        dict(zip(columns, cells, strict=False)) for cells in reader if len(cells) == len(columns)
    ]
    return columns, rows


def comparable_rows(rows: Iterable[Mapping[str, str]]) -> set[tuple[tuple[str, str], ...]]:
    """The rows as a set, without the wall-time columns (same on any executor)."""
    return {tuple(sorted((k, v) for k, v in row.items() if k not in WALL_COLUMNS)) for row in rows}
