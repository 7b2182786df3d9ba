"""The Python functions under the commands: compare, run_sweep, report; the commands that
repeat them (knee_testbed.runs.provenance); a user's own controller, from Python and the CLI."""

from __future__ import annotations

import json
import math
import os
import shlex
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from console import console

import knee_testbed
from knee_testbed.cli import build_parser, main
from knee_testbed.commands.sweep import spec_from_args
from knee_testbed.errors import InvalidInputError
from knee_testbed.runs.execution import InlineExecutor

QUICK = {"duration": 0.5, "video": False, "jobs": 1}

USER_MODULE = """
import numpy as np
from controllers.pid import PID

CALLS = []


def push(time_step):
    CALLS.append(time_step.observation["reference"][0])
    return np.array([0.25])


class Stiff(PID):
    name = "stiff"
"""


@pytest.fixture
def user_module(tmp_path, monkeypatch):
    """A module of the user's own, ``userlaws``, importable from ``tmp_path``."""
    folder = tmp_path / "code"
    folder.mkdir()
    (folder / "userlaws.py").write_text(textwrap.dedent(USER_MODULE))
    monkeypatch.syspath_prepend(str(folder))
    sys.modules.pop("userlaws", None)
    yield folder
    sys.modules.pop("userlaws", None)


def test_compare_from_python_judges_without_writing(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    comparison = knee_testbed.compare("pid", **QUICK)
    assert comparison.controllers == ["pid", "zero"]  # the baseline is added
    assert comparison.path is None and list(tmp_path.iterdir()) == []
    assert set(comparison.verdicts) == {"pid", "zero"}
    rows = comparison.rows()
    assert [row["controller"] for row in rows] == ["pid", "zero"]
    assert rows[0]["rms_error_deg"] == math.degrees(comparison.results[0].metrics["rms_error"])
    assert rows[0]["rms_error_deg"] < rows[1]["rms_error_deg"]  # pid tracks, 0 V does not


def test_compare_writes_the_folder_and_a_command_that_repeats_it(tmp_path):
    out = tmp_path / "cmp"
    comparison = knee_testbed.compare("pid", out=out, gains={"kp": 20.0}, **QUICK)
    assert comparison.path == out.absolute()
    for name in ("summary.csv", "config.json", "report.html", "runs/pid/config.json"):
        assert (out / name).is_file(), name
    assert comparison.results[0].path == out.absolute() / "runs" / "pid"
    assert json.loads((out / "runs/pid/config.json").read_text())["gains"]["kp"] == 20.0
    command = comparison.config["command"]
    assert "--gain pid.kp=20.0" in command and "--duration 0.5" in command
    args = build_parser().parse_args(shlex.split(command)[1:])
    assert (args.controllers, args.duration, args.gain) == ("pid,zero", 0.5, ["pid.kp=20.0"])


def test_compare_refuses_bad_input_by_python_argument(tmp_path):
    cases = [
        ({"controllers": "pid,pid"}, "controllers"),
        ({"controllers": "pid,nope"}, "controllers"),
        ({"controllers": "pid,no_such_module_x:law"}, "controllers"),
        ({"controllers": "pid", "gains": {"zeta": 1.0}}, "gains"),
        ({"controllers": "pid", "seeds": 0}, "seeds"),
        ({"controllers": "pid", "jobs": 0}, "jobs"),
        ({"controllers": "pid", "timeseries": "xls"}, "timeseries"),
        ({"controllers": "pid", "run_plots": "yes"}, "run_plots"),
    ]
    for kwargs, argument in cases:
        with pytest.raises(InvalidInputError) as caught:
            knee_testbed.compare(**kwargs, duration=0.5, video=False, out=tmp_path / "x")
        assert caught.value.argument == argument, kwargs
    assert list(tmp_path.iterdir()) == []


def test_a_users_controller_runs_in_compare_from_python(user_module):
    import userlaws

    def lean(time_step):
        return np.array([-0.25])

    comparison = knee_testbed.compare(
        ["userlaws:Stiff", userlaws.push, lean], gains={"kp": 50.0}, **QUICK
    )
    assert comparison.controllers == ["userlaws:Stiff", "push", "lean", "zero"]
    assert len(userlaws.CALLS) == round(0.5 / knee_testbed.KneeParams().control_period)
    by_name = {r.controller: r for r in comparison.results}
    assert by_name["userlaws:Stiff"].config["gains"]["kp"] == 50.0
    assert np.all(by_name["push"].timeseries["u"] == 0.25)
    assert np.all(by_name["lean"].timeseries["u"] == -0.25)
    assert comparison.config["command"] is None and "lean" in comparison.config["rerun"]


@pytest.mark.slow
def test_a_users_controller_runs_in_compare_from_the_cli(user_module, tmp_path):
    out = tmp_path / "cmp"
    env = {"PYTHONPATH": os.pathsep.join([str(user_module), os.environ.get("PYTHONPATH", "")])}
    args = ["compare", "--controllers", "pid,userlaws:push", "--duration", "0.5", "--no-video"]
    done = console(*args, "--jobs", "2", "--quiet", "--out", str(out), cwd=tmp_path, env=env)
    assert done.returncode == 0, done.stderr
    run = json.loads((out / "runs" / "userlaws:push" / "config.json").read_text())
    assert run["controller"] == "userlaws:push"
    assert "--controller userlaws:push" in run["command"]
    summary = (out / "summary.csv").read_text().splitlines()
    assert [line.split(",")[0] for line in summary[1:]] == ["pid", "userlaws:push", "zero"]
    refused = console(
        "compare", "--controllers", "pid,userlaws:absent", "--out", str(tmp_path / "no"),
        cwd=tmp_path, env=env,
    )  # fmt: skip
    lines = refused.stderr.strip().splitlines()
    assert refused.returncode == 2 and len(lines) == 1, refused.stderr
    assert "--controllers: unknown controller 'userlaws:absent'" in lines[0]
    assert not (tmp_path / "no").exists()


def test_an_unimportable_controller_gets_the_unknown_controllers_refusal(tmp_path, capsys):
    for name in ("nope", "no_such_module_x:law"):
        assert main(["run", "--controller", name, "--out", str(tmp_path / "x")]) == 2
        line = capsys.readouterr().err.strip()
        assert line.startswith(f"knee-testbed: error: --controller: unknown controller {name!r}")
    assert list(tmp_path.iterdir()) == []


def test_a_run_of_a_reference_records_a_command_that_reruns_it(user_module, tmp_path):
    result = knee_testbed.run_experiment("userlaws:Stiff", duration=0.2, gains={"kp": 40.0})
    assert result.controller == "userlaws:Stiff"
    assert "--controller userlaws:Stiff" in result.config["command"]
    assert "--gain kp=40.0" in result.config["command"]
    again = knee_testbed.rerun(result.config)
    np.testing.assert_array_equal(again.timeseries["u"], result.timeseries["u"])


def _sweep_spec(**changes):
    options = {"controllers": "pid", "duration": 0.2, "grid": {"mesh_gap_deg": "2:2.5:2"}}
    return {**options, **changes}


@pytest.mark.slow
def test_run_sweep_runs_a_spec_from_python_and_records_the_resume_command(tmp_path):
    out = tmp_path / "sweep"
    summary = knee_testbed.run_sweep(_sweep_spec(), out=out, workers=1)
    assert summary.total == 2 and summary.counts["ok"] == 2
    meta = json.loads((out / "sweep.json").read_text())
    words = shlex.split(meta["command"])
    assert words[:2] == ["knee-testbed", "sweep"] and words[words.index("--out") + 1] == str(out)
    again = knee_testbed.run_sweep(_sweep_spec(), out=out, workers=1)  # resumes: nothing to run
    assert (again.already_done, again.ran) == (2, 0)


def test_the_resume_command_parses_back_to_the_same_spec(tmp_path):
    spec = knee_testbed.plan_sweep(
        {
            "controllers": "pid,robust",
            "tasks": "track_sine,step",
            "duration": 0.3,
            "seeds": [1, 4],
            "params": {"leg_length": 0.41},
            "gains": {"pid.kp": 30},
            "task_kwargs": {"amplitude_deg": 7},
            "grid": {
                "mesh_gap_deg": "1:3:5",
                "gearhead_friction": "0.01:0.1:3:log",
                "robust.lam": "2,5",
            },
        },
        out=tmp_path / "s",
    )
    args = build_parser().parse_args(shlex.split(spec.command)[1:])
    assert spec_from_args(args).to_dict() == spec.spec.to_dict()
    sampled = knee_testbed.plan_sweep(
        {"grid": {"mesh_gap_deg": "1:3:log"}, "sample": 3, "sample_seed": 9, "seeds": 2},
        out=tmp_path / "t",
    )
    args = build_parser().parse_args(shlex.split(sampled.command)[1:])
    assert spec_from_args(args).to_dict() == sampled.spec.to_dict()


@pytest.mark.slow
def test_cli_sweep_in_process_records_the_resume_command(tmp_path, monkeypatch):
    # Today's argv is pytest's: the command must come from the call's own arguments.
    monkeypatch.setattr(sys, "argv", ["pytest", "-q"])
    out = tmp_path / "sweep"
    args = ["sweep", "--controllers", "pid", "--duration", "0.2", "--grid", "mesh_gap_deg=2,2.5"]
    assert main([*args, "--workers", "1", "--quiet", "--out", str(out)]) == 0
    command = json.loads((out / "sweep.json").read_text())["command"]
    assert command.startswith("knee-testbed sweep --controllers pid ")
    assert f"--out {out}" in command and "--grid mesh_gap_deg=2.0,2.5" in command


def test_run_sweep_takes_a_users_function_by_its_module(user_module, tmp_path):
    import userlaws

    summary = knee_testbed.run_sweep(
        _sweep_spec(controllers=[userlaws.push]), out=tmp_path / "s", workers=1
    )
    assert summary.counts["ok"] == 2
    rows = (tmp_path / "s" / "results.csv").read_text().splitlines()
    assert all(",userlaws:push," in row for row in rows[1:])
    with pytest.raises(InvalidInputError, match="cannot be imported by name") as caught:
        knee_testbed.plan_sweep(
            _sweep_spec(controllers=[lambda t: np.zeros(1)]), out=tmp_path / "l"
        )
    assert caught.value.argument == "controllers"


def test_run_sweep_refuses_bad_workers_before_writing(tmp_path):
    for kwargs, argument in (
        ({"workers": 0}, "workers"),
        ({"connect_timeout": 0}, "connect_timeout"),
    ):
        with pytest.raises(InvalidInputError) as caught:
            knee_testbed.run_sweep(_sweep_spec(), out=tmp_path / "s", **kwargs)
        assert caught.value.argument == argument
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_report_judges_folders_and_writes_only_when_asked(tmp_path):
    source = knee_testbed.compare("pid", out=tmp_path / "cmp", **QUICK)
    before = sorted(p.name for p in tmp_path.iterdir())
    judged = knee_testbed.report([source.path])
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    assert judged.verdicts == source.verdicts and judged.path is None
    written = knee_testbed.report([source.path], out=tmp_path / "report")
    assert (written.path / "report.html").is_file()
    assert not list(source.path.glob("runs/*/plot.png"))  # drawn only with run_plots=True
    assert len(list((written.path / "plots").glob("*.png"))) == 2  # the report draws them
    rows = (written.path / "summary.csv").read_text().splitlines()
    assert [row.split(",")[0] for row in rows[1:]] == ["pid", "zero"]
    with pytest.raises(knee_testbed.KneeTestbedError, match="not a run, compare or sweep"):
        knee_testbed.report([tmp_path])


def test_a_sweep_folder_is_reported_with_its_heat_maps(tmp_path):
    from knee_testbed.studies.sweeps.runner import run_remaining
    from knee_testbed.studies.sweeps.study import load_spec

    run_remaining(load_spec(_sweep_spec()), tmp_path / "s", InlineExecutor())
    made = knee_testbed.report([tmp_path / "s"], out=tmp_path / "r")
    assert made.sweeps == [tmp_path / "s"] and made.results == []
    assert (tmp_path / "r" / "sweeps" / "s" / "report.html").is_file()


def test_the_new_names_are_exported_lazily():
    import subprocess

    probe = (
        "import sys, knee_testbed; "
        "assert 'knee_testbed.comparisons.comparison' not in sys.modules; "
        "assert knee_testbed.compare.__module__ == 'knee_testbed.comparisons.comparison'; "
        "assert knee_testbed.run_sweep.__module__ == 'knee_testbed.studies.sweeps.study'; "
        "assert knee_testbed.report.__module__ == 'knee_testbed.studies.redraw'"
    )
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    for name in ("compare", "Comparison", "run_sweep", "plan_sweep", "report", "Report"):
        assert name in knee_testbed.__all__
    assert Path(knee_testbed.__file__).parent.name == "knee_testbed"


@pytest.mark.slow
def test_report_reads_a_comparison_of_several_seeds(tmp_path):
    source = knee_testbed.compare("pid", seeds=2, out=tmp_path / "cmp", **QUICK)
    assert (source.path / "runs" / "pid" / "seed1").is_dir()
    assert not list(source.path.glob("runs/*/seed*/plot.png"))  # drawn only with run_plots
    judged = knee_testbed.report([source.path])
    assert [r.config["seed"] for r in judged.results] == [0, 0]  # each controller's first seed
    first = {r.controller: r.metrics["rms_error"] for r in source.results}
    assert {r.controller: r.metrics["rms_error"] for r in judged.results} == first
