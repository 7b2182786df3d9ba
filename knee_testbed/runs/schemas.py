"""The declared shape of every JSON file the testbed reads back, as pydantic models.

One schema per file: a run's ``config.json`` (:class:`RunConfig`) and ``metrics.json``
(:class:`RunMetrics`), a comparison's ``config.json`` (:class:`CompareConfig`), every
output folder's ``manifest.json`` (:class:`Manifest`) and a sweep's ``sweep.json``
(:class:`SweepFile`); :class:`SweepToml` is a sweep's TOML file. ``FolderConfig`` reads
only the ``kind`` of any folder's config.json, to choose the schema of the rest.

The models validate, they do not convert: ``knee_testbed.runs.safe_read`` checks the data
strictly (a string is never read as a number) and hands back the data as parsed.
Unknown keys, wrong types and NaN or infinities where a number is needed are refused.
Each model accepts every file this version writes, and those of earlier versions that
lack a key added since (keys with a default).
"""

from __future__ import annotations

import dataclasses
import inspect
import typing
from typing import Any, Literal

import pydantic
from pydantic import ConfigDict, Field

from knee_testbed.doc_tables import entry, insert_section, sentence
from knee_testbed.plant.params import KneeParams
from knee_testbed.runs.metrics import METRICS
from knee_testbed.video.settings import VideoSettings

_STRICT = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)

Number = float
"""A finite number (an integer is one too); NaN is stored as null."""

Scalar = float | bool | str | None
"""A gain's or task argument's value."""


class Schema(pydantic.BaseModel):
    """Base of the file schemas: no unknown key, no type conversion, no NaN."""

    model_config = _STRICT


def _fields_model(source: type, name: str, doc: str) -> type[Schema]:
    """A schema of a dataclass's fields as a JSON object: each of its type, and optional
    (a file of an earlier version may lack a field added since)."""
    hints = typing.get_type_hints(source)
    fields: dict[str, Any] = {
        field.name: (hints[field.name], None) for field in dataclasses.fields(source)
    }
    return pydantic.create_model(name, __base__=Schema, __doc__=doc, **fields)


ParamsTable = _fields_model(
    KneeParams,
    "ParamsTable",
    "A run's ``params``: every ``KneeParams`` field (a number); unknown names are refused.",
)
VideoTable = _fields_model(
    VideoSettings, "VideoTable", "A run's ``video``: the ``VideoSettings`` fields."
)


class Source(Schema):
    """The git revision a file was written from."""

    commit: str
    modified: bool


class Provenance(Schema):
    """What every config.json and sweep.json records of where it came from."""

    versions: dict[str, str | None] = Field(default_factory=dict)
    source: Source | None = None
    created: str | None = None


class FolderConfig(pydantic.BaseModel):
    """Any output folder's config.json, read for its ``kind`` only (the rest is not checked)."""

    model_config = ConfigDict(extra="allow", strict=True)

    kind: str = "run"


class DriveTrainConfig(pydantic.BaseModel):
    """The part of a run's config.json that names its drive train: what identification
    reads, from a folder of the testbed's or a user's own log beside a short config."""

    model_config = ConfigDict(extra="allow", strict=True, allow_inf_nan=False)

    kind: Literal["run"] = "run"
    fidelity: str = "full"
    params: ParamsTable = Field(default_factory=dict)  # type: ignore[valid-type]


class RunConfig(Provenance):
    """A run's config.json: everything ``rerun`` needs to repeat it."""

    kind: Literal["run"] = "run"
    controller: str
    gains: dict[str, Scalar]
    gain_overrides: dict[str, Scalar] = Field(default_factory=dict)
    task: str
    task_kwargs: dict[str, Scalar] = Field(default_factory=dict)
    duration: Number
    fidelity: str
    seed: int
    params: ParamsTable  # type: ignore[valid-type]
    param_overrides: dict[str, Number] = Field(default_factory=dict)
    controller_params: dict[str, Number] | None = None
    video: VideoTable | None = None  # type: ignore[valid-type]
    timeseries: str = "csv"
    command: str | None = None
    python_policy: str | None = None
    """A run of a Python object: its module and class; ``rerun`` then needs it again."""
    python_policy_reference: str | None = None
    """That object's ``module:name``, when another process can import it."""
    rerun: str | None = None
    """How to repeat a run no command line can rebuild."""


class CompareConfig(Provenance):
    """A comparison's config.json."""

    kind: Literal["compare"]
    controllers: list[str]
    task: str
    duration: Number
    fidelity: str
    seed: int
    seeds: int | list[int] | None = None
    params: ParamsTable  # type: ignore[valid-type]
    gain_overrides: dict[str, dict[str, Scalar]] = Field(default_factory=dict)
    video: VideoTable | None = None  # type: ignore[valid-type]
    command: str | None = None
    rerun: str | None = None
    runs: dict[str, str] = Field(default_factory=dict)
    """Controller -> its run folder (with several seeds, its first seed's), relative."""


_METRIC_FIELDS: dict[str, Any] = {key: (Number | None, None) for key in METRICS}

