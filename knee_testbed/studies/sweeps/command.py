"""The ``knee-testbed sweep`` command that resumes a sweep, from its ``SweepSpec``.

Built from the validated spec, never from ``sys.argv``, with the words a run's and a
comparison's commands use (``knee_testbed.runs.provenance``): the command parses back to
an equal spec, its floats bit for bit.
"""

from __future__ import annotations

import shlex
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from knee_testbed.runs.provenance import assignments
from knee_testbed.studies.sweeps.axes import Axis, clean_float
from knee_testbed.studies.sweeps.expand import DEFAULT_MAX_RUNS
from knee_testbed.studies.sweeps.runner import DEFAULT_TIMESERIES
from knee_testbed.studies.sweeps.spec import SweepSpec


def _axis_text(axis: Axis) -> str:
    """An axis's values as ``--grid`` parses them back to the same values: a range
    ``start:stop:count[:log]`` when the values are one, else the list."""
    if axis.values is None:
        return f"{axis.low!r}:{axis.high!r}" + (":log" if axis.log else "")
    values = list(axis.values)
    if len(values) >= 3:
        start, stop, count = values[0], values[-1], len(values)
        for spacing, suffix in ((np.linspace, ""), (np.geomspace, ":log")):
            if suffix and (start <= 0 or stop <= 0):
                continue
            if [clean_float(v) for v in spacing(start, stop, count)] == values:
                return f"{start!r}:{stop!r}:{count}{suffix}"
    return ",".join(repr(v) for v in values)


def _seeds_text(seeds: Sequence[int]) -> str:
    first, last = seeds[0], seeds[-1]
    if list(seeds) == list(range(first, last + 1)):
        return f"{first}:{last + 1}"  # a bare N would mean seeds 0..N-1
    return ",".join(str(seed) for seed in seeds)


def sweep_command(
    spec: SweepSpec, out: str | Path, max_runs: int, timeseries: str = DEFAULT_TIMESERIES
) -> str:
    """The ``knee-testbed sweep`` command that resumes a sweep into ``out``.

    Parameters
    ----------
    spec : SweepSpec
        The sweep, as validated; the command parses back to an equal spec.
    out : str or Path
        The sweep folder, as given.
    max_runs : int
        The largest sweep the call accepted.
    timeseries : str, default DEFAULT_TIMESERIES
        The runs' timeseries format, named when it is not the default: the command makes
        the same files in a new folder too.

    Returns
    -------
    str
        The command, shell-quoted.
    """
    words = ["knee-testbed", "sweep", "--controllers", ",".join(spec.controllers)]
    words += ["--tasks", ",".join(spec.tasks), "--fidelity", ",".join(spec.fidelities)]
    if spec.duration is not None:
        words += ["--duration", repr(spec.duration)]
    words += ["--seeds", _seeds_text(spec.seeds)]
    words += assignments("--set", spec.params)
    words += assignments("--gain", spec.gains)
    words += assignments("--task-arg", spec.task_kwargs)
    for axis in spec.axes:
        words += ["--grid", f"{axis.name}={_axis_text(axis)}"]
    if spec.sample is not None:
        words += ["--sample", str(spec.sample), "--sample-seed", str(spec.sample_seed)]
    if spec.controller_params != "nominal":
        words += ["--controller-params", spec.controller_params]
    if spec.video:
        words.append("--video")
    if timeseries != DEFAULT_TIMESERIES:
        words += ["--timeseries", timeseries]
    words += ["--out", str(out)]
    if max_runs != DEFAULT_MAX_RUNS:
        words += ["--max-runs", str(max_runs)]
    return shlex.join(words)
