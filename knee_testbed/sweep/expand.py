"""A sweep spec expanded into its runs: a grid's product or a seeded sample, in a fixed order, each run validated."""

from __future__ import annotations

import inspect
import itertools
import math
import zlib
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from knee_testbed.params import KneeParams
from knee_testbed.sweep.axes import Axis, clean_float
from knee_testbed.sweep.runs import RunSpec, canonical

if TYPE_CHECKING:
    from knee_testbed.sweep.spec import SweepSpec


def task_arguments(task: str) -> tuple[str, ...]:
    """The keyword arguments a task's constructor takes (besides params, fidelity, random)."""
    from knee_testbed import tasks as tasks_module

    classes = getattr(tasks_module, "_TASK_CLASSES", {})
    cls = classes.get(task)
    if cls is None:
        return ()
    names = list(inspect.signature(cls.__init__).parameters)
    return tuple(n for n in names if n not in ("self", "params", "fidelity", "random"))


def gain_names(controller: str) -> tuple[str, ...]:
    """The gains of a registry name's or a ``package.module:name`` reference's law."""
    from knee_testbed.user_controllers import gain_names as names_of

    return names_of(controller)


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
    return clean_float(min(max(value, axis.low), axis.high))


def _gain_points(spec: SweepSpec, controller: str, n_points: int) -> list[dict[str, float]]:
    """Per point, the swept gains of one controller (a grid: their product)."""
    axes = [
        a
        for a in spec.axes
        if a.kind == "gain" and a.owner in (None, controller) and a.key in gain_names(controller)
    ]
    if spec.sample is None:
        grid = [a.values or () for a in axes]
        return [
            {a.key: v for a, v in zip(axes, combo, strict=True)}
            for combo in itertools.product(*grid)
        ]
    rng = np.random.default_rng([spec.sample_seed, zlib.crc32(controller.encode())])
    return [{a.key: _draw(a, rng) for a in axes} for _ in range(n_points)]


DEFAULT_MAX_RUNS = 10_000
"""Runs in one sweep at most unless ``--max-runs`` says otherwise (about a day of 100 s
full-fidelity runs on two cores)."""


def count_runs(spec: SweepSpec) -> int:
    """How many runs ``expand`` gives at most, computed without expanding (a sample's
    repeats, run once, are counted as drawn)."""
    total = 0
    for controller in spec.controllers:
        gain_axes = [
            a
            for a in spec.axes
            if a.kind == "gain"
            and a.owner in (None, controller)
            and a.key in gain_names(controller)
        ]
        for task in spec.tasks:
            if spec.sample is not None:
                points = spec.sample
            else:
                arguments = task_arguments(task)
                shared = [a for a in spec.axes if a.kind != "gain" and _applies(a, arguments)]
                points = math.prod(len(a.values or ()) for a in [*shared, *gain_axes])
            total += points * len(spec.fidelities) * len(spec.seeds)
    return total


def expand(spec: SweepSpec, max_runs: int = DEFAULT_MAX_RUNS) -> list[RunSpec]:
    """The runs of ``spec`` in a fixed order, each validated (parameters, gains, task
    arguments); ValueError naming the run and the bad value, or a sweep of more than
    ``max_runs`` runs, before any is built."""
    from knee_testbed.tasks import default_duration

    planned = count_runs(spec)
    if planned > max_runs:
        raise ValueError(
            f"sweep: {planned} runs, more than --max-runs {max_runs}; raise --max-runs to run"
            " them all, or sweep fewer points"
        )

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
            if (not dot or owner == controller) and gain in gain_names(controller):
                fixed[gain] = value
        for task in spec.tasks:
            arguments = task_arguments(task)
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
                    key = canonical([mine, gain_point])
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
                        _validate_run(run, nominal_params, made)
                        runs.append(run)
    ids = [run.run_id for run in runs]
    if len(set(ids)) != len(ids):
        raise ValueError("sweep: two runs have the same spec (duplicate values?)")
    return runs


def _validate_run(run: RunSpec, nominal_params: KneeParams, made: dict[str, None]) -> None:
    from knee_testbed.run_inputs import make_controller

    try:
        plant = KneeParams().replace(**run.params)
        design = nominal_params if run.controller_params == "nominal" else plant
        key = canonical([run.controller, run.gains, run.params if design is plant else None])
        if key not in made:
            make_controller(run.controller, design, run.gains)
            made[key] = None
        from knee_testbed.model import build_model, stability_key

        key = repr(stability_key(plant, run.fidelity))
        if key not in made:  # e.g. a timestep too large for the swept stiffness
            build_model(plant, run.fidelity)
            made[key] = None
        key = canonical(["task", run.task, run.task_kwargs])
        if key not in made:
            from knee_testbed import tasks as tasks_module

            cls = getattr(tasks_module, "_TASK_CLASSES", {}).get(run.task)
            if cls is not None:
                cls(plant, run.fidelity, **run.task_kwargs)
            made[key] = None
    except (ValueError, TypeError) as error:
        raise ValueError(f"{run.describe()}: {error}") from None
