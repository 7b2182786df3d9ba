"""A sweep spec from a TOML file, or from the command line's options."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import controllers
from knee_testbed.errors import InvalidInputError
from knee_testbed.runs.safe_read import check_depth, check_schema, read_text
from knee_testbed.runs.schemas import SweepToml
from knee_testbed.studies.sweeps.axes import axis_length, parse_axis, resolve_name
from knee_testbed.studies.sweeps.spec import SweepSpec, sweep_spec


def read_toml(path: str | Path) -> dict[str, Any]:
    """A TOML sweep file as keyword arguments of ``sweep_spec`` (axes unparsed).

    Parameters
    ----------
    path : str or Path
        The TOML file (UTF-8).

    Returns
    -------
    dict
        ``sweep_spec``'s keyword arguments (``set`` as ``params``, ``controller`` and
        ``task`` as the plural names, ``[sample]``'s ``n`` and ``seed`` as ``sample`` and
        ``sample_seed``) plus ``grid``: swept name -> value spec, with ``[grid.gain]``,
        ``[grid.CONTROLLER]`` and ``[grid_gain]`` tables flattened to dotted names, for
        ``spec_from_options``; and ``timeseries``, the runs' format, when the file names it.

    Raises
    ------
    InvalidInputError
        If the file is not a regular file, cannot be read, is not UTF-8, is nested too
        deep or not valid TOML, or does not match ``knee_testbed.runs.schemas.SweepToml`` (an
        unknown key, a value of the wrong type: ``grid = 5``), naming the key.
    """
    import tomllib

    path = Path(path)
    text = read_text(path, error=InvalidInputError)
    check_depth(text, path, toml=True, error=InvalidInputError)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise InvalidInputError(f"{path}: not valid TOML: {error}") from None
    check_schema(data, path, SweepToml, error=InvalidInputError)
    out: dict[str, Any] = {}
    for key, target in (
        ("controllers", "controllers"),
        ("controller", "controllers"),
        ("tasks", "tasks"),
        ("task", "tasks"),
        ("fidelity", "fidelities"),
        ("fidelities", "fidelities"),
    ):
        if key in data:
            out[target] = data[key]
    for key in ("duration", "seeds", "controller_params", "video", "timeseries"):
        if key in data:
            out[key] = data[key]
    for key, target in (("set", "params"), ("gains", "gains"), ("task_kwargs", "task_kwargs")):
        if key in data:
            out[target] = dict(data[key])
    grid: dict[str, Any] = {}
    raw_grid = dict(data.get("grid", {}))
    for name, value in raw_grid.items():
        if name in ("gain", "task") and isinstance(value, Mapping) and not _is_range(value):
            for sub, sub_value in value.items():  # [grid.gain] kp = "..."
                grid[f"{name}.{sub}"] = sub_value
        elif name in _registry_names() and isinstance(value, Mapping) and not _is_range(value):
            for sub, sub_value in value.items():  # [grid.pid] kp = "..."
                grid[f"{name}.{sub}"] = sub_value
        else:
            grid[name] = value
    for key in ("grid_gain", "grid-gain"):
        for name, value in dict(data.get(key, {})).items():
            grid[name if "." in name else f"gain.{name}"] = value
    out["grid"] = grid
    sample = data.get("sample")
    if sample is not None:
        if isinstance(sample, Mapping):
            out["sample"] = sample.get("n")
            out["sample_seed"] = sample.get("seed", 0)
        else:
            out["sample"] = sample
    return out


def _is_range(value: Mapping[str, Any]) -> bool:
    return "start" in value or "stop" in value


def _registry_names() -> tuple[str, ...]:

    return tuple(controllers.REGISTRY)


def least_runs(grid: Mapping[str, Any]) -> int:
    """A lower bound of a grid sweep's run count, from its axes' lengths alone.

    Every run takes a value of each parameter axis, and every other axis (a gain's, a
    task argument's) applies to some controller or task: the product of the parameter
    axes' lengths times the longest other axis. No axis's values are made.

    Parameters
    ----------
    grid : mapping
        Swept name -> its values (``parse_axis``'s value specs).

    Returns
    -------
    int
        The bound; axes whose length cannot be read (refused later by ``parse_axis``)
        count as 1.

    Raises
    ------
    InvalidInputError
        If a swept name is unknown (``argument='grid["NAME"]'``).
    """
    params, longest = 1, 1
    for name, value in grid.items():
        length = axis_length(value) or 1
        if resolve_name(name)[0] == "param":
            params *= length
        else:
            longest = max(longest, length)
    return params * longest


def spec_from_options(
    options: Mapping[str, Any], grid: Mapping[str, Any], max_runs: int | None = None
) -> SweepSpec:
    """A SweepSpec from ``sweep_spec`` keyword arguments plus ``grid`` (name -> value spec).

    Parameters
    ----------
    options : mapping
        Keyword arguments of ``sweep_spec``; a ``"grid"`` key among them is ignored, and so
        is ``"timeseries"`` (how the runs are stored is not part of which runs they are:
        ``plan_sweep`` takes it).
    grid : mapping
        Swept name -> its values (``parse_axis``).
    max_runs : int, optional
        A grid whose axes' lengths alone make more runs than this (``least_runs``) is
        refused at once, before any axis's values are made.

    Returns
    -------
    SweepSpec
        The validated spec.

    Raises
    ------
    InvalidInputError
        Naming the argument, or its item (``grid["leg_length"]``), that is invalid; a
        grid of more than ``max_runs`` runs (``argument="max_runs"``).
    """
    sample = options.get("sample")
    if sample is None and max_runs is not None:
        least = least_runs(grid)
        if least > max_runs:
            raise InvalidInputError(
                f"the grid's axes alone make at least {least} runs, more than {max_runs};"
                " raise max_runs to run them all, or sweep fewer points",
                argument="max_runs",
            )
    axes = [parse_axis(name, value, sample=sample is not None) for name, value in grid.items()]
    spec_options = {k: v for k, v in options.items() if k not in ("grid", "timeseries")}
    return sweep_spec(**spec_options, axes=axes)
