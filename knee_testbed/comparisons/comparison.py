"""Several controllers on one task, side by side: ``compare`` runs them (on a process
pool), judges each by ``knee_testbed.comparisons.verdict`` and, given ``out``, writes the comparison
folder (``knee_testbed.comparisons.folder``), complete or absent:

- ``runs/<controller>/``: a run folder each (``runs/<controller>/seed<N>/`` with seeds);
- ``summary.csv``, ``comparison.png``, ``comparison.mp4`` (a grid, one labelled panel per
  controller, frame-synchronous), ``report.html`` and ``config.json``.

The zero command, the verdicts' baseline, is added when not named. A controller is a
registry name, a ``package.module:name`` reference or a Python policy object
(``knee_testbed.runs.user_controllers``); a comparison holding a policy object runs in this
process, since such an object need not cross to another.
"""

from __future__ import annotations

import dataclasses
import os
import sys
import threading
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from knee_testbed.comparisons.folder import summary_columns, summary_rows, write_comparison_files
from knee_testbed.comparisons.lineup import (
    DEFAULT_MAX_RUNS,
    check_run_count,
    controller_label,
    resolve_controllers,
    split_gains,
)
from knee_testbed.comparisons.spread import spread
from knee_testbed.comparisons.verdict import verdicts
from knee_testbed.errors import InvalidInputError
from knee_testbed.plant.params import KneeParams
from knee_testbed.runs import tables
from knee_testbed.runs.execution import report_progress
from knee_testbed.runs.executors import map_ordered
from knee_testbed.runs.experiment import run_experiment
from knee_testbed.runs.folders import check_out, provenance, staged_folder
from knee_testbed.runs.inputs import make_controller, resolve_run_inputs, validate_seed
from knee_testbed.runs.law_guard import LAW_TIMEOUT_S, check_law_timeout
from knee_testbed.runs.output_paths import output_target, writing
from knee_testbed.runs.progress import progress_bar
from knee_testbed.runs.provenance import compare_command
from knee_testbed.runs.results import Result
from knee_testbed.runs.user_controllers import origin
from knee_testbed.video.settings import VideoSettings

if TYPE_CHECKING:
    import pandas


@dataclasses.dataclass
class Comparison:
    """What ``compare`` ran and judged.

    Parameters
    ----------
    results : list of Result
        One run per controller, of the first seed (the one with plots and videos).
    verdicts : dict of str to tuple of str
        Controller -> (verdict, the numbers behind it), by ``knee_testbed.comparisons.verdict``.
    runs : list of Result
        Every run, each controller's seeds in order.
    spread : dict or None
        With several seeds, controller -> {"runs", "diverged", metric: (mean, std)}
        (``knee_testbed.comparisons.spread.spread``); None with one seed.
    config : dict of str to object
        The comparison's config.json.
    path : Path or None, default None
        The comparison folder, when ``out`` was given.
    """

    results: list[Result]
    verdicts: dict[str, tuple[str, str]]
    runs: list[Result]
    spread: dict[str, dict[str, Any]] | None
    config: dict[str, Any]
    path: Path | None = None

    @property
    def controllers(self) -> list[str]:
        """The compared controllers' names, in order."""
        return [result.controller for result in self.results]

    def rows(self) -> list[dict[str, Any]]:
        """The rows of summary.csv: controller, verdict, reason and every metric, each
        column named with its unit (``rms_error_deg``, ``mean_abs_u_V``).

        Returns
        -------
        list of dict
            One row per controller (``results``), its columns in order, the values in the
            units the names give (``knee_testbed.comparisons.folder.summary_rows``).
        """

        return summary_rows(self.results, self.verdicts)

    def to_dataframe(self) -> pandas.DataFrame:
        """summary.csv as a pandas DataFrame (pandas: the ``[analysis]`` extra).

        Returns
        -------
        pandas.DataFrame
            ``rows()`` indexed by ``controller``: the verdict, its reason and every
            metric, each column named with its unit, which ``attrs["units"]`` also maps
            (``{"rms_error_deg": "deg", ...}``); ``pandas.read_csv(summary.csv,
            index_col="controller")`` reads the same table.

        Raises
        ------
        knee_testbed.runs.tables.MissingExtraError
            If pandas is not installed (one line: ``pip install 'knee-testbed[analysis]'``).

        Examples
        --------
        >>> import knee_testbed
        >>> frame = knee_testbed.compare("pid", duration=1.0, video=False).to_dataframe()  # doctest: +SKIP
        >>> frame.loc["pid", "verdict"], f'{frame.loc["pid", "rms_error_deg"]:.2f} deg'  # doctest: +SKIP
        ('works', '0.45 deg')
        """

        pd = tables.require("pandas", "to_dataframe()")
        frame = pd.DataFrame(summary_rows(self.results, self.verdicts)).set_index("controller")
        columns = summary_columns(self.results)
        for shown in columns:
            if shown.key != "diverged":  # numbers, NaN where undefined (an empty CSV cell)
                frame[shown.name] = pd.to_numeric(frame[shown.name])
        frame.attrs["units"] = {c.name: c.unit for c in columns if c.unit}
        return frame


