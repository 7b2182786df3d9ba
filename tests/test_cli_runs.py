"""``knee-testbed run``, ``compare`` and ``list``: outputs, and bad input (one line, exit 2)."""

from __future__ import annotations

import csv
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

import controllers
from knee_testbed.cli import main
from knee_testbed.plant.params import field_names
from knee_testbed.video.encode import video_info

pytestmark = pytest.mark.slow  # see pyproject.toml's markers

VIDEO = ["--fps", "10", "--video-size", "160x120"]
UNSTABLE = ["--set", "shank_stiffness=1e8", "--set", "shank_damping=0"]


def _error_line(capsys) -> str:
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("knee-testbed: error: ")
    assert "Traceback" not in captured.err + captured.out
    return lines[0]


def test_run_prints_the_metrics_and_the_folder(tmp_path, capsys):
    out = tmp_path / "pid"
    assert main(["run", "--controller", "pid", "--duration", "2", "--out", str(out), *VIDEO]) == 0
    printed = capsys.readouterr().out
    assert "rms_error" in printed and "realtime_factor" in printed
    assert printed.strip().splitlines()[-1] == f"wrote {out}"
    names = {p.name for p in out.iterdir()}
    assert names == {
        "config.json",
        "metrics.json",
        "timeseries.csv",
        "plot.png",
        "video.mp4",
        "manifest.json",
    }
    metrics = json.loads((out / "metrics.json").read_text())
    assert f"{math.degrees(metrics['rms_error']):.4g} deg" in printed  # printed in degrees
    assert abs(video_info(out / "video.mp4")["frames"] - 20) <= 1
    config = json.loads((out / "config.json").read_text())
    assert config["command"].startswith("knee-testbed run --controller pid --task track_sine")


def test_run_with_no_video_quiet_sets_and_gains(tmp_path, capsys):
    out = tmp_path / "pid"
    args = ["run", "--duration", "0.5", "--out", str(out), "--no-video", "--quiet"]
    args += ["--set", "mount_gap_deg=12", "--gain", "kp=20", "--task", "step", "--seed", "4"]
    assert main(args) == 0
    assert capsys.readouterr().out.strip() == f"wrote {out}"
    assert not (out / "video.mp4").exists()
    config = json.loads((out / "config.json").read_text())
    assert config["params"]["mount_gap_deg"] == 12.0 and config["gains"]["kp"] == 20.0
    assert config["task"] == "step" and config["seed"] == 4
    assert "overshoot_pct" in json.loads((out / "metrics.json").read_text())


def test_a_diverged_run_still_writes_its_folder(tmp_path, capsys, allow_unstable_timestep):
    out = tmp_path / "unstable"
    assert main(["run", "--duration", "1", "--out", str(out), "--no-video", *UNSTABLE]) == 0
    assert "diverged at" in capsys.readouterr().out
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["diverged"] is True and 0 < metrics["diverged_at"] < 1
    assert metrics["rms_error"] is None


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--controller", "bang_bang"], "bang_bang"),
        (["--task", "juggle"], "juggle"),
        (["--fidelity", "perfect"], "perfect"),
        (["--set", "no_such_param=1"], "no_such_param"),
        (["--set", "shank_mass=-1"], "shank_mass"),
        (["--set", "shank_mass"], "--set"),
        (["--set", "=3"], "--set"),
        (["--set", "shank_mass=heavy"], "shank_mass"),
        (["--set", "shank_mass=nan"], "shank_mass"),
        (["--gain", "no_such_gain=1"], "no_such_gain"),
        (["--gain", "kp"], "--gain"),
        (["--duration", "-5"], "duration"),
        (["--duration", "0"], "duration"),
        (["--duration", "abc"], "--duration"),
        (["--seed", "-1"], "seed"),
        (["--video-size", "big"], "video-size"),
        (["--fps", "0"], "fps"),
        (["--no-such-option"], "no-such-option"),
    ],
)
def test_run_bad_input_is_one_line_exit_2_nothing_written(tmp_path, capsys, args, needle):
    out = tmp_path / "out"
    assert main(["run", "--duration", "0.2", "--out", str(out), *args]) == 2
    assert needle in _error_line(capsys)
    assert list(tmp_path.iterdir()) == []


