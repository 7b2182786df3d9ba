"""A sweep spec from a TOML file, or from the command line's options."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from knee_testbed.errors import InvalidInputError
from knee_testbed.sweep.axes import parse_axis
from knee_testbed.sweep.spec import SweepSpec, build_spec

_TOML_KEYS = {
    "controllers",
    "controller",
    "tasks",
    "task",
    "fidelity",
    "fidelities",
    "duration",
    "seeds",
    "set",
    "gains",
    "task_kwargs",
    "grid",
    "grid_gain",
    "grid-gain",
    "sample",
    "controller_params",
    "video",
}


def read_toml(path: str | Path) -> dict[str, Any]:
    """A TOML sweep file as keyword arguments of ``build_spec`` (axes unparsed).

    Parameters
    ----------
    path : str or Path
        The TOML file (UTF-8).

    Returns
    -------
    dict
        ``build_spec``'s keyword arguments (``set`` as ``params``, ``controller`` and
        ``task`` as the plural names, ``[sample]``'s ``n`` and ``seed`` as ``sample`` and
        ``sample_seed``) plus ``grid``: swept name -> value spec, with ``[grid.gain]``,
        ``[grid.CONTROLLER]`` and ``[grid_gain]`` tables flattened to dotted names, for
        ``spec_from_options``.

    Raises
    ------
    InvalidInputError
        If the file cannot be read, is not UTF-8 or not valid TOML, has an unknown key,
        or ``[set]``, ``[gains]`` or ``[task_kwargs]`` is not a table.
    """
    import tomllib

    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError as error:
        raise InvalidInputError(
            f"{path}: not UTF-8 text (byte 0x{error.object[error.start]:02x} at offset"
            f" {error.start}); TOML files are UTF-8"
        ) from None
    except OSError as error:
        raise InvalidInputError(f"{path}: cannot read: {error.strerror or error}") from None
    except tomllib.TOMLDecodeError as error:
        raise InvalidInputError(f"{path}: not valid TOML: {error}") from None
    unknown = sorted(set(data) - _TOML_KEYS)
    if unknown:
        raise InvalidInputError(f"{path}: unknown key {unknown[0]!r}")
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
    for key in ("duration", "seeds", "controller_params", "video"):
        if key in data:
            out[key] = data[key]
    for key, target in (("set", "params"), ("gains", "gains"), ("task_kwargs", "task_kwargs")):
        if key in data:
            if not isinstance(data[key], Mapping):
                raise InvalidInputError(f"{path}: [{key}] must be a table")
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
            unknown = sorted(set(sample) - {"n", "seed"})
            if unknown:
                raise InvalidInputError(f"{path}: [sample] unknown key {unknown[0]!r} (n, seed)")
            out["sample"] = sample.get("n")
            out["sample_seed"] = sample.get("seed", 0)
        else:
            out["sample"] = sample
    return out


def _is_range(value: Mapping[str, Any]) -> bool:
    return "start" in value or "stop" in value


def _registry_names() -> tuple[str, ...]:
    import controllers

    return tuple(controllers.REGISTRY)


def spec_from_options(options: Mapping[str, Any], grid: Mapping[str, Any]) -> SweepSpec:
    """A SweepSpec from ``build_spec`` keyword arguments plus ``grid`` (name -> value spec).

    Parameters
    ----------
    options : mapping
        Keyword arguments of ``build_spec`` (a ``"grid"`` key among them is ignored).
    grid : mapping
        Swept name -> its values (``parse_axis``).

    Returns
    -------
    SweepSpec
        The validated spec.

    Raises
    ------
    InvalidInputError
        Naming the argument, or its item (``grid["leg_length"]``), that is invalid.
    """
    sample = options.get("sample")
    axes = [parse_axis(name, value, sample=sample is not None) for name, value in grid.items()]
    return build_spec(**{k: v for k, v in options.items() if k != "grid"}, axes=axes)