def default_jobs(n_runs: int) -> int:
    """Parallel runs by default: the cores, at most 2, at most the runs.

    Parameters
    ----------
    n_runs : int
        The runs to make.

    Returns
    -------
    int
        ``min(2, cores, n_runs)``, at least 1.
    """
    return max(1, min(2, os.cpu_count() or 1, n_runs))


def _run_one(kwargs: dict[str, Any]) -> Result:
    """One run of the comparison (in a pool worker: its own process, its own GL context),
    reporting its simulated time every simulated second."""

    label = f"{controller_label(kwargs['controller'])}/{kwargs['seed']}"
    return run_experiment(**kwargs, on_progress=lambda t: report_progress((label, t)))


def run_all(jobs: list[dict[str, Any]], n_jobs: int, progress: bool) -> list[Result]:
    """Runs the experiments (on the testbed's process pool when n_jobs > 1), in input order.

    Parameters
    ----------
    jobs : list of dict
        The keyword arguments of each ``run_experiment`` call (each with ``controller``,
        ``seed`` and ``duration``).
    n_jobs : int
        Processes of the pool; at most 1 runs them in this process.
    progress : bool
        Show one progress bar of the simulated seconds done over all runs.

    Returns
    -------
    list of Result
        One per job, in the order of ``jobs``.

    Raises
    ------
    Exception
        The first error a run raised (``KneeTestbedError`` for its bad input).
    """

    total = round(sum(job["duration"] for job in jobs), 3)
    reached: dict[str, float] = {}
    finished: list[str] = []
    lock = threading.Lock()
    with progress_bar(total, "runs", "simulated s", enabled=progress) as bar:

        def advance(message: tuple[str, float]) -> None:
            label, t = message
            with lock:  # the pool's messages come on a thread of their own
                if t <= reached.get(label, 0.0):
                    return
                note = f"{len(finished)}/{len(jobs)} runs done, {label} at {t:.0f} s"
                bar.set_postfix_str(note, refresh=False)  # shown by the update
                bar.update(round(t - reached.get(label, 0.0), 3))
                reached[label] = t

        def done(index: int, _: Any) -> None:
            job = jobs[index]
            label = f"{controller_label(job['controller'])}/{job['seed']}"
            with lock:
                finished.append(label)
                bar.set_postfix_str(f"{len(finished)}/{len(jobs)} runs done", refresh=False)
            advance((label, float(job["duration"])))

        def label(index: int) -> str:
            job = jobs[index]
            return f"controller {controller_label(job['controller'])!r} (seed {job['seed']})"

        return map_ordered(
            _run_one,
            jobs,
            n_jobs,
            done=done,
            progress=advance if progress else None,
            label=label,
        )


