"""Sweeps: a grid or a random sample of runs over parameters, gains, controllers, tasks, seeds.

A ``SweepSpec`` (from the command line or a TOML file) expands into a deterministic,
ordered list of ``RunSpec``; each run has a stable id, a hash of its full spec, so a
sweep resumes by id. ``run_sweep`` executes the runs not yet done on an executor
(``knee_testbed.executors``) and writes the sweep folder:

- ``sweep.json``: the spec, the run ids and the results.csv columns; rerunning a
  different spec into the same folder is an error;
- ``runs/<controller>-<id>/``: one run folder per run, as ``knee-testbed run`` writes
  them (written atomically by the worker; videos only with ``video = true``);
- ``results.csv``: one row per finished run, its parameters and its metrics, appended
  by the parent process alone, one complete line per run, flushed and fsync'ed;
- ``errors/<id>.txt``: the traceback of each run that raised.

Killed at any moment (``kill -9`` included), the same command finishes the remaining
runs only: a truncated last line of results.csv is dropped (the file rewritten
atomically), ids already present are skipped, and a run whose folder is complete but
whose row was not yet written gets its row from the folder. Runs that raised
(``status=error``) or diverged (``status=diverged``) are not retried unless asked
(``retry_failed``).

Axis names: a ``KneeParams`` field (``mesh_gap_deg``), a gain of every controller that
has it (``gain.kp``) or of one controller (``pid.kp``), or a task argument
(``task.amplitude_deg``). Values: ``start:stop:count`` (``linspace``; add ``:log`` for
``geomspace``), a list ``a,b,c``, or one value. With ``sample = N`` each range is drawn
uniformly (log-uniformly with ``:log``) and each list uniformly, N points from
``sample_seed``; every point is run for every controller, task, fidelity and seed (a
point drawn twice, possible with lists, runs once). An axis applies only where it can:
a gain to the controllers that have it, a task argument to the tasks that take it.
By default the controllers are designed for the nominal parameters (the defaults and
``set``) while the plant takes the swept ones (``controller_params = "nominal"``); with
``"plant"`` the controllers are told the swept values too.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import datetime
import functools
import hashlib
import inspect
import io
import itertools
import json
import math
import os
import shutil
import socket
import tempfile
import time
import traceback
import zlib
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from knee_testbed.params import FIDELITIES, KneeParams, field_info, field_names

SPEC_FILE = "sweep.json"
RESULTS_FILE = "results.csv"
LOCK_FILE = ".sweep.lock"
RUNS_DIR = "runs"
ERRORS_DIR = "errors"

STATUSES: tuple[str, ...] = ("ok", "diverged", "error")
FAILED: frozenset[str] = frozenset({"diverged", "error"})
CONTROLLER_PARAMS: tuple[str, ...] = ("nominal", "plant")

WALL_COLUMNS: tuple[str, ...] = ("wall_time", "realtime_factor", "elapsed")
"""Columns that depend on the machine and its load, not on the run: excluded when
comparing the rows of two executors."""

_FLOAT_DIGITS = 12
"""Grid values are rounded to this many significant digits (0.39999999999999997 -> 0.4)."""


def _clean_float(value: float) -> float:
    return float(f"{float(value):.{_FLOAT_DIGITS}g}")


def _canonical(data: Any) -> str:
    return json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)


def _hash(data: Any, length: int = 12) -> str:
    return hashlib.sha256(_canonical(data).encode()).hexdigest()[:length]


# ---------------------------------------------------------------------------
# Axes: names and values.


@dataclasses.dataclass(frozen=True)
class Axis:
    """One swept quantity: its name, what it is, and its values (grid) or range (sample)."""

    name: str
    """As given: ``mesh_gap_deg``, ``gain.kp``, ``pid.kp``, ``task.amplitude_deg``."""
    kind: str
    """``param``, ``gain`` or ``task``."""
    key: str
    """The parameter, gain or task-argument name."""
    owner: str | None = None
    """For a gain of one controller (``pid.kp``), that controller."""
    values: tuple[float, ...] | None = None
    """Grid values, or a list to draw from when sampling."""
    low: float | None = None
    high: float | None = None
    log: bool = False
    """A sampled range [low, high], log-uniform when ``log``."""

    @property
    def column(self) -> str:
        """The results.csv column: the parameter name, ``gain.<name>`` or ``task.<name>``."""
        return self.key if self.kind == "param" else f"{self.kind}.{self.key}"

    def to_dict(self) -> dict[str, Any]:
        data: dict[str, Any] = {"name": self.name}
        if self.values is not None:
            data["values"] = list(self.values)
        else:
            data.update(low=self.low, high=self.high, log=self.log)
        return data

    def bounds(self) -> tuple[float, float]:
        if self.values is not None:
            return min(self.values), max(self.values)
        assert self.low is not None and self.high is not None
        return self.low, self.high


def resolve_name(name: str, option: str = "--grid") -> tuple[str, str, str | None]:
    """(kind, key, owner) of an axis or fixed-value name; ValueError if unknown."""
    import controllers

    name = name.strip()
    head, dot, tail = name.partition(".")
    if dot:
        if not tail:
            raise ValueError(f"{option} {name}: missing the name after the dot")
        if head == "gain":
            return "gain", tail, None
        if head == "task":
            return "task", tail, None
        if head in controllers.REGISTRY:
            return "gain", tail, head
        raise ValueError(
            f"{option} {name}: unknown prefix {head!r} (use gain.NAME, CONTROLLER.NAME or task.NAME)"
        )
    if name not in field_names():
        raise ValueError(f"{option} {name}: unknown parameter (see `knee-testbed list`)")
    return "param", name, None


def _number(text: Any, where: str) -> float:
    if isinstance(text, bool):
        raise ValueError(f"{where}: expected a number, got {text!r}")
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise ValueError(f"{where}: expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise ValueError(f"{where}: must be finite, got {text!r}")
    return value


def parse_axis(name: str, value: Any, *, sample: bool, option: str = "--grid") -> Axis:
    """An Axis from ``name`` and a value spec: ``"a:b:n[:log]"``, ``"a,b,c"``, a list, a
    number, or a TOML table ``{start, stop, count, log}``."""
    kind, key, owner = resolve_name(name, option)
    where = f"{option} {name}"
    if isinstance(value, Mapping):
        unknown = sorted(set(value) - {"start", "stop", "count", "log"})
        if unknown:
            raise ValueError(f"{where}: unknown key {unknown[0]!r} (start, stop, count, log)")
        if "start" not in value or "stop" not in value:
            raise ValueError(f"{where}: a range needs start and stop")
        parts = [value["start"], value["stop"]]
        if "count" in value:
            parts.append(value["count"])
        log = bool(value.get("log", False))
        return _range_axis(name, kind, key, owner, parts, log, sample=sample, where=where)
    if isinstance(value, (list, tuple)):
        items = list(value)
    elif isinstance(value, str):
        text = value.strip()
        if not text:
            raise ValueError(f"{where}: empty value list")
        if ":" in text:
            parts = [p.strip() for p in text.split(":")]
            log = False
            if parts[-1].lower() == "log":
                log = True
                parts = parts[:-1]
            return _range_axis(name, kind, key, owner, parts, log, sample=sample, where=where)
        items = [p.strip() for p in text.split(",") if p.strip()]
    else:
        items = [value]
    if not items:
        raise ValueError(f"{where}: empty value list")
    values = tuple(_clean_float(_number(item, where)) for item in items)
    if len(set(values)) != len(values):
        raise ValueError(f"{where}: duplicate values in {list(values)}")
    return Axis(name, kind, key, owner, values=values)


def _range_axis(
    name: str,
    kind: str,
    key: str,
    owner: str | None,
    parts: Sequence[Any],
    log: bool,
    *,
    sample: bool,
    where: str,
) -> Axis:
    if len(parts) not in (2, 3):
        raise ValueError(f"{where}: expected start:stop:count (optionally :log)")
    if len(parts) == 2 and not sample:
        raise ValueError(f"{where}: a grid range needs a count: start:stop:count")
    start, stop = _number(parts[0], where), _number(parts[1], where)
    if log and (start <= 0 or stop <= 0):
        raise ValueError(f"{where}: a log range needs positive ends")
    if sample:
        if start == stop:
            raise ValueError(f"{where}: empty range {start:g}:{stop:g}")
        low, high = min(start, stop), max(start, stop)
        return Axis(name, kind, key, owner, low=low, high=high, log=log)
    count_value = _number(parts[2], where)
    if count_value != int(count_value) or count_value < 1:
        raise ValueError(f"{where}: count must be a positive integer, got {parts[2]!r}")
    count = int(count_value)
    if count == 1 and start != stop:
        raise ValueError(f"{where}: a count of 1 needs start == stop (or give one value)")
    if count > 1 and start == stop:
        raise ValueError(f"{where}: empty range {start:g}:{stop:g} with {count} points")
    grid = np.geomspace(start, stop, count) if log else np.linspace(start, stop, count)
    values = tuple(_clean_float(v) for v in grid)
    if len(set(values)) != len(values):
        raise ValueError(f"{where}: {count} points are too many for {start:g}:{stop:g}")
    return Axis(name, kind, key, owner, values=values)


def parse_seeds(value: Any, where: str = "--seeds") -> tuple[int, ...]:
    """Seeds from ``N`` (0..N-1), ``"a:b"`` (a..b-1), ``"a,b,c"`` or a list."""

    def seed(item: Any) -> int:
        number = _number(item, where)
        if number != int(number) or number < 0:
            raise ValueError(f"{where}: seeds are non-negative integers, got {item!r}")
        return int(number)

    if isinstance(value, (list, tuple)):
        seeds = tuple(seed(item) for item in value)
    elif isinstance(value, str) and ":" in value:
        parts = value.split(":")
        if len(parts) != 2:
            raise ValueError(f"{where}: expected FIRST:STOP, got {value!r}")
        first, stop = seed(parts[0]), seed(parts[1])
        seeds = tuple(range(first, stop))
    elif isinstance(value, str) and "," in value:
        seeds = tuple(seed(item) for item in value.split(",") if item.strip())
    else:
        count = seed(value)
        if count < 1:
            raise ValueError(f"{where}: at least one seed, got {value!r}")
        seeds = tuple(range(count))
    if not seeds:
        raise ValueError(f"{where}: no seed in {value!r}")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"{where}: duplicate seeds in {list(seeds)}")
    return seeds


def _names(value: Any, where: str, choices: Sequence[str], *, allow_all: bool) -> tuple[str, ...]:
    if isinstance(value, str):
        items = [p.strip() for p in value.split(",")]
    elif isinstance(value, (list, tuple)):
        items = [str(p).strip() for p in value]
    else:
        raise ValueError(f"{where}: expected names, got {value!r}")
    names: list[str] = []
    for item in items:
        if not item:
            continue
        if allow_all and item == "all":
            names += [name for name in choices if name not in names]
            continue
        if item not in choices:
            raise ValueError(f"{where}: unknown name {item!r}; choose from {', '.join(choices)}")
        if item not in names:
            names.append(item)
    if not names:
        raise ValueError(f"{where}: none given")
    return tuple(names)


# ---------------------------------------------------------------------------
# The spec and its runs.


@dataclasses.dataclass(frozen=True)
class RunSpec:
    """One run of a sweep: everything ``run_experiment`` needs, and its place in the sweep."""

    index: int
    controller: str
    task: str
    fidelity: str
    duration: float
    seed: int
    params: Mapping[str, float]
    gains: Mapping[str, float]
    task_kwargs: Mapping[str, float]
    controller_params: str = "nominal"
    nominal: Mapping[str, float] = dataclasses.field(default_factory=dict)
    """Parameter overrides the controller is designed for (``nominal`` mode)."""

    def key(self) -> dict[str, Any]:
        """The run's full spec (what its id hashes)."""
        return {
            "controller": self.controller,
            "task": self.task,
            "fidelity": self.fidelity,
            "duration": self.duration,
            "seed": self.seed,
            "params": dict(sorted(self.params.items())),
            "gains": dict(sorted(self.gains.items())),
            "task_kwargs": dict(sorted(self.task_kwargs.items())),
            "controller_params": self.controller_params,
            "nominal": dict(sorted(self.nominal.items())),
        }

    @functools.cached_property
    def run_id(self) -> str:
        return _hash(self.key())

    @property
    def folder(self) -> str:
        """The run folder, relative to the sweep folder."""
        return f"{RUNS_DIR}/{self.controller}-{self.run_id}"

    def describe(self) -> str:
        values = {**self.params, **{f"gain.{k}": v for k, v in self.gains.items()}}
        values.update({f"task.{k}": v for k, v in self.task_kwargs.items()})
        text = ", ".join(f"{k}={v:g}" for k, v in values.items())
        return f"run {self.index} ({self.controller}, {self.task}, {self.fidelity}, seed {self.seed}{', ' + text if text else ''})"


