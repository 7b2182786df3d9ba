"""The benchmarks' own claims that are not speed: the loops they time step the same knee.

Nothing here asserts a speed (that is ``make bench``'s to measure); each bench returns
whether its loops agreed, and these tests hold those checks and the tables' shape on
short runs.
"""

from __future__ import annotations

import math
import subprocess
from pathlib import Path

import pytest

import controllers
from knee_testbed.cli import main
from knee_testbed.studies import bench
from knee_testbed.studies.bench import cpu
from knee_testbed.studies.bench.cpu import child_interpreter

LOOP_COLUMNS = {"us_min", "us_median", "x_bare", "x_bare_of_min", "overhead_us"}


@pytest.mark.slow
def test_the_loops_replay_the_environment_loop_bit_for_bit_and_report_every_loop():
    report = bench.bench_loops(chunk=0.05, run_duration=0.1, rounds=2)
    for check in (
        "replay_bit_identical",
        "fixed_actions_bit_identical",
        "floats_bit_identical",
        "run_replay_bit_identical",
        "run_starts_as_env",
    ):
        assert report.facts[check] == 1.0, check
    assert list(report.rows) == [
        "bare_replay",
        "float_pid",
        "env_floats",
        "env_fixed",
        "env_pid",
        "run_experiment",
    ]
    for name, row in report.rows.items():
        assert set(row) == LOOP_COLUMNS, name
        assert row["us_min"] <= row["us_median"], name
    assert report.rows["bare_replay"]["x_bare"] == 1.0
    assert report.facts["chunk_steps"] == 50 and report.facts["run_steps"] == 100
    assert report.facts["rounds"] == 2


@pytest.mark.slow
def test_every_registered_law_is_timed_and_acts_again_as_it_did_in_its_episode():
    report = bench.bench_laws(duration=0.05, rounds=1)
    assert list(report.rows) == list(controllers.REGISTRY)
    for name, row in report.rows.items():
        assert row["same_actions"] == 1.0, name
        assert row["us_min"] > 0 and row["physics_us"] > 0, name
    assert report.facts["all_same_actions"] == 1.0


def test_a_law_that_keeps_state_across_reset_is_caught():
    """The laws bench's check can fail: a law whose reset leaves its integrator acts anew."""

    class Leaky(controllers.PID):
        name = "leaky"

        def reset(self) -> None:
            integral = getattr(getattr(self, "law", None), "integral", 0.0)
            super().reset()
            self.law.integral = integral

    controllers.REGISTRY["leaky"] = Leaky
    try:
        report = bench.bench_laws(duration=0.05, rounds=1, names=["leaky"])
    finally:
        del controllers.REGISTRY["leaky"]
    assert report.rows["leaky"]["same_actions"] == 0.0
    assert report.facts["all_same_actions"] == 0.0


def test_the_report_prints_one_line_per_row_and_fact_with_every_column():
    report = bench.Report(
        rows={"a": {"x": 1.0, "longer_name": 2.0}, "b": {"x": math.nan}},
        facts={"check": 1.0},
        notes=["what the rows are"],
    )
    header, first, second, fact, note = report.lines()
    assert header.split() == ["x", "longer_name"]
    assert first.split() == ["a", "1.000", "2.000"]
    assert second.split() == ["b", "nan", "-"]
    assert fact.split() == ["check", "1.000"]
    assert note.strip() == "what the rows are"


@pytest.mark.slow
def test_pool_threads_batch_and_serial_give_each_run_what_it_gives_alone():
    report = bench.bench_batch(seeds=2, duration=0.05, rounds=1)
    assert report.facts["pool_same_runs"] == 1.0
    assert report.facts["threads_same_runs"] == 1.0
    assert report.facts["batch_same_episodes"] == 1.0
    assert set(report.rows) == {"serial", "pool", "threads", "bare_serial", "batch"}
    for row in report.rows.values():
        assert row["sim_s_per_cpu_s"] > 0 and row["sim_s_per_wall_s"] > 0 and row["x_bare"] > 0


@pytest.mark.slow
def test_the_jobs_run_as_typed_and_exit_zero():
    report = bench.bench_jobs(duration=0.05, seeds=2, rounds=1)
    assert report.facts["all_jobs_ok"] == 1.0
    assert report.rows["sweep pid x2"]["sim_s"] == pytest.approx(0.1)
    assert report.rows["compare all"]["sim_s"] == pytest.approx(0.05 * len(controllers.REGISTRY))
    for row in report.rows.values():
        assert row["cpu_s"] > 0


@pytest.mark.slow
def test_scale_reports_every_count_and_length_and_the_paths_agree():
    report = bench.bench_scale(duration=0.05, counts=(1, 2), lengths=(0.05,))
    assert report.facts["same_runs_all_paths"] == 1.0
    for path in ("pool", "threads", "batch"):
        for count in (1, 2):
            assert report.rows[f"{path} N={count}"]["runs"] == count
    row = report.rows["run 0.05 s"]
    assert row["peak_rss_mb"] > row["run_mb"] > 0 and row["timeseries_mb"] > 0
    assert report.facts["batch_state_bytes"] > 0


@pytest.mark.slow
def test_dask_and_the_pool_give_the_same_runs():
    pytest.importorskip("distributed")
    report = bench.bench_dask(runs=2, duration=0.05)
    assert report.facts["same_runs"] == 1.0
    assert set(report.rows) == {"pool", "dask"}


@pytest.mark.parametrize(
    ("arguments", "named"),
    [(["--only", "physics,nope"], "--only"), (["--duration", "-1"], "--duration")],
)
def test_the_command_refuses_an_unknown_section_or_a_bad_duration(capsys, arguments, named):
    assert main(["bench", *arguments]) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and named in error


@pytest.mark.slow
def test_the_command_prints_the_load_average_and_each_section_it_runs(capsys):
    assert main(["bench", "--only", "physics", "--duration", "0.05"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("load average (1 min) at the start: ")
    assert "[physics]" in out and "[laws]" not in out
    assert "env_pid" in out and "replay_bit_identical" in out


def test_a_child_interpreter_imports_this_testbed_whatever_the_working_directory(tmp_path):
    """Run from another checkout, ``python -c`` would import that checkout's testbed."""
    decoy = tmp_path / "knee_testbed"
    decoy.mkdir()
    (decoy / "__init__.py").write_text("raise ImportError('the decoy checkout')\n")
    python, environment = child_interpreter()
    done = subprocess.run(
        [*python, "-c", "import knee_testbed.studies.bench.cpu as c; print(c.__file__)"],
        cwd=tmp_path,
        env=environment,
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    assert Path(done.stdout.strip()) == Path(cpu.__file__).resolve()