def compare(
    controllers: Any = "all",
    task: str = "track_sine",
    *,
    seeds: int = 1,
    seed: int = 0,
    duration: float | None = None,
    fidelity: str = "full",
    params: KneeParams | Mapping[str, Any] | None = None,
    gains: Mapping[str, float] | None = None,
    task_kwargs: Mapping[str, Any] | None = None,
    video: bool | VideoSettings = True,
    timeseries: str = "csv",
    run_plots: bool = False,
    out: str | Path | None = None,
    jobs: int | None = None,
    progress: bool = False,
    max_runs: int = DEFAULT_MAX_RUNS,
    law_timeout: float | None = LAW_TIMEOUT_S,
) -> Comparison:
    """Runs ``controllers`` on ``task``, judges them and, given ``out``, writes the folder.

    Parameters
    ----------
    controllers : str or sequence
        ``"a,b"``, ``"all"``, or a sequence of registry names, ``package.module:name``
        references and policy objects (callables from a ``TimeStep`` to an action); the
        zero command is added when not named.
    task : str
        One of ``knee_testbed.TASKS``.
    seeds : int
        Runs per controller, with seeds ``seed`` ... ``seed + seeds - 1``: the verdicts are
        on the mean; plots and videos are of the first seed.
    seed : int
        The first seed.
    duration : float, optional
        Simulated seconds (default: the task's).
    fidelity : str
        One of ``knee_testbed.FIDELITIES``.
    params : KneeParams or mapping, optional
        The plant's parameters, or overrides of the defaults.
    gains : mapping, optional
        ``gain`` for every compared controller that has it, ``controller.gain`` for one.
    task_kwargs : mapping, optional
        The task's keyword arguments.
    video : bool or VideoSettings
        Each run's video and the grid video (only with ``out``).
    timeseries : str
        ``"csv"``, ``"npz"`` or ``"parquet"``: the runs' timeseries files.
    run_plots : bool, default False
        Each run folder gets its plot.png (only with ``out``; every seed's), embedded in
        the report: 0.32 CPU s a 20 s run (3.8 s for the 12 runs of every law, which cost
        10.2 CPU s without them). ``knee-testbed report`` draws them afterwards without
        simulating.
    out : str or Path, optional
        The comparison folder; without it nothing is written.
    jobs : int, optional
        Parallel runs (default ``default_jobs``); 1 with a policy object (said in one
        line on stderr), which need not cross to another process.
    progress : bool
        Show progress bars.
    max_runs : int, default DEFAULT_MAX_RUNS
        Runs at most (controllers x seeds, counted before anything is built).
    law_timeout : float or None, default ``law_guard.LAW_TIMEOUT_S`` (60 s)
        Seconds a controller may take for one step (``run_experiment``'s).

    Returns
    -------
    Comparison
        The runs, their verdicts and summary rows, the config, and the folder.

    Raises
    ------
    InvalidInputError
        On bad input, before anything is run or written; more runs than ``max_runs``
        (``argument="max_runs"``); a ``run_plots`` that is not a bool.
    UnsafeOutputError
        When ``out`` is not a folder the testbed may replace.
    OutputWriteError
        If the file system holding ``out`` is full (nothing is replaced).
    ControllerError
        If a controller raises, exits, returns something that is not a command or does
        not return within ``law_timeout``, in any run (naming it).
    knee_testbed.runs.tables.MissingExtraError
        If ``timeseries="parquet"`` and pyarrow is not installed, before anything is run.

    Examples
    --------
    Two laws and the zero command (added), one short run each, not written (the
    simulations are skipped when the examples are tested):

    >>> import knee_testbed
    >>> comparison = knee_testbed.compare("pid,robust", duration=1.0)  # doctest: +SKIP
    >>> comparison.controllers  # doctest: +SKIP
    ['pid', 'robust', 'zero']
    >>> for name, (verdict, reason) in comparison.verdicts.items():  # doctest: +SKIP
    ...     print(f"{name:<7} {verdict}: {reason}")
    pid     works: RMS 0.45 deg within the 3.00 deg limit: 10 % of the task's 30 deg peak
    robust  works: RMS 0.65 deg within the 3.00 deg limit: 10 % of the task's 30 deg peak
    zero    baseline: RMS 1.81 deg: the 0 V run; 90 % of it is the laws' 1.63 deg limit

    Two seeds each, written as a comparison folder without videos:

    >>> comparison = knee_testbed.compare(  # doctest: +SKIP
    ...     ["pid", "zero"], duration=1.0, seeds=2, out="renders/pid-vs-zero", video=False
    ... )
    >>> len(comparison.runs), comparison.spread["pid"]["runs"]  # doctest: +SKIP
    (4, 2)
    >>> print(*sorted(p.name for p in comparison.path.iterdir()))  # doctest: +SKIP
    comparison.png config.json manifest.json report.html runs summary.csv summary_seeds.csv
    """

    # Every input is checked here, before any process is spawned or any file written.
    chosen = resolve_controllers(controllers)
    names = [controller_label(c) for c in chosen]
    inputs = resolve_run_inputs(
        task,
        task_kwargs=task_kwargs,
        fidelity=fidelity,
        timeseries=timeseries,
        params=params,
        duration=duration,
        seed=seed,
        video=video,
        writes=out is not None,
    )
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise InvalidInputError(f"expected a positive number of seeds, got {seeds!r}", "seeds")
    check_run_count(len(names) * seeds, max_runs, f"{len(names)} controllers x {seeds} seed(s)")
    seed_list = [validate_seed(inputs.seed + k, "seeds") for k in range(seeds)]
    law_timeout = check_law_timeout(law_timeout)
    if not isinstance(run_plots, bool):
        raise InvalidInputError(f"expected true or false, got {run_plots!r}", "run_plots")
    per_gains = split_gains(dict(gains or {}), chosen)
    for item, name in zip(chosen, names, strict=True):
        make_controller(item, inputs.plant, per_gains[name])
    n_jobs = _worker_count(jobs, chosen, len(names))
    target = check_out(output_target(out)) if out is not None else None
    plan = _Plan(
        chosen=chosen,
        names=names,
        seed_list=seed_list,
        gains=per_gains,
        n_jobs=n_jobs,
        progress=progress,
        panel=_panel(inputs.video, len(names)),
        config=_comparison_config(
            task, inputs, names, seed_list, per_gains, chosen, (timeseries, run_plots)
        ),
        run_arguments=dict(
            task=task,
            duration=inputs.duration,
            fidelity=inputs.fidelity.name,
            params=inputs.plant,
            timeseries=timeseries,
            plot=run_plots,
            task_kwargs=inputs.task_kwargs,
            law_timeout=law_timeout,
        ),
    )
    if target is None:
        return plan.run_and_judge(None)
    return _write_comparison(plan, target)


