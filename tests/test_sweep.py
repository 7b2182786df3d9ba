"""Sweeps: spec parsing, expansion, ids, bad specs, results.csv durability, failures, resume.

Runs here execute in this process (``InlineExecutor``) on short ``ideal`` runs; the
real process pool, kill -9 and Dask are in test_sweep_resume.py and test_sweep_dask.py.
"""

from __future__ import annotations

import csv
import json
import socket
from pathlib import Path

import numpy as np
import pytest

from knee_testbed.cli import build_parser, main
from knee_testbed.commands.sweep import spec_from_args
from knee_testbed.errors import InvalidInputError
from knee_testbed.runs.execution import InlineExecutor
from knee_testbed.runs.folders import held_lock
from knee_testbed.studies.sweeps.axes import parse_axis, parse_seeds
from knee_testbed.studies.sweeps.results import (
    RESULTS_FILE,
    ResultsFile,
    columns_for,
    comparable_rows,
    format_line,
    make_row,
    read_results,
)
from knee_testbed.studies.sweeps.runner import LOCK_FILE, run_remaining
from knee_testbed.studies.sweeps.spec import SweepSpec, sweep_spec
from knee_testbed.studies.sweeps.worker import execute_run, run_payload

pytestmark = pytest.mark.slow  # see pyproject.toml's markers


def cli_spec(*words: str) -> SweepSpec:
    return spec_from_args(build_parser().parse_args(["sweep", *words]))


def rows_of(folder: Path) -> list[dict[str, str]]:
    return read_results(folder)[1]


# ---------------------------------------------------------------------------
# Parsing.


def test_grid_values_are_linspace_rounded_and_lists_keep_order():
    axis = parse_axis("leg_length", "0.35:0.45:5", sample=False)
    assert axis.values == (0.35, 0.375, 0.4, 0.425, 0.45)
    assert axis.kind == "param" and axis.column == "leg_length"
    assert parse_axis("mesh_gap_deg", "3,1.5,2", sample=False).values == (3.0, 1.5, 2.0)
    assert parse_axis("mesh_gap_deg", [1.5, 2], sample=False).values == (1.5, 2.0)
    log = parse_axis("gain.kp", "1:100:3:log", sample=False)
    assert log.values == pytest.approx((1.0, 10.0, 100.0)) and log.kind == "gain"
    table = parse_axis("pid.kp", {"start": 20, "stop": 50, "count": 4}, sample=False)
    assert table.values == (20.0, 30.0, 40.0, 50.0) and table.owner == "pid"
    assert parse_axis("task.amplitude_deg", "10", sample=False).column == "task.amplitude_deg"


@pytest.mark.parametrize(
    "name, text, message",
    [
        ("nope", "1:2:3", "unknown parameter"),
        ("mesh_gap_deg", "1:2:0", "count must be a positive integer"),
        ("mesh_gap_deg", "2:2:3", "empty range"),
        ("mesh_gap_deg", "", "empty value list"),
        ("mesh_gap_deg", "1,1", "duplicate"),
        ("mesh_gap_deg", "1:2", "needs a count"),
        ("mesh_gap_deg", "a:2:3", "expected a number"),
        ("mesh_gap_deg", "0:2:3:log", "positive ends"),
        ("bogus.kp", "1,2", "unknown prefix"),
    ],
)
def test_bad_axes_are_rejected_with_their_name(name, text, message):
    with pytest.raises(InvalidInputError, match=message) as info:
        parse_axis(name, text, sample=False)
    assert info.value.argument == f'grid["{name}"]'
    assert name.split(".")[0] in str(info.value)


def test_seeds():
    assert parse_seeds(3) == (0, 1, 2)
    assert parse_seeds("3") == (0, 1, 2)
    assert parse_seeds("4:7") == (4, 5, 6)
    assert parse_seeds("5,1") == (5, 1)
    assert parse_seeds([2]) == (2,)
    for bad in ("0", "1,1", "-1,2", "3:3", "x"):
        with pytest.raises(InvalidInputError, match="^seeds: ") as info:
            parse_seeds(bad)
        assert info.value.argument == "seeds"


