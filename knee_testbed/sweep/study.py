"""A sweep from Python in one call: the spec (a ``SweepSpec``, its options or a TOML file),
its folder checked (``plan_sweep``), an executor chosen and the remaining runs run
(``run_sweep``), with the command that resumes it recorded in sweep.json.

``knee_testbed.sweep.runner.run_sweep`` is the loop underneath, over an executor the
caller made; this module chooses the executor from ``workers``, ``scheduler`` or
``dask_local`` as the ``sweep`` command does.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from knee_testbed.errors import InvalidInputError
from knee_testbed.sweep.expand import DEFAULT_MAX_RUNS
from knee_testbed.sweep.runner import SweepSummary, prepare
from knee_testbed.sweep.runs import RunSpec
from knee_testbed.sweep.spec import SweepSpec


@dataclasses.dataclass(frozen=True)
class SweepPlan:
    """A sweep checked and expanded, nothing written yet.

    Attributes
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
    """

    spec: SweepSpec
    out: Path
    folder: Path
    runs: list[RunSpec]
    columns: list[str]
    resuming: bool
    max_runs: int

    @property
    def command(self) -> str:
        """The ``knee-testbed sweep`` command that resumes this sweep."""
        from knee_testbed.provenance import sweep_command

        return sweep_command(self.spec, self.out, self.max_runs)


def load_spec(spec: SweepSpec | Mapping[str, Any] | str | Path) -> SweepSpec:
    """A validated SweepSpec from a SweepSpec, ``build_spec`` options or a TOML file.

    Parameters
    ----------
    spec : SweepSpec, mapping, str or Path
        The spec itself; the keyword arguments of ``knee_testbed.sweep.spec.build_spec``
        with the axes as ``grid`` (name -> values, as in a TOML file); or a TOML file's path.

    Returns
    -------
    SweepSpec
        The sweep, validated.
    """
    from knee_testbed.sweep.toml_file import read_toml, spec_from_options

    if isinstance(spec, SweepSpec):
        return spec
    options = read_toml(spec) if isinstance(spec, (str, Path)) else dict(spec)
    return spec_from_options(options, dict(options.get("grid", {})))


def plan_sweep(
    spec: SweepSpec | Mapping[str, Any] | str | Path,
    *,
    out: str | Path | None = None,
    max_runs: int = DEFAULT_MAX_RUNS,
) -> SweepPlan:
    """Checks a sweep and its folder and lists its runs; writes nothing.

    Parameters
    ----------
    spec : SweepSpec, mapping, str or Path
        As ``load_spec`` takes it.
    out : str or Path, optional
        The sweep folder (default ``renders/sweep-<spec hash>``).
    max_runs : int
        Refuse a sweep of more runs than this.

    Returns
    -------
    SweepPlan
        The runs and the folder's state.

    Raises
    ------
    InvalidInputError
        On a bad spec or ``max_runs``.
    """
    spec = load_spec(spec)
    if isinstance(max_runs, bool) or not isinstance(max_runs, int) or max_runs < 1:
        raise InvalidInputError(f"must be a positive integer, got {max_runs!r}", "max_runs")
    target = out if out is not None else Path("renders") / f"sweep-{spec.spec_hash}"
    folder, runs, columns, resuming = prepare(spec, target, max_runs)  # refuses an empty out
    return SweepPlan(spec, Path(target), folder, runs, columns, resuming, max_runs)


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
) -> SweepSummary:
    """Runs a sweep's remaining runs into its folder (resuming it when it holds some).

    Parameters
    ----------
    spec : SweepPlan, SweepSpec, mapping, str or Path
        A ``plan_sweep`` result, or a spec as ``load_spec`` takes it.
    out, max_runs
        As ``plan_sweep`` takes them (ignored with a SweepPlan).
    workers : int, optional
        Local worker processes (default: the cores, at most the runs).
    scheduler : str, optional
        A Dask scheduler's address (``tcp://host:port``).
    dask_local : int, optional
        Start a Dask LocalCluster of this many workers.
    connect_timeout : float
        Seconds to reach the scheduler and its workers.
    retry_failed : bool
        Run again the runs that raised or diverged.
    progress : bool
        Show a progress bar.
    on_start : callable, optional
        Called with the plan and the executor's description before the first run.

    Returns
    -------
    SweepSummary
        What was done, and the folder.

    Raises
    ------
    InvalidInputError
        On a bad spec, a worker count below 1 or a timeout that is not positive.
    """
    from knee_testbed.executors import default_workers, make_executor
    from knee_testbed.sweep.runner import run_sweep as run_remaining

    plan = spec if isinstance(spec, SweepPlan) else plan_sweep(spec, out=out, max_runs=max_runs)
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
        )