@dataclasses.dataclass
class _Plan:
    """A checked comparison: its laws, seeds, the arguments every run shares, its config."""

    chosen: list[Any]
    names: list[str]
    seed_list: list[int]
    gains: dict[str, dict[str, float]]
    n_jobs: int
    progress: bool
    panel: VideoSettings | None
    config: dict[str, Any]
    run_arguments: dict[str, Any]

    @property
    def seed(self) -> int:
        """The first seed: its runs are the ones with plots and videos."""
        return self.seed_list[0]

    def job(self, item: Any, name: str, run_seed: int, runs_dir: Path | None) -> dict[str, Any]:
        """One run's ``run_experiment`` keywords (a video for the first seed's runs only)."""
        run_out = None
        if runs_dir is not None:
            several = len(self.seed_list) > 1
            run_out = runs_dir / name / f"seed{run_seed}" if several else runs_dir / name
        return dict(
            controller=item,
            seed=run_seed,
            gains=self.gains[name],
            out=run_out,
            video=self.panel if run_seed == self.seed and self.panel else False,
            **self.run_arguments,
        )

    def run_and_judge(self, runs_dir: Path | None) -> Comparison:
        """Every run, on the workers, then the verdicts and the spread across seeds."""
        if runs_dir is not None and len(self.seed_list) > 1:  # before the runs race
            for name in self.names:
                (runs_dir / name).mkdir()
        work = [
            self.job(c, n, s, runs_dir)
            for c, n in zip(self.chosen, self.names, strict=True)
            for s in self.seed_list
        ]
        every_run = run_all(work, min(self.n_jobs, len(work)), self.progress)
        results = [r for r in every_run if r.config["seed"] == self.seed]  # plots and videos
        across = spread(every_run) if len(self.seed_list) > 1 else None
        return Comparison(results, verdicts(results, across), every_run, across, self.config)