# ---------------------------------------------------------------------------
# Expansion and ids.


def test_expansion_order_count_and_stable_ids():
    words = ["--controller", "pid,robust", "--grid", "mesh_gap_deg=1.5:3.0:4"]
    words += ["--grid", "leg_length=0.35:0.45:3", "--seeds", "2"]
    spec = cli_spec(*words)
    runs = spec.expand()
    assert len(runs) == 2 * 4 * 3 * 2
    assert [r.index for r in runs] == list(range(len(runs)))
    first = runs[0]
    assert (first.controller, first.seed, dict(first.params)) == (
        "pid",
        0,
        {"mesh_gap_deg": 1.5, "leg_length": 0.35},
    )
    # Last axis fastest, seeds innermost.
    assert runs[1].seed == 1 and runs[2].params["leg_length"] == 0.4
    assert runs[24].controller == "robust"
    ids = [r.run_id for r in runs]
    assert len(set(ids)) == len(ids)
    assert ids == [r.run_id for r in cli_spec(*words).expand()]
    # An id depends on the run, not on its place: the same run in a smaller sweep.
    smaller = cli_spec(
        "--controller", "robust", "--grid", "mesh_gap_deg=1.5,2", "--grid", "leg_length=0.35"
    )
    assert smaller.expand()[0].run_id == runs[24].run_id
    # A --set value is known to the controller (the nominal plant): another run.
    fixed = cli_spec(
        "--controller", "robust", "--grid", "mesh_gap_deg=1.5", "--set", "leg_length=0.35"
    )
    assert fixed.expand()[0].run_id != runs[24].run_id


def test_gain_axes_apply_to_the_controllers_that_have_the_gain():
    spec = cli_spec("--controller", "pid,robust", "--grid-gain", "kp=20:50:4")
    runs = spec.expand()
    assert [dict(r.gains) for r in runs if r.controller == "pid"] == [
        {"kp": v} for v in (20.0, 30.0, 40.0, 50.0)
    ]
    assert [dict(r.gains) for r in runs if r.controller == "robust"] == [{}]
    assert "gain.kp" in columns_for(spec)
    one = cli_spec("--controller", "pid,robust", "--grid", "robust.lam=2,4", "--gain", "pid.kp=30")
    assert [(r.controller, dict(r.gains)) for r in one.expand()] == [
        ("pid", {"kp": 30.0}),
        ("robust", {"lam": 2.0}),
        ("robust", {"lam": 4.0}),
    ]


def test_task_arguments_apply_to_the_tasks_that_take_them():
    spec = cli_spec(
        "--task", "step,track_sine", "--grid", "task.target_deg=10,20",
        "--grid", "task.amplitude_deg=10,20,30",
    )  # fmt: skip
    runs = spec.expand()
    assert [(r.task, dict(r.task_kwargs)) for r in runs] == [
        ("step", {"target_deg": 10.0}),
        ("step", {"target_deg": 20.0}),
        ("track_sine", {"amplitude_deg": 10.0}),
        ("track_sine", {"amplitude_deg": 20.0}),
        ("track_sine", {"amplitude_deg": 30.0}),
    ]
    columns = columns_for(spec)
    assert {"task.target_deg", "task.amplitude_deg", "overshoot_pct"} <= set(columns)
    assert "overshoot_pct" not in columns_for(cli_spec())
    with pytest.raises(ValueError, match="no swept task takes an argument 'target_deg'"):
        cli_spec("--grid", "task.target_deg=10,20")


def test_a_sample_of_lists_runs_each_distinct_point_once():
    runs = cli_spec("--sample", "20", "--grid", "mesh_gap_deg=1.5,3").expand()
    assert sorted(r.params["mesh_gap_deg"] for r in runs) == [1.5, 3.0]