def test_out_that_is_not_a_run_folder_is_refused_untouched(tmp_path, capsys):
    out = tmp_path / "thesis"
    out.mkdir()
    (out / "chapter1.tex").write_text("precious")
    assert main(["run", "--duration", "0.2", "--out", str(out), "--no-video"]) == 2
    assert "not a folder the testbed wrote" in _error_line(capsys)
    assert [p.name for p in out.iterdir()] == ["chapter1.tex"]
    a_file = tmp_path / "notes.txt"
    a_file.write_text("x")
    assert main(["run", "--duration", "0.2", "--out", str(a_file), "--no-video"]) == 2
    assert "not a folder" in _error_line(capsys)
    assert a_file.read_text() == "x"


@pytest.mark.parametrize("where", ["under_a_file", "proc"])
def test_unwritable_out_is_one_line_exit_2(tmp_path, capsys, where):
    if where == "under_a_file":
        (tmp_path / "file").write_text("x")
        out = tmp_path / "file" / "run"
    else:
        out = Path("/proc/knee-testbed-run")
    assert main(["run", "--duration", "0.2", "--out", str(out), "--no-video"]) == 2
    assert "cannot write" in _error_line(capsys)
    assert not out.exists()


def test_a_previous_run_folder_is_replaced_without_leftovers(tmp_path, capsys):
    out = tmp_path / "run"
    for kp in ("30", "31"):
        args = ["run", "--duration", "0.2", "--out", str(out), "--no-video", "--gain", f"kp={kp}"]
        assert main([*args, "--quiet"]) == 0
    assert json.loads((out / "config.json").read_text())["gains"]["kp"] == 31.0
    assert [p.name for p in tmp_path.iterdir()] == ["run"]


def test_the_console_script_exits_2_without_traceback(tmp_path):
    """A real process: exit status and stderr as a user sees them."""
    out = tmp_path / "out"
    command = [
        sys.executable,
        "-m",
        "knee_testbed",
        "run",
        "--controller",
        "nope",
        "--out",
        str(out),
    ]
    done = subprocess.run(
        command, capture_output=True, text=True, timeout=120, env=dict(os.environ)
    )
    assert done.returncode == 2
    assert done.stderr.strip().count("\n") == 0 and "nope" in done.stderr
    assert "Traceback" not in done.stderr
    assert not out.exists()


