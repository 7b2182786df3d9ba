"""A sweep from Python in one call: the spec (a ``SweepSpec``, its options or a TOML file),
its folder checked (``plan_sweep``), an executor chosen and the remaining runs run
(``run_sweep``), with the command that resumes it recorded in sweep.json.

``knee_testbed.studies.sweeps.runner.run_remaining`` is the loop underneath, over an executor the
caller made; this module chooses the executor from ``workers``, ``scheduler`` or
``dask_local`` as the ``sweep`` command does.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from knee_testbed.errors import InvalidInputError
from knee_testbed.runs.execution import default_workers
from knee_testbed.runs.executors import make_executor
from knee_testbed.studies.sweeps.command import sweep_command
from knee_testbed.studies.sweeps.expand import DEFAULT_MAX_RUNS
from knee_testbed.studies.sweeps.runner import (
    DEFAULT_TIMESERIES,
    SweepSummary,
    prepare,
    run_remaining,
    sweep_timeseries,
)
from knee_testbed.studies.sweeps.runs import RunSpec
from knee_testbed.studies.sweeps.spec import SweepSpec
from knee_testbed.studies.sweeps.toml_file import read_toml, spec_from_options


@dataclasses.dataclass(frozen=True)
class SweepPlan:
    """A sweep checked and expanded, nothing written yet (made by ``plan_sweep``).

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    out : Path
        The sweep folder as given (default ``renders/sweep-<spec hash>``).
    folder : Path
        The same, absolute.
    runs : list of RunSpec
        Every run, in order.
    columns : list of str
        results.csv's columns.
    resuming : bool
        Whether ``folder`` already holds this sweep.
    max_runs : int
        The largest sweep accepted.
    timeseries : str, default DEFAULT_TIMESERIES
        The runs' timeseries format (``runner.sweep_timeseries``).
    """

    spec: SweepSpec
    out: Path
    folder: Path
    runs: list[RunSpec]
    columns: list[str]
    resuming: bool
    max_runs: int
    timeseries: str = DEFAULT_TIMESERIES

    @property
    def command(self) -> str:
        """The ``knee-testbed sweep`` command that resumes this sweep."""

        return sweep_command(self.spec, self.out, self.max_runs, self.timeseries)


def load_spec(spec: SweepSpec | Mapping[str, Any] | str | Path) -> SweepSpec:
    """A validated SweepSpec from a SweepSpec, ``sweep_spec`` options or a TOML file.

    Parameters
    ----------
    spec : SweepSpec, mapping, str or Path
        The spec itself; the keyword arguments of ``knee_testbed.studies.sweeps.spec.sweep_spec``
        with the axes as ``grid`` (name -> values, as in a TOML file); or a TOML file's path.

    Returns
    -------
    SweepSpec
        The sweep, validated.

    Raises
    ------
    InvalidInputError
        If the TOML file cannot be read or has an unknown key, or an option or axis is
        invalid (naming it, e.g. ``grid["leg_length"]``).
    """

    return _read_spec(spec)[0]


def _read_spec(spec: SweepSpec | Mapping[str, Any] | str | Path) -> tuple[SweepSpec, str | None]:
    """``load_spec``'s spec, and the runs' timeseries format its options or file name (or None)."""
    if isinstance(spec, SweepSpec):
        return spec, None
    options = read_toml(spec) if isinstance(spec, (str, Path)) else dict(spec)
    return spec_from_options(options, dict(options.get("grid", {}))), options.get("timeseries")


def plan_sweep(
    spec: SweepSpec | Mapping[str, Any] | str | Path,
    *,
    out: str | Path | None = None,
    max_runs: int = DEFAULT_MAX_RUNS,
    timeseries: str | None = None,
) -> SweepPlan:
    """Checks a sweep and its folder and lists its runs; writes nothing.

    Parameters
    ----------
    spec : SweepSpec, mapping, str or Path
        As ``load_spec`` takes it; the options or TOML file may name ``timeseries``.
    out : str or Path, optional
        The sweep folder (default ``renders/sweep-<spec hash>``).
    max_runs : int, default DEFAULT_MAX_RUNS
        Refuse a sweep of more runs than this.
    timeseries : {"csv", "npz", "parquet"}, optional
        The runs' timeseries files (overriding the spec's options or file). Default: npz
        for a new sweep (``runner.DEFAULT_TIMESERIES``), the format it started with for a
        resumed one (CSV for a sweep.json that names none).

    Returns
    -------
    SweepPlan
        The runs and the folder's state.

    Raises
    ------
    InvalidInputError
        On a bad spec, a ``max_runs`` that is not a positive integer, a sweep of more
        runs than ``max_runs``, a run whose values are refused, or a ``timeseries`` that
        is not a format or not the resumed sweep's (``argument="timeseries"``).
    UnsafeOutputError
        If ``out`` is empty, a file, or a folder holding another sweep or other files.
    knee_testbed.runs.tables.MissingExtraError
        If the format is ``"parquet"`` and pyarrow is not installed.

    Examples
    --------
    Four mesh gaps (deg) and two seeds: eight runs, checked (their models and controllers
    built) but not run.

    >>> import pathlib, tempfile
    >>> from knee_testbed.studies.sweeps.study import plan_sweep
    >>> scratch = tempfile.TemporaryDirectory()
    >>> plan = plan_sweep(
    ...     {"controllers": "pid", "grid": {"mesh_gap_deg": "1.5:3.0:4"}, "seeds": 2},
    ...     out=pathlib.Path(scratch.name) / "sweep",
    ... )
    >>> len(plan.runs), plan.resuming
    (8, False)
    >>> print(plan.runs[0].describe())
    run 0 (pid, track_sine, full, seed 0, mesh_gap_deg=1.5)
    >>> print(plan.runs[-1].describe())
    run 7 (pid, track_sine, full, seed 1, mesh_gap_deg=3)
    >>> print(plan.command)  # doctest: +ELLIPSIS
    knee-testbed sweep --controllers pid ... --seeds 0:2 --grid mesh_gap_deg=1.5:3.0:4 --out .../sweep
    >>> scratch.cleanup()
    """
    spec, named = _read_spec(spec)
    if isinstance(max_runs, bool) or not isinstance(max_runs, int) or max_runs < 1:
        raise InvalidInputError(f"must be a positive integer, got {max_runs!r}", "max_runs")
    target = out if out is not None else Path("renders") / f"sweep-{spec.spec_hash}"
    folder, runs, columns, resuming = prepare(spec, target, max_runs)  # refuses an empty out
    chosen = sweep_timeseries(folder, resuming, timeseries if timeseries is not None else named)
    return SweepPlan(spec, Path(target), folder, runs, columns, resuming, max_runs, chosen)


def run_sweep(
    spec: SweepPlan | SweepSpec | Mapping[str, Any] | str | Path,
    *,
    out: str | Path | None = None,
    max_runs: int = DEFAULT_MAX_RUNS,
    workers: int | None = None,
    scheduler: str | None = None,
    dask_local: int | None = None,
    connect_timeout: float = 5.0,
    retry_failed: bool = False,
    progress: bool = False,
    on_start: Callable[[SweepPlan, str], None] | None = None,
    run_plots: bool = False,
    timeseries: str | None = None,
) -> SweepSummary:
    """Runs a sweep's remaining runs into its folder (resuming it when it holds some).

    Parameters
    ----------
    spec : SweepPlan, SweepSpec, mapping, str or Path
        A ``plan_sweep`` result, or a spec as ``load_spec`` takes it.
    out : str or Path, optional
        The sweep folder, as ``plan_sweep`` takes it (ignored with a SweepPlan).
    max_runs : int, default DEFAULT_MAX_RUNS
        As ``plan_sweep`` takes it (ignored with a SweepPlan).
    workers : int, optional
        Local worker processes (default: the cores, at most the runs).
    scheduler : str, optional
        A Dask scheduler's address (``tcp://host:port``).
    dask_local : int, optional
        Start a local Dask cluster of this many worker processes.
    connect_timeout : float, default 5.0
        Seconds to reach the scheduler and its workers.
    retry_failed : bool, default False
        Run again the runs that raised or diverged.
    progress : bool, default False
        Show a progress bar.
    on_start : callable, optional
        Called with the plan and the executor's description before the first run.
    run_plots : bool, default False
        Each run folder gets its plot.png, as ``knee-testbed run`` writes it (the
        sweep's report draws its own plots without them).
    timeseries : {"csv", "npz", "parquet"}, optional
        The runs' timeseries files, as ``plan_sweep`` takes it (ignored with a
        SweepPlan): npz for a new sweep, a resumed one's own format by default.

    Returns
    -------
    SweepSummary
        What was done, and the folder.

    Raises
    ------
    InvalidInputError
        On a bad spec, a worker count below 1, a timeout that is not positive, more than
        one of ``workers``, ``scheduler`` and ``dask_local``, a scheduler that cannot
        be reached or has no workers, or as ``plan_sweep`` (a ``timeseries`` refused).
    UnsafeOutputError
        If the folder holds another sweep or other files, cannot be written, or another
        sweep is running in it.
    InvalidRunFolderError
        If the folder's results.csv has no header or another sweep's columns.
    KneeTestbedError
        If Dask is asked for and not installed, or its workers cannot import
        knee_testbed.

    Examples
    --------
    Two mesh gaps (deg), one second each, on one local worker; the same call again
    finds both runs done and runs nothing.

    >>> from knee_testbed.studies.sweeps.study import run_sweep
    >>> spec = {"controllers": "pid", "grid": {"mesh_gap_deg": "1.5,3.0"}, "duration": 1.0}
    >>> summary = run_sweep(spec, out="sweep-gap", workers=1)  # doctest: +SKIP
    >>> print(summary.line())  # doctest: +SKIP
    2 of 2 runs done (2 ok, 0 diverged, 0 error); ran 2 now in 6.1 s
    >>> print(run_sweep(spec, out="sweep-gap", workers=1).line())  # doctest: +SKIP
    2 of 2 runs done (2 ok, 0 diverged, 0 error); ran 0 now in 0.0 s
    """

    plan = (
        spec
        if isinstance(spec, SweepPlan)
        else plan_sweep(spec, out=out, max_runs=max_runs, timeseries=timeseries)
    )
    for name, value in (("workers", workers), ("dask_local", dask_local)):
        if value is not None and (
            isinstance(value, bool) or not isinstance(value, int) or value < 1
        ):
            raise InvalidInputError(f"must be an integer of at least 1, got {value!r}", name)
    if not connect_timeout > 0:
        raise InvalidInputError(f"must be positive, got {connect_timeout!r}", "connect_timeout")
    if workers is None and scheduler is None and dask_local is None:
        workers = max(1, min(default_workers(), len(plan.runs)))
    with make_executor(
        workers=workers, scheduler=scheduler, dask_local=dask_local, timeout=connect_timeout
    ) as executor:
        if on_start is not None:
            on_start(plan, executor.description)
        return run_remaining(
            plan.spec,
            plan.folder,
            executor,
            retry_failed=retry_failed,
            progress=progress,
            command=plan.command,
            prepared=(plan.folder, plan.runs, plan.columns, plan.resuming),
            run_plots=run_plots,
            timeseries=plan.timeseries,
        )