def _worker_count(jobs: int | None, chosen: list[Any], n_laws: int) -> int:
    """The runs' worker processes: ``jobs`` checked, or the default; one for a Python object."""
    n_jobs = jobs if jobs is not None else default_jobs(n_laws)
    if isinstance(n_jobs, bool) or not isinstance(n_jobs, int) or n_jobs < 1:
        raise InvalidInputError(f"must be an integer of at least 1, got {jobs!r}", "jobs")
    objects = [c for c in chosen if not isinstance(c, str)]
    if objects and n_jobs > 1:  # an object need not cross to another process
        shown = ", ".join(controller_label(c) for c in objects)
        print(
            f"compare: {shown} is a Python object, so the runs go one after another in this"
            " process; give it as package.module:name to run them on workers",
            file=sys.stderr,
        )
        n_jobs = 1
    return n_jobs


def _panel(settings: VideoSettings | None, n_laws: int) -> VideoSettings | None:
    """Each run's video settings, sized for its panel of the comparison's grid."""
    if not settings:
        return None
    # Late: the grid's layout is needed only when there are videos to lay out.
    from knee_testbed.video.grid import panel_settings

    return panel_settings(settings, n_laws)


def _comparison_config(
    task: str,
    inputs: Any,
    names: list[str],
    seed_list: list[int],
    per_gains: dict[str, dict[str, float]],
    chosen: list[Any],
    files: tuple[str, bool],
) -> dict[str, Any]:
    """config.json of the comparison: what ran, and the command that repeats it (``files``:
    the runs' timeseries format and whether they draw their plots)."""
    settings = inputs.video
    timeseries, run_plots = files
    config: dict[str, Any] = {
        **provenance("compare"),
        "controllers": names,
        "task": task,
        "duration": inputs.duration,
        "fidelity": inputs.fidelity.name,
        "seed": inputs.seed,
        "seeds": seed_list,
        "params": dataclasses.asdict(inputs.plant),
        "gain_overrides": {name: g for name, g in per_gains.items() if g},
        "video": settings.to_dict() if settings else None,
    }
    objects = [c for c in chosen if not isinstance(c, str)]
    if objects:  # a Python object: no command line can rebuild it
        origins = ", ".join(origin(c) for c in objects)
        config["command"] = None
        config["rerun"] = (
            f"the comparison used the Python policies {origins}; repeat it with"
            " knee_testbed.compare(...) given the same policies"
        )
        return config
    config["command"] = compare_command(
        controllers=names,
        task=task,
        duration=inputs.duration,
        fidelity=inputs.fidelity.name,
        seed=inputs.seed,
        seeds=len(seed_list),
        params=inputs.plant,
        gains=per_gains,
        task_kwargs=inputs.task_kwargs,
        video=settings,
        timeseries=timeseries,
        run_plots=run_plots,
    )
    return config


def _write_comparison(plan: _Plan, target: Path) -> Comparison:
    """The runs into a staging folder, the comparison's files beside them, then the folder
    in place of ``target`` (one checked step)."""
    with writing(target), staged_folder(target) as staging:
        (staging / "runs").mkdir()
        comparison = plan.run_and_judge(staging / "runs")
        plan.config["runs"] = {
            r.controller: r.path.relative_to(staging).as_posix() for r in comparison.results
        }
        write_comparison_files(
            staging,
            comparison.results,
            comparison.verdicts,
            plan.config,
            spread=comparison.spread,
            video=plan.panel is not None,
            progress=plan.progress,
        )
    for result in comparison.runs:
        result.path = target / result.path.relative_to(staging)
    comparison.path = target
    return comparison
