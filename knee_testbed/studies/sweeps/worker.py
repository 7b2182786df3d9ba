"""The worker side of a sweep: one run, executed in a worker process, its folder shipped back as bytes."""

from __future__ import annotations

import os
import shutil
import socket
import tempfile
import time
import traceback
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from knee_testbed.plant.params import KneeParams
from knee_testbed.runs.experiment import run_experiment
from knee_testbed.studies.sweeps.results import one_line
from knee_testbed.studies.sweeps.runs import RunSpec

ERRORS_DIR = "errors"


def execute_run(payload: Mapping[str, Any]) -> dict[str, Any]:
    """Runs one sweep run in a worker; never raises.

    The run folder is written in place when the sweep folder is visible from this worker;
    otherwise (a Dask worker on another machine) in a scratch folder whose files are
    shipped back and then removed.

    Parameters
    ----------
    payload : mapping
        From ``run_payload``: ``run_id``, ``run`` (the run's spec as plain data),
        ``folder``, ``sweep_dir``, ``video``, ``plot`` (absent: no plot.png) and
        ``timeseries`` (the format; absent: CSV).

    Returns
    -------
    dict
        ``run_id``, ``host``, ``status`` (``"ok"``, ``"diverged"`` or ``"error"``),
        ``error`` (one line; empty when ok), ``metrics``, ``elapsed`` (wall time, s);
        ``traceback`` for a run that raised; ``files`` (relative POSIX path -> bytes)
        when the run folder was shipped.
    """
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])
    start = time.perf_counter()
    run = payload["run"]
    sweep_dir = Path(payload["sweep_dir"])
    ship = not sweep_dir.is_dir()
    outcome: dict[str, Any] = {"run_id": payload["run_id"], "host": socket.gethostname()}
    scratch: str | None = None
    try:
        plant = KneeParams().replace(**run["params"])
        nominal = run["controller_params"] == "nominal"
        design = KneeParams().replace(**run["nominal"]) if nominal else None
        if ship:
            scratch = tempfile.mkdtemp(prefix="knee-sweep-")
            out = Path(scratch) / "run"
        else:
            out = sweep_dir / payload["folder"]
        result = run_experiment(
            run["controller"],
            task=run["task"],
            duration=run["duration"],
            fidelity=run["fidelity"],
            params=plant,
            seed=run["seed"],
            gains=run["gains"],
            controller_params=design,
            task_kwargs=run["task_kwargs"],
            out=out,
            video=bool(payload.get("video")),
            plot=bool(payload.get("plot")),
            timeseries=payload.get("timeseries", "csv"),
        )
        metrics = dict(result.metrics)
        outcome["metrics"] = metrics
        if metrics.get("diverged"):
            outcome["status"] = "diverged"
            outcome["error"] = (
                f"diverged at t = {metrics.get('diverged_at')} s: {metrics.get('divergence', '')}"
            )
        else:
            outcome["status"] = "ok"
            outcome["error"] = ""
        if ship:
            outcome["files"] = {
                path.relative_to(out).as_posix(): path.read_bytes()
                for path in sorted(out.rglob("*"))
                if path.is_file()
            }
    except Exception as error:  # a run that raised is a row, not a crashed sweep
        outcome["status"] = "error"
        outcome["error"] = one_line(f"{type(error).__name__}: {error}")
        outcome["traceback"] = traceback.format_exc()
        outcome["metrics"] = {}
    finally:
        if scratch is not None:
            shutil.rmtree(scratch, ignore_errors=True)
    outcome["elapsed"] = time.perf_counter() - start
    return outcome


def run_payload(
    run: RunSpec, sweep_dir: Path, video: bool, plot: bool = False, timeseries: str = "csv"
) -> dict[str, Any]:
    """What ``execute_run`` needs of one run, as plain picklable data.

    Parameters
    ----------
    run : RunSpec
        The run.
    sweep_dir : Path
        The sweep folder (the run's folder is ``sweep_dir / run.folder``).
    video : bool
        Whether the run records its video.
    plot : bool, default False
        Whether the run folder gets its plot.png.
    timeseries : str, default "csv"
        The run's timeseries format (``knee_testbed.runs.timeseries.FORMATS``).

    Returns
    -------
    dict
        ``run_id``, ``run`` (the run's spec without its index), ``folder``, ``sweep_dir``
        (as str), ``video``, ``plot`` and ``timeseries``.
    """
    return {
        "run_id": run.run_id,
        "run": {
            "controller": run.controller,
            "task": run.task,
            "fidelity": run.fidelity,
            "duration": run.duration,
            "seed": run.seed,
            "params": dict(run.params),
            "gains": dict(run.gains),
            "task_kwargs": dict(run.task_kwargs),
            "controller_params": run.controller_params,
            "nominal": dict(run.nominal),
        },
        "folder": run.folder,
        "sweep_dir": str(sweep_dir),
        "video": video,
        "plot": plot,
        "timeseries": timeseries,
    }