@dataclasses.dataclass(frozen=True)
class SweepSpec:
    """A sweep: what to cross with what. ``expand()`` gives the runs, in a fixed order."""

    controllers: tuple[str, ...] = ("pid",)
    tasks: tuple[str, ...] = ("track_sine",)
    fidelities: tuple[str, ...] = ("full",)
    duration: float | None = None
    seeds: tuple[int, ...] = (0,)
    params: Mapping[str, float] = dataclasses.field(default_factory=dict)
    gains: Mapping[str, float] = dataclasses.field(default_factory=dict)
    task_kwargs: Mapping[str, float] = dataclasses.field(default_factory=dict)
    axes: tuple[Axis, ...] = ()
    sample: int | None = None
    sample_seed: int = 0
    controller_params: str = "nominal"
    video: bool = False

    def to_dict(self) -> dict[str, Any]:
        """The canonical spec, as sweep.json stores it (and compares it)."""
        return {
            "controllers": list(self.controllers),
            "tasks": list(self.tasks),
            "fidelities": list(self.fidelities),
            "duration": self.duration,
            "seeds": list(self.seeds),
            "set": dict(self.params),
            "gains": dict(self.gains),
            "task_kwargs": dict(self.task_kwargs),
            "axes": [axis.to_dict() for axis in self.axes],
            "sample": self.sample,
            "sample_seed": self.sample_seed,
            "controller_params": self.controller_params,
            "video": self.video,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> SweepSpec:
        """Back from ``to_dict`` (sweep.json), validated."""
        sample = data.get("sample")
        axes = []
        for item in data.get("axes", []):
            if "values" in item:
                value: Any = list(item["values"])
            else:
                value = {"start": item["low"], "stop": item["high"], "log": item.get("log", False)}
            axes.append(parse_axis(item["name"], value, sample=sample is not None))
        return build_spec(
            controllers=data.get("controllers", ["pid"]),
            tasks=data.get("tasks", ["track_sine"]),
            fidelities=data.get("fidelities", ["full"]),
            duration=data.get("duration"),
            seeds=data.get("seeds", [0]),
            params=data.get("set", {}),
            gains=data.get("gains", {}),
            task_kwargs=data.get("task_kwargs", {}),
            axes=axes,
            sample=sample,
            sample_seed=data.get("sample_seed", 0),
            controller_params=data.get("controller_params", "nominal"),
            video=data.get("video", False),
        )

    @property
    def spec_hash(self) -> str:
        return _hash(self.to_dict(), 8)

    def expand(self) -> list[RunSpec]:
        """Every run, in order: controller, task, fidelity, point (last axis fastest), seed."""
        return expand(self)


def _task_arguments(task: str) -> tuple[str, ...]:
    """The keyword arguments a task's constructor takes (besides params, fidelity, random)."""
    from knee_testbed import tasks as tasks_module

    classes = getattr(tasks_module, "_TASK_CLASSES", {})
    cls = classes.get(task)
    if cls is None:
        return ()
    names = list(inspect.signature(cls.__init__).parameters)
    return tuple(n for n in names if n not in ("self", "params", "fidelity", "random"))


def _gain_names(controller: str) -> tuple[str, ...]:
    import controllers

    return tuple(controllers.REGISTRY[controller].GAINS)


def _check_param_value(name: str, value: float, where: str) -> None:
    info = field_info(name)
    below = value < info.low if info.low_inclusive else value <= info.low
    if below or value > info.high:
        bracket = "[" if info.low_inclusive else "("
        raise ValueError(
            f"{where}: {value:g} {info.unit} is outside {name}'s valid values {bracket}{info.low:g}, {info.high:g}]"
        )


def build_spec(
    *,
    controllers: Any = ("pid",),
    tasks: Any = ("track_sine",),
    fidelities: Any = ("full",),
    duration: Any = None,
    seeds: Any = (0,),
    params: Mapping[str, Any] | None = None,
    gains: Mapping[str, Any] | None = None,
    task_kwargs: Mapping[str, Any] | None = None,
    axes: Sequence[Axis] = (),
    sample: Any = None,
    sample_seed: Any = 0,
    controller_params: str = "nominal",
    video: Any = False,
) -> SweepSpec:
    """A validated SweepSpec: names, ranges, counts; every run is checked by ``expand``."""
    import controllers as registry
    from controllers.base import validate_gains
    from knee_testbed.experiment import resolve_duration
    from knee_testbed.tasks import TASKS

    names = _names(controllers, "--controller", tuple(registry.REGISTRY), allow_all=True)
    task_names = _names(tasks, "--task", TASKS, allow_all=True)
    fidelity_names = _names(fidelities, "--fidelity", FIDELITIES, allow_all=True)
    if duration is not None:
        duration = resolve_duration(task_names[0], _number(duration, "--duration"))
    seed_list = parse_seeds(seeds)
    if sample is not None:
        count = _number(sample, "--sample")
        if count != int(count) or count < 1:
            raise ValueError(f"--sample: expected a positive number of points, got {sample!r}")
        sample = int(count)
    seed_value = _number(sample_seed, "--sample-seed")
    if seed_value != int(seed_value) or seed_value < 0:
        raise ValueError(f"--sample-seed: expected a non-negative integer, got {sample_seed!r}")
    if controller_params not in CONTROLLER_PARAMS:
        raise ValueError(
            f"--controller-params: expected one of {', '.join(CONTROLLER_PARAMS)}, got {controller_params!r}"
        )
    if not isinstance(video, bool):
        raise ValueError(f"video: expected true or false, got {video!r}")

    fixed_params: dict[str, float] = {}
    for name, value in (params or {}).items():
        kind, key, _ = resolve_name(name, "--set")
        if kind != "param":
            raise ValueError(f"--set {name}: not a model parameter (gains go to --gain)")
        fixed_params[key] = _clean_float(_number(value, f"--set {name}"))
        _check_param_value(key, fixed_params[key], f"--set {name}")
    KneeParams().replace(**fixed_params)

    fixed_gains: dict[str, float] = {}
    for name, value in (gains or {}).items():
        name = name.removeprefix("gain.")
        owner, dot, gain = name.rpartition(".")
        where = f"--gain {name}"
        if dot and owner not in names:
            raise ValueError(f"{where}: {owner!r} is not among the swept controllers")
        takers = [owner] if dot else [c for c in names if gain in _gain_names(c)]
        if not takers or gain not in _gain_names(takers[0]):
            raise ValueError(f"{where}: no swept controller has a gain {gain!r}")
        fixed_gains[name] = _clean_float(_number(value, where))

    fixed_task: dict[str, float] = {}
    for name, value in (task_kwargs or {}).items():
        key = name.removeprefix("task.")
        where = f"--task-arg {key}"
        if not any(key in _task_arguments(t) for t in task_names):
            raise ValueError(f"{where}: no swept task takes an argument {key!r}")
        fixed_task[key] = _clean_float(_number(value, where))

    seen: dict[tuple[str, str, str | None], str] = {}
    for axis in axes:
        if axis.values is None and sample is None:
            raise ValueError(f"--grid {axis.name}: a range without a count needs --sample")
        ident = (axis.kind, axis.key, axis.owner)
        if ident in seen:
            raise ValueError(f"--grid {axis.name}: given twice")
        seen[ident] = axis.name
        where = f"--grid {axis.name}"
        if axis.kind == "param":
            if axis.key in fixed_params:
                raise ValueError(f"{where}: also fixed with --set")
            for value in axis.bounds() if axis.values is None else axis.values:
                _check_param_value(axis.key, value, where)
        elif axis.kind == "gain":
            if axis.owner is not None and axis.owner not in names:
                raise ValueError(f"{where}: {axis.owner!r} is not among the swept controllers")
            owners = [axis.owner] if axis.owner else names
            if not any(axis.key in _gain_names(c) for c in owners):
                raise ValueError(f"{where}: no swept controller has a gain {axis.key!r}")
            if axis.key in fixed_gains or f"{axis.owner}.{axis.key}" in fixed_gains:
                raise ValueError(f"{where}: also fixed with --gain")
            for controller in owners:
                spec = registry.REGISTRY[controller].GAINS
                if axis.key not in spec:
                    continue
                for value in axis.values if axis.values is not None else axis.bounds():
                    try:
                        validate_gains(controller, spec, {axis.key: value})
                    except ValueError as error:
                        raise ValueError(f"{where} ({controller}): {error}") from None
        else:
            if not any(axis.key in _task_arguments(t) for t in task_names):
                raise ValueError(f"{where}: no swept task takes an argument {axis.key!r}")
            if axis.key in fixed_task:
                raise ValueError(f"{where}: also fixed with --task-arg")
    gain_axes = [a for a in axes if a.kind == "gain"]
    for controller in names:
        mine = [a.key for a in gain_axes if a.owner in (None, controller)]
        mine = [k for k in mine if k in _gain_names(controller)]
        if len(mine) != len(set(mine)):
            raise ValueError(f"--grid-gain: a gain of {controller!r} is swept twice")
    return SweepSpec(
        controllers=names,
        tasks=task_names,
        fidelities=fidelity_names,
        duration=duration,
        seeds=seed_list,
        params=fixed_params,
        gains=fixed_gains,
        task_kwargs=fixed_task,
        axes=tuple(axes),
        sample=sample,
        sample_seed=int(seed_value),
        controller_params=controller_params,
        video=video,
    )


def _applies(axis: Axis, arguments: Sequence[str]) -> bool:
    return axis.kind == "param" or (axis.kind == "task" and axis.key in arguments)


def _points(spec: SweepSpec, arguments: Sequence[str] | None = None) -> list[dict[str, float]]:
    """The parameter and task-argument points (axis name -> value). A grid is the product
    of the axes that apply to a task taking ``arguments``; a sample is drawn once over all
    of them (shared by every controller and task)."""
    if spec.sample is None:
        shared = [a for a in spec.axes if a.kind != "gain" and _applies(a, arguments or ())]
        grids = [a.values or () for a in shared]
        return [
            {a.name: v for a, v in zip(shared, combo, strict=True)}
            for combo in itertools.product(*grids)
        ]
    shared = [a for a in spec.axes if a.kind != "gain"]
    rng = np.random.default_rng(spec.sample_seed)
    return [{a.name: _draw(a, rng) for a in shared} for _ in range(spec.sample)]


def _draw(axis: Axis, rng: np.random.Generator) -> float:
    if axis.values is not None:
        return axis.values[int(rng.integers(len(axis.values)))]
    assert axis.low is not None and axis.high is not None
    if axis.log:
        value = math.exp(rng.uniform(math.log(axis.low), math.log(axis.high)))
    else:
        value = rng.uniform(axis.low, axis.high)
    return _clean_float(min(max(value, axis.low), axis.high))


def _gain_points(spec: SweepSpec, controller: str, n_points: int) -> list[dict[str, float]]:
    """Per point, the swept gains of one controller (a grid: their product)."""
    axes = [
        a
        for a in spec.axes
        if a.kind == "gain" and a.owner in (None, controller) and a.key in _gain_names(controller)
    ]
    if spec.sample is None:
        grid = [a.values or () for a in axes]
        return [
            {a.key: v for a, v in zip(axes, combo, strict=True)}
            for combo in itertools.product(*grid)
        ]
    rng = np.random.default_rng([spec.sample_seed, zlib.crc32(controller.encode())])
    return [{a.key: _draw(a, rng) for a in axes} for _ in range(n_points)]


def expand(spec: SweepSpec) -> list[RunSpec]:
    """The runs of ``spec`` in a fixed order, each validated (parameters, gains, task
    arguments); ValueError naming the run and the bad value otherwise."""
    import controllers
    from knee_testbed.tasks import default_duration

    sampled = _points(spec) if spec.sample is not None else []
    runs: list[RunSpec] = []
    made: dict[str, None] = {}
    nominal = dict(spec.params)
    nominal_params = KneeParams().replace(**nominal)
    for controller in spec.controllers:
        gain_points = _gain_points(spec, controller, len(sampled))
        fixed = {}
        for name, value in spec.gains.items():
            owner, dot, gain = name.rpartition(".")
            if (not dot or owner == controller) and gain in _gain_names(controller):
                fixed[gain] = value
        for task in spec.tasks:
            arguments = _task_arguments(task)
            duration = spec.duration if spec.duration is not None else default_duration(task)
            if spec.sample is None:
                combos = list(itertools.product(_points(spec, arguments), gain_points))
            else:
                # Drawn points restricted to what applies here; a repeat is run once.
                combos, seen = [], set()
                for point, gain_point in zip(sampled, gain_points, strict=True):
                    mine = {
                        a.name: point[a.name]
                        for a in spec.axes
                        if a.kind != "gain" and _applies(a, arguments)
                    }
                    key = _canonical([mine, gain_point])
                    if key not in seen:
                        seen.add(key)
                        combos.append((mine, gain_point))
            for fidelity in spec.fidelities:
                for point, gain_point in combos:
                    params = dict(spec.params)
                    task_kwargs = {k: v for k, v in spec.task_kwargs.items() if k in arguments}
                    for axis in spec.axes:
                        if axis.kind == "param":
                            params[axis.key] = point[axis.name]
                        elif axis.kind == "task" and axis.name in point:
                            task_kwargs[axis.key] = point[axis.name]
                    gains = {**fixed, **gain_point}
                    for seed in spec.seeds:
                        run = RunSpec(
                            index=len(runs),
                            controller=controller,
                            task=task,
                            fidelity=fidelity,
                            duration=float(duration),
                            seed=seed,
                            params=params,
                            gains=gains,
                            task_kwargs=task_kwargs,
                            controller_params=spec.controller_params,
                            nominal=nominal if spec.controller_params == "nominal" else {},
                        )
                        _validate_run(run, nominal_params, made, controllers)
                        runs.append(run)
    ids = [run.run_id for run in runs]
    if len(set(ids)) != len(ids):
        raise ValueError("sweep: two runs have the same spec (duplicate values?)")
    return runs


def _validate_run(
    run: RunSpec, nominal_params: KneeParams, made: dict[str, None], registry: Any
) -> None:
    try:
        plant = KneeParams().replace(**run.params)
        design = nominal_params if run.controller_params == "nominal" else plant
        key = _canonical([run.controller, run.gains, run.params if design is plant else None])
        if key not in made:
            registry.make(run.controller, design, **run.gains)
            made[key] = None
        key = _canonical(["model", run.params, run.fidelity])
        if key not in made:  # e.g. a timestep too large for the swept stiffness
            from knee_testbed.model import build_model

            build_model(plant, run.fidelity)
            made[key] = None
        key = _canonical(["task", run.task, run.task_kwargs])
        if key not in made:
            from knee_testbed import tasks as tasks_module

            cls = getattr(tasks_module, "_TASK_CLASSES", {}).get(run.task)
            if cls is not None:
                cls(plant, run.fidelity, **run.task_kwargs)
            made[key] = None
    except (ValueError, TypeError) as error:
        raise ValueError(f"{run.describe()}: {error}") from None


# ---------------------------------------------------------------------------
# Reading specs: TOML files and the command line.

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
    """A TOML sweep file as keyword arguments of ``build_spec`` (axes unparsed)."""
    import tomllib

    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as error:
        raise ValueError(f"{path}: cannot read: {error.strerror or error}") from None
    except tomllib.TOMLDecodeError as error:
        raise ValueError(f"{path}: not valid TOML: {error}") from None
    unknown = sorted(set(data) - _TOML_KEYS)
    if unknown:
        raise ValueError(f"{path}: unknown key {unknown[0]!r}")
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
                raise ValueError(f"{path}: [{key}] must be a table")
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
                raise ValueError(f"{path}: [sample] unknown key {unknown[0]!r} (n, seed)")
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


def spec_from_options(
    options: Mapping[str, Any], grid: Mapping[str, Any], *, option: str = "--grid"
) -> SweepSpec:
    """A SweepSpec from ``build_spec`` keyword arguments plus ``grid`` (name -> value spec)."""
    sample = options.get("sample")
    axes = [
        parse_axis(name, value, sample=sample is not None, option=option)
        for name, value in grid.items()
    ]
    return build_spec(**{k: v for k, v in options.items() if k != "grid"}, axes=axes)


# ---------------------------------------------------------------------------
# results.csv: one complete line per finished run, parent process only.


def columns_for(spec: SweepSpec) -> list[str]:
    """results.csv's header for ``spec``: ids, the run's spec, its metrics, wall times."""
    from knee_testbed.metrics import STEP_KEYS, TRACKING_KEYS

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
    if any(_is_step_task(task) for task in spec.tasks):
        names += list(STEP_KEYS)
    names += ["diverged_at", "run_dir", *WALL_COLUMNS]
    return names


def _is_step_task(task: str) -> bool:
    from knee_testbed import tasks as tasks_module

    classes = getattr(tasks_module, "_TASK_CLASSES", {})
    steplike = tuple(getattr(tasks_module, n) for n in ("Step", "Hold") if hasattr(tasks_module, n))
    cls = classes.get(task)
    return cls is not None and bool(steplike) and issubclass(cls, steplike)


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


def _fsync_dir(folder: Path) -> None:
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
    _fsync_dir(path.parent)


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
            raise ValueError(f"{self.path}: no header line; remove the file to start over")
        found = next(csv.reader([lines[0]]))
        if found != self.columns:
            raise ValueError(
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
        raise ValueError(f"{folder}: no {RESULTS_FILE} (not a sweep folder?)")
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


# ---------------------------------------------------------------------------
# The worker side.


def execute_run(payload: Mapping[str, Any]) -> dict[str, Any]:
    """Runs one sweep run in a worker; never raises. Returns the outcome: status, error,
    metrics, elapsed, and (when the sweep folder is not visible from this worker) the
    run folder's files for the parent to write."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])
    start = time.perf_counter()
    run = payload["run"]
    sweep_dir = Path(payload["sweep_dir"])
    ship = not sweep_dir.is_dir()
    outcome: dict[str, Any] = {"run_id": payload["run_id"], "host": socket.gethostname()}
    scratch: str | None = None
    try:
        from knee_testbed.experiment import run_experiment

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


def run_payload(run: RunSpec, sweep_dir: Path, video: bool) -> dict[str, Any]:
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
    }


# ---------------------------------------------------------------------------
# The parent side: the sweep folder and the loop.


@dataclasses.dataclass
class SweepSummary:
    """What a ``run_sweep`` call did."""

    folder: Path
    total: int
    already_done: int
    recovered: int
    ran: int
    counts: dict[str, int]
    wall_time: float
    repaired_lines: int = 0

    def line(self) -> str:
        counts = ", ".join(f"{self.counts.get(s, 0)} {s}" for s in STATUSES)
        done = self.already_done + self.recovered + self.ran
        return (
            f"{done} of {self.total} runs done ({counts}); ran {self.ran} now"
            f" in {self.wall_time:.1f} s"
        )


def describe_spec_difference(old: Mapping[str, Any], new: Mapping[str, Any]) -> str:
    keys = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
    return ", ".join(keys) or "?"


def check_folder(out: Path, spec: SweepSpec) -> bool:
    """Whether ``out`` holds this sweep already (resume); ValueError if it holds anything
    else (another sweep, or files that are not a sweep)."""
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out: {str(out)!r} exists and is not a folder")
    spec_file = out / SPEC_FILE
    if spec_file.is_file():
        try:
            stored = json.loads(spec_file.read_text())["spec"]
        except (OSError, ValueError, KeyError):
            raise ValueError(f"--out: {spec_file} is unreadable; choose another --out") from None
        if stored != spec.to_dict():
            differ = describe_spec_difference(stored, spec.to_dict())
            raise ValueError(
                f"--out: {str(out)!r} holds a different sweep (differs in: {differ}); choose another --out"
            )
        return True
    # Hidden files: the lock, or a sweep.json being written when a first start was killed.
    if out.is_dir() and any(not p.name.startswith(".") for p in out.iterdir()):
        raise ValueError(f"--out: {str(out)!r} is not empty and holds no {SPEC_FILE}")
    return False


@contextlib.contextmanager
def _locked(folder: Path):
    import fcntl

    handle = open(folder / LOCK_FILE, "a")  # noqa: SIM115 - held for the block
    try:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise ValueError(f"--out: another sweep is running in {str(folder)!r}") from None
        yield
    finally:
        handle.close()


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
        config = json.loads((run_dir / "config.json").read_text())
        metrics = json.loads((run_dir / "metrics.json").read_text())
    except (OSError, ValueError):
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
    from knee_testbed.output import staged_folder

    with staged_folder(folder / run.folder) as staging:
        for name, data in files.items():
            path = staging / name
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(data)


def prepare(spec: SweepSpec, out: str | Path) -> tuple[Path, list[RunSpec], list[str], bool]:
    """Validates everything that can be checked without running: (folder, runs, columns,
    resuming). Nothing is written."""
    if str(out).strip() == "":
        raise ValueError("--out: the path is empty")
    runs = spec.expand()
    folder = Path(out).expanduser().absolute()
    resuming = check_folder(folder, spec)
    return folder, runs, columns_for(spec), resuming


def run_sweep(
    spec: SweepSpec,
    out: str | Path,
    executor: Any,
    *,
    retry_failed: bool = False,
    progress: bool = False,
    command: str = "",
    on_row: Callable[[dict[str, str]], None] | None = None,
    prepared: tuple[Path, list[RunSpec], list[str], bool] | None = None,
) -> SweepSummary:
    """Runs the sweep's remaining runs on ``executor`` (``knee_testbed.executors``) into
    ``out``, appending results.csv as each finishes; returns what was done."""
    from tqdm import tqdm

    from knee_testbed.experiment import package_versions, source_revision
    from knee_testbed.output import write_json

    start = time.perf_counter()
    folder, runs, columns, resuming = prepared or prepare(spec, out)
    folder.mkdir(parents=True, exist_ok=True)
    with _locked(folder):
        by_id = {run.run_id: run for run in runs}
        if not resuming:
            meta = {
                "kind": "sweep",
                "format": 1,
                "spec": spec.to_dict(),
                "n_runs": len(runs),
                "run_ids": list(by_id),
                "columns": columns,
                "command": command,
                "created": datetime.datetime.now(datetime.timezone.utc).isoformat(
                    timespec="seconds"
                ),
                "versions": package_versions(),
                "source": source_revision(),
            }
            tmp = folder / f".{SPEC_FILE}.tmp"
            write_json(tmp, meta)
            os.replace(tmp, folder / SPEC_FILE)
            _fsync_dir(folder)
        (folder / RUNS_DIR).mkdir(exist_ok=True)
        _clean_staging(folder)
        results = ResultsFile(folder / RESULTS_FILE, columns)
        results.load(by_id)
        retry: set[str] = set()
        if retry_failed:
            retry = {rid for rid, row in results.rows.items() if row["status"] in FAILED}
            results.remove(retry)
        already = len(results.rows)
        recovered = 0
        try:
            for run in runs:
                if run.run_id in results.rows or run.run_id in retry:
                    continue
                outcome = _recover(folder, run)
                if outcome is not None:
                    row = make_row(run, outcome, columns)
                    results.append(row)
                    recovered += 1
                    if on_row:
                        on_row(row)
            todo = [run for run in runs if run.run_id not in results.rows]
            bar = tqdm(total=len(todo), unit="run", desc="sweep", disable=not progress)
            counts = {s: 0 for s in STATUSES}
            for row in results.rows.values():
                counts[row["status"]] += 1
            try:
                payloads = [(run.run_id, run_payload(run, folder, spec.video)) for run in todo]
                for run_id, outcome in executor.map_unordered(execute_run, payloads):
                    run = by_id[run_id]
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
                        atomic_write(errors / f"{run_id}.txt", outcome["traceback"])
                    row = make_row(run, outcome, columns)
                    results.append(row)
                    counts[row["status"]] += 1
                    if on_row:
                        on_row(row)
                    bar.set_postfix_str(
                        f"{counts['diverged']} diverged, {counts['error']} error", refresh=False
                    )
                    bar.update()
            finally:
                bar.close()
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


def comparable_rows(rows: Iterable[Mapping[str, str]]) -> set[tuple[tuple[str, str], ...]]:
    """The rows as a set, without the wall-time columns (same on any executor)."""
    return {tuple(sorted((k, v) for k, v in row.items() if k not in WALL_COLUMNS)) for row in rows}


__all__ = [
    "Axis",
    "RunSpec",
    "SweepSpec",
    "SweepSummary",
    "WALL_COLUMNS",
    "build_spec",
    "columns_for",
    "comparable_rows",
    "execute_run",
    "expand",
    "parse_axis",
    "parse_seeds",
    "prepare",
    "read_results",
    "read_toml",
    "run_sweep",
    "spec_from_options",
]