def test_toml_gives_the_same_spec_as_the_command_line(tmp_path):
    path = tmp_path / "study.toml"
    path.write_text(
        """
controllers = ["pid", "robust"]
fidelity = "ideal"
duration = 2.0
seeds = 3
[set]
shank_mass = 2.0
[grid]
mesh_gap_deg = "1.5:3.0:7"
leg_length = {start = 0.35, stop = 0.45, count = 5}
[grid.gain]
kp = [20, 30]
"""
    )
    words = ["--controller", "pid,robust", "--fidelity", "ideal", "--duration", "2", "--seeds", "3"]
    words += ["--set", "shank_mass=2.0", "--grid", "mesh_gap_deg=1.5:3.0:7"]
    words += ["--grid", "leg_length=0.35:0.45:5", "--grid-gain", "kp=20,30"]
    from_cli = cli_spec(*words)
    from_toml = cli_spec(str(path))
    assert from_toml.to_dict() == from_cli.to_dict()
    assert from_toml.spec_hash == from_cli.spec_hash
    assert SweepSpec.from_dict(json.loads(json.dumps(from_cli.to_dict()))) == from_cli
    # Command-line options override the file.
    assert cli_spec(str(path), "--seeds", "1").seeds == (0,)
    bad = tmp_path / "bad.toml"
    bad.write_text("controlers = ['pid']\n")
    with pytest.raises(ValueError, match="unknown key 'controlers'"):
        cli_spec(str(bad))


def test_random_sample_is_seeded_in_range_and_shared_by_controllers():
    words = ["--controller", "pid,robust", "--sample", "6", "--grid", "mesh_gap_deg=1.5:3.0"]
    words += ["--grid", "leg_length=0.35,0.45"]
    runs = cli_spec(*words).expand()
    assert len(runs) == 12
    points = [(r.params["mesh_gap_deg"], r.params["leg_length"]) for r in runs]
    assert points[:6] == points[6:]  # every controller sees the same plants
    assert all(1.5 <= gap <= 3.0 and length in (0.35, 0.45) for gap, length in points)
    assert len({gap for gap, _ in points}) == 6
    again = [(r.params["mesh_gap_deg"]) for r in cli_spec(*words).expand()]
    assert again == [gap for gap, _ in points]
    other = cli_spec(*words, "--sample-seed", "1").expand()
    assert [r.params["mesh_gap_deg"] for r in other] != again


def test_controller_params_nominal_by_default():
    run = cli_spec("--controller", "inverse", "--grid", "mesh_gap_deg=1.5,3").expand()[1]
    assert run.controller_params == "nominal" and dict(run.nominal) == {}
    told = cli_spec(
        "--controller", "inverse", "--grid", "mesh_gap_deg=1.5,3", "--controller-params", "plant"
    )
    assert told.expand()[1].run_id != run.run_id


# ---------------------------------------------------------------------------
# Bad specs on the command line: one line, exit 2, nothing written.


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize(
    "words, message",
    [
        (["--grid", "not_a_param=1:2:3"], "unknown parameter"),
        (["--grid", "mesh_gap_deg=2:2:4"], "empty range"),
        (["--grid", "mesh_gap_deg=1:2:0"], "count must be"),
        (["--grid", "mesh_gap_deg=80:100:3"], "outside mesh_gap_deg's valid values"),
        (["--grid", "leg_length=0:0.4:3"], "outside leg_length's valid values"),
        (["--set", "leg_length=-1"], "outside"),
        (["--grid", "mesh_gap_deg=0.2,2"], "drift exceeds half the mesh gap"),
        (["--grid-gain", "kp=-5,10"], "outside"),
        (["--grid-gain", "nogain=1,2"], "no swept controller has a gain"),
        (["--controller", "pid,nope"], "unknown name 'nope'"),
        (["--task", "dance"], "unknown name 'dance'"),
        (["--duration", "-1"], "duration"),
        (["--workers", "0"], "--workers"),
        (["--scheduler", "tcp://127.0.0.1:PORT", "--connect-timeout", "1"], "--scheduler"),
    ],
)
def test_bad_specs_fail_before_any_run(tmp_path, capsys, words, message):
    out = tmp_path / "sweep"
    words = [w.replace("PORT", str(_free_port())) for w in words]
    status = main(["sweep", "--fidelity", "ideal", "--duration", "0.5", "--out", str(out), *words])
    err = capsys.readouterr().err
    assert status == 2
    assert err.count("\n") == 1 and err.startswith("knee-testbed: error:"), err
    assert message in err
    assert "Traceback" not in err
    assert not out.exists() or not any(out.iterdir())