def test_compare_writes_summary_plots_grid_video_and_report(tmp_path, capsys):
    names = list(controllers.REGISTRY)[:2]
    out = tmp_path / "cmp"
    args = ["compare", "--controllers", ",".join(names), "--duration", "1.5", "--out", str(out)]
    assert main([*args, *VIDEO, "--jobs", "1"]) == 0
    printed = capsys.readouterr().out
    assert printed.strip().splitlines()[-1] == f"report: {out / 'report.html'}"
    for name in ("summary.csv", "comparison.png", "comparison.mp4", "report.html", "config.json"):
        assert (out / name).is_file(), name
    with (out / "summary.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    names.append("zero")  # the baseline of every comparison
    assert [row["controller"] for row in rows] == names
    for row, name in zip(rows, names, strict=True):
        metrics = json.loads((out / "runs" / name / "metrics.json").read_text())
        assert float(row["rms_error_deg"]) == math.degrees(metrics["rms_error"])
    assert abs(video_info(out / "comparison.mp4")["frames"] - 15) <= 1
    page = (out / "report.html").read_text()
    assert 'src="comparison.mp4"' in page
    for name in names:
        assert f'src="runs/{name}/video.mp4"' in page
        assert not (out / "runs" / name / "plot.png").exists()  # only with --run-plots
        assert f'alt="{name} plot"' not in page
    assert "--run-plots" in page and "knee-testbed report DIR" in page  # how to get them
    assert "http://" not in page and "https://" not in page
    assert [p.name for p in tmp_path.iterdir()] == ["cmp"]


def test_compare_run_plots_writes_every_runs_plot_and_the_report_embeds_them(tmp_path):
    out = tmp_path / "cmp"
    args = ["compare", "--controllers", "pid", "--duration", "0.5", "--no-video", "--seeds", "2"]
    assert main([*args, "--run-plots", "--quiet", "--out", str(out), "--jobs", "1"]) == 0
    for name in ("pid", "zero"):
        for seed in (0, 1):
            assert (out / "runs" / name / f"seed{seed}" / "plot.png").is_file(), (name, seed)
    page = (out / "report.html").read_text()
    assert 'alt="pid plot"' in page and 'alt="zero plot"' in page
    assert "knee-testbed report DIR" not in page  # no hint when the plots are there
    assert "--run-plots" in json.loads((out / "config.json").read_text())["command"].split()


def test_compare_in_parallel_matches_serial_and_quiet_prints_only_the_report(tmp_path, capsys):
    names = list(controllers.REGISTRY)[:2]
    base = ["compare", "--controllers", ",".join(names), "--duration", "0.5", "--no-video"]
    assert main([*base, "--quiet", "--out", str(tmp_path / "serial"), "--jobs", "1"]) == 0
    assert capsys.readouterr().out.strip() == f"report: {tmp_path / 'serial' / 'report.html'}"
    assert main([*base, "--quiet", "--out", str(tmp_path / "pool"), "--jobs", "2"]) == 0
    for name in names:
        a = (tmp_path / "serial" / "runs" / name / "timeseries.csv").read_text()
        b = (tmp_path / "pool" / "runs" / name / "timeseries.csv").read_text()
        assert a == b, name


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--controllers", "pid,bang_bang"], "bang_bang"),
        (["--controllers", ","], "an empty name"),
        (["--gain", "zeta=1"], "zeta"),
        (["--gain", "robust_x.kp=1"], "robust_x"),
        (["--jobs", "0"], "jobs"),
        (["--duration", "-1"], "duration"),
    ],
)
def test_compare_bad_input(tmp_path, capsys, args, needle):
    out = tmp_path / "cmp"
    assert main(["compare", "--controllers", "pid", "--out", str(out), *args]) == 2
    assert needle in _error_line(capsys)
    assert list(tmp_path.iterdir()) == []


def test_list_shows_tasks_controllers_gains_fidelities_and_parameters(capsys):
    assert main(["list"]) == 0
    printed = capsys.readouterr().out
    for name in ("track_sine", "step", "hold", "ideal", "sandwiched", "full", "kp=35"):
        assert name in printed
    for name, cls in controllers.REGISTRY.items():
        assert name in printed
        for gain in cls.GAINS:
            assert f"{gain}=" in printed
    for name in field_names():
        assert name in printed
    assert "N m/rad" in printed and "deg" in printed


def test_list_prints_each_gain_on_a_line_with_its_meaning_and_unit(capsys):
    assert main(["list"]) == 0
    printed = capsys.readouterr().out
    section = printed.split("\ncontrollers ", 1)[1].split("\nfidelity levels", 1)[0]
    said: dict[str, dict[str, str]] = {}
    for line in section.splitlines()[1:]:
        if not line.startswith("    "):
            law = said.setdefault(line.strip(), {})
        else:
            assignment, doc = line.split(None, 1)
            law[assignment] = doc
    assert list(said) == list(controllers.REGISTRY)
    for name, cls in controllers.REGISTRY.items():
        assert list(said[name]) == [f"{k}={g.default:g}" for k, g in cls.GAINS.items()], name
        for key, gain in cls.GAINS.items():
            text = said[name][f"{key}={gain.default:g}"]
            assert text.split()[0] == gain.unit.split()[0] and text.endswith(gain.doc), (name, key)
            assert gain.describe() in text, (name, key)
    assert said["pid"]["kp=35"].startswith("V/rad ")  # with its unit
