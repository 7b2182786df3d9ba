"""A sweep's runs write their timeseries as npz unless the sweep asks for another format, and
a resumed sweep keeps the format it started with (sweep.json; CSV when it names none)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

import knee_testbed
from knee_testbed.cli import main
from knee_testbed.errors import InvalidInputError
from knee_testbed.runs.execution import InlineExecutor
from knee_testbed.studies.sweeps.results import read_results
from knee_testbed.studies.sweeps.runner import run_remaining
from knee_testbed.studies.sweeps.study import plan_sweep
from knee_testbed.studies.sweeps.toml_file import spec_from_options

pytestmark = pytest.mark.slow  # see pyproject.toml's markers

SPEC = {"controllers": "pid", "fidelities": "ideal", "duration": 0.2, "seeds": 2}
CLI = ["sweep", "--fidelity", "ideal", "--duration", "0.2", "--seeds", "2", "--quiet"]


def _spec():
    return spec_from_options(SPEC, {})


def _files(folder: Path) -> set[str]:
    """The timeseries file names of the sweep's run folders."""
    return {p.name for p in folder.glob("runs/*/timeseries.*")}


def _drop_last_run(folder: Path) -> None:
    """Removes the last run's folder and row, as if the sweep had stopped before it."""
    rows = read_results(folder)[1]
    shutil.rmtree(folder / rows[-1]["run_dir"])
    lines = (folder / "results.csv").read_text().splitlines(keepends=True)
    (folder / "results.csv").write_text("".join(lines[:-1]))


def test_a_new_sweep_writes_npz_and_records_it_and_its_runs_read_back(tmp_path):
    out = tmp_path / "sweep"
    assert run_remaining(_spec(), out, InlineExecutor()).counts["ok"] == 2
    assert _files(out) == {"timeseries.npz"}
    assert json.loads((out / "sweep.json").read_text())["timeseries"] == "npz"
    row = read_results(out)[1][0]
    result = knee_testbed.load_result(out / row["run_dir"])
    assert result.timeseries["t"].size > 0
    assert float(row["rms_error"]) == pytest.approx(result.metrics["rms_error"], rel=1e-12)


def test_the_cli_writes_csv_when_asked_and_the_toml_key_names_the_format(tmp_path):
    assert main([*CLI, "--timeseries", "csv", "--out", str(tmp_path / "csv")]) == 0
    assert _files(tmp_path / "csv") == {"timeseries.csv"}
    meta = json.loads((tmp_path / "csv" / "sweep.json").read_text())
    assert meta["timeseries"] == "csv" and "--timeseries csv" in meta["command"]
    toml = tmp_path / "study.toml"
    toml.write_text('controller = "pid"\nfidelity = "ideal"\ntimeseries = "csv"\n')
    assert plan_sweep(toml, out=tmp_path / "toml").timeseries == "csv"
    assert plan_sweep(toml, out=tmp_path / "toml", timeseries="npz").timeseries == "npz"
    assert plan_sweep(SPEC, out=tmp_path / "toml").timeseries == "npz"
    assert "--timeseries" not in plan_sweep(SPEC, out=tmp_path / "toml").command  # the default


def test_a_resumed_sweep_keeps_its_format_and_refuses_another(tmp_path):
    out = tmp_path / "sweep"
    assert main([*CLI, "--timeseries", "csv", "--out", str(out)]) == 0
    _drop_last_run(out)
    assert main([*CLI, "--out", str(out)]) == 0  # no --timeseries: the sweep's own
    assert _files(out) == {"timeseries.csv"} and len(read_results(out)[1]) == 2
    _drop_last_run(out)
    before = sorted(p.relative_to(out) for p in out.rglob("*"))
    assert main([*CLI, "--timeseries", "npz", "--out", str(out)]) == 2
    with pytest.raises(InvalidInputError, match="as csv") as refused:
        plan_sweep(SPEC, out=out, timeseries="npz")
    assert refused.value.argument == "timeseries"
    assert sorted(p.relative_to(out) for p in out.rglob("*")) == before  # nothing written


def test_a_sweep_json_without_the_key_resumes_with_csv(tmp_path):
    out = tmp_path / "sweep"
    assert run_remaining(_spec(), out, InlineExecutor()).counts["ok"] == 2
    meta = json.loads((out / "sweep.json").read_text())
    del meta["timeseries"]  # as a sweep started before sweeps named their format
    (out / "sweep.json").write_text(json.dumps(meta))
    _drop_last_run(out)
    summary = run_remaining(_spec(), out, InlineExecutor())
    assert summary.ran == 1
    assert _files(out) == {"timeseries.npz", "timeseries.csv"}
    new = knee_testbed.load_result(out / read_results(out)[1][-1]["run_dir"])
    assert (new.path / "timeseries.csv").is_file()
    assert np.all(np.diff(new.timeseries["t"]) > 0)