def test_a_different_spec_into_the_same_folder_is_an_error(tmp_path, capsys):
    out = tmp_path / "sweep"
    base = ["sweep", "--fidelity", "ideal", "--duration", "0.3", "--out", str(out), "--quiet"]
    spec = cli_spec(*base[1:])
    run_remaining(spec, out, InlineExecutor())
    assert main([*base, "--grid", "mesh_gap_deg=1.5,3"]) == 2
    err = capsys.readouterr().err
    assert "holds a different sweep" in err and "axes" in err
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    assert main([*base[:-2], str(tmp_path / "other")]) == 2
    assert "not empty" in capsys.readouterr().err


# ---------------------------------------------------------------------------
# results.csv.


def test_truncated_last_line_is_dropped_and_the_file_rewritten(tmp_path):
    spec = cli_spec("--grid", "mesh_gap_deg=1.5,2,2.5")
    runs = spec.expand()
    columns = columns_for(spec)
    path = tmp_path / RESULTS_FILE
    table = ResultsFile(path, columns)
    table.load([r.run_id for r in runs])
    for run in runs[:2]:
        table.append(make_row(run, {"status": "ok", "metrics": {"rms_error": 0.1}}, columns))
    table.close()
    complete = path.read_bytes()
    torn = format_line(
        make_row(runs[2], {"status": "ok", "metrics": {"rms_error": 0.2}}, columns),
        columns,
    )
    path.write_bytes(complete + torn.encode()[: len(torn) // 2])
    again = ResultsFile(path, columns)
    again.load([r.run_id for r in runs])
    assert set(again.rows) == {runs[0].run_id, runs[1].run_id}
    assert again.repaired == 1
    assert path.read_bytes() == complete
    with pytest.raises(RuntimeError, match="twice"):
        again.append(make_row(runs[0], {"status": "ok"}, columns))


def test_error_cells_stay_on_one_line(tmp_path):
    spec = cli_spec()
    run = spec.expand()[0]
    columns = columns_for(spec)
    row = make_row(run, {"status": "error", "error": 'a, "b"\nc'}, columns)
    line = format_line(row, columns)
    assert line.count("\n") == 1
    assert next(csv.reader([line]))[columns.index("error")] == 'a, "b" c'


# ---------------------------------------------------------------------------
# Runs that raise or diverge; resume.


def test_errors_and_divergence_are_rows_and_not_retried_unless_asked(
    tmp_path, monkeypatch, allow_unstable_timestep
):
    from knee_testbed.studies.sweeps import worker

    real = worker.run_experiment  # the name the sweep's runs are made with

    def flaky(controller, **kwargs):
        if kwargs["params"].shank_mass == 3.0:
            raise RuntimeError("simulated failure\nsecond line")
        return real(controller, **kwargs)

    monkeypatch.setattr(worker, "run_experiment", flaky)
    out = tmp_path / "sweep"
    # shank_stiffness 1e8 N m/rad without damping at a 0.25 ms step blows up (full fidelity;
    # load() would refuse it: the fixture lifts that guard).
    spec = cli_spec(
        "--fidelity", "full", "--duration", "0.2", "--grid", "shank_mass=2,3",
        "--grid", "shank_stiffness=1500,1e8", "--set", "shank_damping=0",
    )  # fmt: skip
    summary = run_remaining(spec, out, InlineExecutor())
    assert summary.counts == {"ok": 1, "diverged": 1, "error": 2}
    rows = {(float(r["shank_mass"]), float(r["shank_stiffness"])): r for r in rows_of(out)}
    error = rows[(3.0, 1500.0)]
    assert error["status"] == "error"
    assert error["error"] == "RuntimeError: simulated failure second line"
    assert error["rms_error"] == "" and error["run_dir"] == ""
    assert "simulated failure" in (out / "errors" / f"{error['run_id']}.txt").read_text()
    diverged = rows[(2.0, 1e8)]
    assert diverged["status"] == "diverged"
    assert 0 < float(diverged["diverged_at"]) < 0.2
    assert diverged["rms_error"] == ""
    assert "diverged at" in diverged["error"]
    assert (out / diverged["run_dir"] / "metrics.json").is_file()
    ok = rows[(2.0, 1500.0)]
    assert ok["status"] == "ok" and float(ok["rms_error"]) > 0

    # Again: nothing to do, failures stay.
    calls = []
    monkeypatch.setattr(worker, "run_experiment", lambda *a, **k: calls.append(1) or real(*a, **k))
    again = run_remaining(spec, out, InlineExecutor())
    assert again.ran == 0 and calls == []
    # --retry-failed: the three failed runs again, each still once in the file.
    retried = run_remaining(spec, out, InlineExecutor(), retry_failed=True)
    assert retried.ran == 3 and len(calls) == 3
    final = rows_of(out)
    assert len(final) == 4 and len({r["run_id"] for r in final}) == 4
    statuses = {(float(r["shank_mass"]), float(r["shank_stiffness"])): r["status"] for r in final}
    assert statuses == {
        (2.0, 1500.0): "ok",
        (3.0, 1500.0): "ok",
        (2.0, 1e8): "diverged",
        (3.0, 1e8): "diverged",
    }


def test_a_finished_run_without_its_row_is_recovered_from_its_folder(tmp_path):
    out = tmp_path / "sweep"
    spec = cli_spec("--fidelity", "ideal", "--duration", "0.3", "--grid", "mesh_gap_deg=1.5,2,3")
    run_remaining(spec, out, InlineExecutor())
    path = out / RESULTS_FILE
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(lines[:-1]))  # killed after the folder, before the row

    class Refuse(InlineExecutor):
        def map_unordered(self, fn, items):
            assert not items, "a finished run was run again"
            return iter(())

    summary = run_remaining(spec, out, Refuse())
    assert summary.recovered == 1 and summary.ran == 0
    recovered = path.read_text().splitlines(keepends=True)
    assert len(recovered) == len(lines)
    original = next(csv.DictReader([lines[0], lines[-1]]))
    back = next(csv.DictReader([recovered[0], recovered[-1]]))
    assert comparable_rows([original]) == comparable_rows([back])


def test_execute_run_ships_the_folder_when_the_sweep_folder_is_not_visible(tmp_path):
    run = cli_spec("--fidelity", "ideal", "--duration", "0.2").expand()[0]
    payload = run_payload(run, tmp_path / "not-here", video=False, plot=True)
    outcome = execute_run(payload)
    assert outcome["status"] == "ok", outcome.get("error")
    assert {"config.json", "metrics.json", "timeseries.csv", "plot.png"} <= set(outcome["files"])
    assert (
        json.loads(outcome["files"]["metrics.json"])["rms_error"] == outcome["metrics"]["rms_error"]
    )
    assert not (tmp_path / "not-here").exists()


def test_one_sweep_per_folder_at_a_time(tmp_path):
    """A sweep whose folder's lock another process holds is refused, nothing run."""
    out = tmp_path / "sweep"
    spec = cli_spec("--fidelity", "ideal", "--duration", "0.3", "--out", str(out))
    out.mkdir()
    with (
        held_lock(out / LOCK_FILE, "a holder", "out"),
        pytest.raises(ValueError, match="another sweep is running in"),
    ):
        run_remaining(spec, out, InlineExecutor())
    assert not (out / "runs").exists()


def test_build_spec_api():
    spec = sweep_spec(controllers="all", seeds=2)
    import controllers

    assert spec.controllers == tuple(controllers.REGISTRY)
    assert len(spec.expand()) == 2 * len(controllers.REGISTRY)


# ---------------------------------------------------------------------------
# sweep-report, on a sweep whose "runs" are a known function of the parameters.


class FormulaExecutor(InlineExecutor):
    """Returns rms_error = gap_deg / 100 + (0.45 - leg_length) for pid (x2 for robust);
    the pid run at gap 3, leg 0.35 diverges."""

    def map_unordered(self, fn, items):
        for key, payload in items:
            run = payload["run"]
            gap, leg = run["params"]["mesh_gap_deg"], run["params"]["leg_length"]
            rms = (gap / 100 + (0.45 - leg)) * (2 if run["controller"] == "robust" else 1)
            if run["controller"] == "pid" and (gap, leg) == (3.0, 0.35):
                metrics = {"rms_error": None, "diverged": True, "diverged_at": 1.5}
                yield (
                    key,
                    {"status": "diverged", "error": "diverged at t = 1.5 s", "metrics": metrics},
                )
            else:
                yield (
                    key,
                    {"status": "ok", "error": "", "metrics": {"rms_error": rms, "sim_time": 2.0}},
                )


def test_sweep_report_table_plots_and_page(tmp_path, capsys):
    out = tmp_path / "sweep"
    spec = cli_spec(
        "--controller", "pid,robust", "--grid", "mesh_gap_deg=1.5:3.0:4",
        "--grid", "leg_length=0.35:0.45:3", "--seeds", "2",
    )  # fmt: skip
    run_remaining(spec, out, FormulaExecutor())
    assert main(["sweep-report", str(out)]) == 0
    printed = capsys.readouterr().out
    report = out / "report"
    for name in ("report.html", "robustness.csv", "robustness.md", "heatmap_rms_error.png"):
        assert (report / name).is_file(), name
    assert (report / "lines_rms_error.png").stat().st_size > 10_000
    table = {row["group"]: row for row in csv.DictReader((report / "robustness.csv").open())}
    import math

    deg = math.degrees(1.0)
    grid = [(g, leg) for g in (1.5, 2.0, 2.5, 3.0) for leg in (0.35, 0.4, 0.45)]
    pid = [(g / 100 + 0.45 - leg) * deg for g, leg in grid if (g, leg) != (3.0, 0.35)]
    assert table["pid"]["runs"] == "24" and table["pid"]["diverged"] == "2"
    assert float(table["pid"]["failure_rate"]) == pytest.approx(2 / 24)
    assert float(table["pid"]["mean"]) == pytest.approx(sum(pid) / len(pid))
    assert float(table["pid"]["worst"]) == pytest.approx(max(pid))
    assert table["pid"]["worst_at"].startswith("mesh_gap_deg=2.5, leg_length=0.35")
    robust = [2 * (g / 100 + 0.45 - leg) * deg for g, leg in grid]
    assert float(table["robust"]["worst"]) == pytest.approx(max(robust))
    assert table["robust"]["failure_rate"] == "0.0"
    assert "| pid | 24 |" in printed and "2/24 (8%)" in printed
    page = (report / "report.html").read_text()
    assert "data:image/png;base64," in page and "48 of 48 runs" in page
    # Again (replaces the report), another metric name is an error, bad axes too.
    assert main(["sweep-report", str(out), "--axes", "leg_length,mesh_gap_deg"]) == 0
    assert main(["sweep-report", str(out), "--metric", "nope"]) == 2
    assert main(["sweep-report", str(out), "--axes", "seed,leg_length"]) == 2
    assert main(["sweep-report", str(tmp_path)]) == 2


def test_sweep_report_of_a_sample_and_of_an_unfinished_sweep(tmp_path):
    from knee_testbed.studies.sweeps.page import write_sweep_report
    from knee_testbed.studies.sweeps.table import SweepData

    out = tmp_path / "sample"
    spec = cli_spec(
        "--controller", "pid", "--sample", "10",
        "--grid", "mesh_gap_deg=1.5:3", "--grid", "leg_length=0.35:0.45",
    )  # fmt: skip
    run_remaining(spec, out, FormulaExecutor())
    lines = (out / RESULTS_FILE).read_text().splitlines(keepends=True)
    (out / RESULTS_FILE).write_text("".join(lines[:-3]))
    data = SweepData(out)
    assert data.sampled and data.axes == ["mesh_gap_deg", "leg_length"]
    assert len(data.rows) == 7 and data.n_runs == 10
    report = write_sweep_report(out)
    assert (report / "lines_rms_error.png").is_file()
    assert not (report / "heatmap_rms_error.png").exists()
    assert "3 runs not yet done" in (report / "report.html").read_text()


def test_workers_without_the_sweep_folder_send_the_run_folder_back(tmp_path):
    class Remote(InlineExecutor):
        """As a Dask worker on another machine: the sweep folder is not there."""

        def map_unordered(self, fn, items):
            for key, payload in items:
                yield key, fn({**payload, "sweep_dir": str(tmp_path / "elsewhere")})

    out = tmp_path / "sweep"
    spec = cli_spec("--fidelity", "ideal", "--duration", "0.2", "--grid", "mesh_gap_deg=1.5,3")
    summary = run_remaining(spec, out, Remote(), run_plots=True)
    assert summary.counts["ok"] == 2
    for row in rows_of(out):
        folder = out / row["run_dir"]
        metrics = json.loads((folder / "metrics.json").read_text())
        assert repr(metrics["rms_error"]) == row["rms_error"]
        assert (folder / "plot.png").stat().st_size > 1000
    assert not (tmp_path / "elsewhere").exists()


def test_the_stability_key_ignores_only_what_the_stability_check_cannot_see():
    """Sweeps check each distinct stability key once: every field it ignores must leave the
    inverse inertias the check reads unchanged (gap widths too, as long as a gap exists)."""
    import dataclasses

    from knee_testbed.plant.model import build_model
    from knee_testbed.plant.params import KneeParams, field_info
    from knee_testbed.plant.stability import GAP_FIELDS, OUTSIDE_THE_STABILITY_CHECK

    base = KneeParams()
    reference = build_model(base, "full").dof_invweight0.copy()
    for name in sorted(OUTSIDE_THE_STABILITY_CHECK | set(GAP_FIELDS)):
        info = field_info(name)
        value = getattr(base, name)
        changed = min(info.high, value * 1.5 + 0.01) if name != "control_rate" else 500.0
        if name == "mesh_gap_drift_deg":
            changed = base.mesh_gap_deg / 4
        if name == "mount_mechanism":
            changed = 3.0  # a mechanism is a whole number
        params = dataclasses.replace(base, **{name: changed})
        np.testing.assert_array_equal(
            build_model(params, "full").dof_invweight0, reference, err_msg=name
        )


def test_a_sweeps_run_folders_have_no_plot_unless_asked_and_its_page_links_the_folder(tmp_path):
    from knee_testbed.studies.sweeps.page import write_sweep_report

    out = tmp_path / "sweep"
    spec = cli_spec("--fidelity", "ideal", "--duration", "0.2", "--grid", "mesh_gap_deg=1.5,3")
    assert run_remaining(spec, out, InlineExecutor()).counts["ok"] == 2
    folders = [out / row["run_dir"] for row in rows_of(out)]
    assert all((folder / "timeseries.npz").is_file() for folder in folders)
    assert not any((folder / "plot.png").exists() for folder in folders)
    page = (write_sweep_report(out) / "report.html").read_text()
    assert "/plot.png" not in page and "/runs/" in page