_RunMetricsBase = pydantic.create_model("_RunMetricsBase", __base__=Schema, **_METRIC_FIELDS)


class RunMetrics(_RunMetricsBase):  # type: ignore[misc, valid-type]
    """A run's metrics.json: each of ``knee_testbed.runs.metrics.METRICS`` a number or null,
    and how the run ended."""

    diverged: bool = False
    diverged_at: Number | None = None
    divergence: str | None = None
    video_frames: int | None = None
    render_time: Number | None = None


class ManifestEntry(Schema):
    """One file of a manifest: its size and SHA-256."""

    bytes: int = Field(ge=0)
    sha256: str = Field(pattern=r"^[0-9a-f]{64}$")


class Manifest(Schema):
    """An output folder's manifest.json: every file the testbed wrote into it."""

    written_by: str
    format: int
    files: dict[str, ManifestEntry]


class AxisEntry(Schema):
    """One axis of a sweep spec: its grid values, or its sampled range."""

    name: str
    values: list[Number] | None = None
    low: Number | None = None
    high: Number | None = None
    log: bool = False


class SpecEntry(Schema):
    """A sweep's spec, as ``SweepSpec.to_dict`` writes it."""

    controllers: list[str]
    tasks: list[str]
    fidelities: list[str]
    duration: Number | None = None
    seeds: list[int]
    set: dict[str, Number] = Field(default_factory=dict)
    gains: dict[str, Scalar] = Field(default_factory=dict)
    task_kwargs: dict[str, Scalar] = Field(default_factory=dict)
    axes: list[AxisEntry] = Field(default_factory=list)
    sample: int | None = None
    sample_seed: int = 0
    controller_params: str = "nominal"
    video: bool = False


class SweepFile(Provenance):
    """A sweep's sweep.json: its spec and the runs it expands to."""

    kind: Literal["sweep"] = "sweep"
    format: int = 1
    spec: SpecEntry
    n_runs: int = Field(ge=0)
    run_ids: list[str] = Field(default_factory=list)
    columns: list[str] = Field(default_factory=list)
    command: str | None = None
    # Absent in a sweep.json written before sweeps chose their runs' format: CSV then.
    timeseries: str = "csv"


_TomlValue = float | str | list[float | str] | dict[str, Any]
"""A swept quantity's values in TOML: one number, a list, a range string or a table."""


class SampleTable(Schema):
    """A sweep TOML's ``[sample]``: how many points to draw, from which seed."""

    n: int
    seed: int = 0


class SweepToml(pydantic.BaseModel):
    """A sweep's TOML file: the keys of ``knee-testbed sweep`` (tables where tables belong)."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)

    controllers: str | list[str] | None = None
    controller: str | list[str] | None = None
    tasks: str | list[str] | None = None
    task: str | list[str] | None = None
    fidelity: str | list[str] | None = None
    fidelities: str | list[str] | None = None
    duration: Number | None = None
    seeds: int | str | list[int] | None = None
    set: dict[str, Number] | None = None
    gains: dict[str, Number | bool] | None = None
    task_kwargs: dict[str, Scalar] | None = None
    grid: dict[str, _TomlValue] | None = None
    grid_gain: dict[str, _TomlValue] | None = None
    grid_gain_dash: dict[str, _TomlValue] | None = Field(default=None, alias="grid-gain")
    sample: int | SampleTable | None = None
    controller_params: str | None = None
    video: bool | None = None
    timeseries: str | None = None


CONFIG_SCHEMAS: dict[str, type[Schema]] = {"run": RunConfig, "compare": CompareConfig}
"""A config.json's ``kind`` -> the schema of the rest; other kinds (a report's, a thesis
chapter's) are only read for their kind."""


def _documented(model: type[pydantic.BaseModel]) -> None:
    """Adds to ``model``'s docstring a Parameters section of its keys, from the model's
    own fields (their declared types and defaults): one home for the file's shape."""
    lines: list[str] = []
    for name, field in model.model_fields.items():
        kind = getattr(field.annotation, "__name__", None) or str(field.annotation)
        kind = kind.replace("typing.", "").replace("knee_testbed.runs.schemas.", "")
        key = field.alias or name
        if key in METRICS:
            metric = METRICS[key]
            unit = f" ({metric.unit})" if metric.unit else ""
            text = sentence(f"{metric.doc}{unit}; null where undefined")
        elif field.is_required():
            text = f"The file's ``{key}`` key (required)."
        else:
            text = f"The file's ``{key}`` key (default {field.get_default()!r})."
        lines += entry(name, kind, text)
    if "**extra_data" in str(inspect.signature(model)):
        lines += entry("**extra_data", "object", "Any other key, not checked.")
    model.__doc__ = insert_section(model.__doc__, "Parameters", lines)


for _model in (
    ParamsTable,
    VideoTable,
    Source,
    Provenance,
    FolderConfig,
    DriveTrainConfig,
    RunConfig,
    CompareConfig,
    RunMetrics,
    ManifestEntry,
    Manifest,
    AxisEntry,
    SpecEntry,
    SweepFile,
    SampleTable,
    SweepToml,
):
    _documented(_model)
