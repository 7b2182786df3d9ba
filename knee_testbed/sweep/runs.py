"""One run of a sweep (``RunSpec``): everything ``run_experiment`` needs, its stable id (a hash of its full spec) and its folder."""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
from collections.abc import Mapping
from typing import Any

RUNS_DIR = "runs"


def canonical(data: Any) -> str:
    return json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)


def short_hash(data: Any, length: int = 12) -> str:
    return hashlib.sha256(canonical(data).encode()).hexdigest()[:length]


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
        return short_hash(self.key())

    @property
    def folder(self) -> str:
        """The run folder, relative to the sweep folder."""
        return f"{RUNS_DIR}/{self.controller}-{self.run_id}"

    def describe(self) -> str:
        values = {**self.params, **{f"gain.{k}": v for k, v in self.gains.items()}}
        values.update({f"task.{k}": v for k, v in self.task_kwargs.items()})
        text = ", ".join(f"{k}={v:g}" for k, v in values.items())
        return f"run {self.index} ({self.controller}, {self.task}, {self.fidelity}, seed {self.seed}{', ' + text if text else ''})"
