"""``--out`` never deletes what the testbed did not write, nor writes over what the command
reads: real CLI processes on folders holding a user's files, for every command that takes
``--out``."""

from __future__ import annotations

import fcntl
import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from console import console

import knee_testbed
from knee_testbed.errors import UnsafeOutputError
from knee_testbed.runs import folders as output
from knee_testbed.runs.manifest import MANIFEST_FILE

pytestmark = pytest.mark.slow  # see pyproject.toml's markers

QUICK_RUN = ["run", "--duration", "0.2", "--no-video", "--quiet"]
COMMANDS = {
    "run": QUICK_RUN,
    "compare": ["compare", "--controllers", "pid", "--duration", "0.2", "--no-video", "--quiet"],
    "thesis ch3": ["thesis", "ch3", "--no-study", "--duration", "0.2"],
    "thesis ch4": ["thesis", "ch4", "--duration", "0.5", "--quiet"],
}


def cli(*args: str, cwd) -> subprocess.CompletedProcess[str]:
    return console(*args, cwd=cwd)


def snapshot(folder: Path) -> dict[str, bytes]:
    return {
        p.relative_to(folder).as_posix(): p.read_bytes()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def assert_refused(result: subprocess.CompletedProcess[str], needle: str = "") -> None:
    assert result.returncode == 2, result.stdout + result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("knee-testbed: error: --out:"), result.stderr
    assert needle in lines[0]
    assert "Traceback" not in result.stderr


@pytest.mark.parametrize("command", list(COMMANDS))
@pytest.mark.parametrize("content", ['{"name": "my app"}', "not json"])
def test_a_folder_with_a_foreign_config_json_is_refused_untouched(tmp_path, command, content):
    project = tmp_path / "proj"
    project.mkdir()
    (project / "config.json").write_text(content)
    (project / "thesis.tex").write_text("draft")
    before = snapshot(project)
    assert_refused(cli(*COMMANDS[command], "--out", str(project), cwd=tmp_path), "no manifest")
    assert snapshot(project) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["proj"]


def test_sweep_report_refuses_a_user_folder_untouched(tmp_path):
    sweep = tmp_path / "sweep"
    done = cli(
        "sweep",
        "--controllers",
        "pid",
        "--duration",
        "0.2",
        "--grid",
        "mesh_gap_deg=2:2.5:2",
        "--workers",
        "1",
        "--quiet",
        "--out",
        str(sweep),
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    project = tmp_path / "proj"
    project.mkdir()
    (project / "config.json").write_text("{}")
    (project / "thesis.tex").write_text("draft")
    before = snapshot(project)
    assert_refused(cli("sweep-report", str(sweep), "--out", str(project), cwd=tmp_path))
    assert snapshot(project) == before
    assert cli("sweep-report", str(sweep), cwd=tmp_path).returncode == 0
    report = sweep / "report"
    assert (report / MANIFEST_FILE).is_file()
    assert cli("sweep-report", str(sweep), cwd=tmp_path).returncode == 0  # its own: replaced


def test_the_home_folder_is_refused(tmp_path):
    home = tmp_path / "home"
    home.mkdir()
    (home / ".bashrc").write_text("alias ll='ls -l'")
    (home / "config.json").write_text("{}")
    result = subprocess.run(
        [sys.executable, "-m", "knee_testbed", *QUICK_RUN, "--out", "~"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env={**os.environ, "HOME": str(home)},
        timeout=300,
    )
    assert_refused(result)
    assert sorted(p.name for p in home.iterdir()) == [".bashrc", "config.json"]


def test_a_run_folder_is_replaced_but_not_once_a_user_file_is_added_or_a_file_edited(tmp_path):
    out = tmp_path / "run"
    assert cli(*QUICK_RUN, "--out", str(out), cwd=tmp_path).returncode == 0
    manifest = json.loads((out / MANIFEST_FILE).read_text())
    assert set(manifest["files"]) == {"config.json", "metrics.json", "timeseries.csv", "plot.png"}
    assert cli(*QUICK_RUN, "--out", str(out), cwd=tmp_path).returncode == 0  # replaced
    (out / "notes.md").write_text("my notes on this run")
    before = snapshot(out)
    assert_refused(cli(*QUICK_RUN, "--out", str(out), cwd=tmp_path), "'notes.md'")
    assert snapshot(out) == before
    (out / "notes.md").unlink()
    (out / "metrics.json").write_text('{"edited": true}\n')
    assert_refused(cli(*QUICK_RUN, "--out", str(out), cwd=tmp_path), "was changed")
    assert json.loads((out / "metrics.json").read_text()) == {"edited": True}
    (out / "extra").mkdir()
    (out / "metrics.json").unlink()  # a file the testbed wrote may be missing
    assert_refused(cli(*QUICK_RUN, "--out", str(out), cwd=tmp_path), "'extra/'")


def test_a_compare_folder_with_a_user_file_deep_inside_is_refused(tmp_path):
    out = tmp_path / "cmp"
    args = [*COMMANDS["compare"], "--out", str(out)]
    assert cli(*args, cwd=tmp_path).returncode == 0
    (out / "runs" / "pid" / "analysis.py").write_text("print('mine')")
    assert_refused(cli(*args, cwd=tmp_path), "runs/pid/analysis.py")
    assert (out / "runs" / "pid" / "analysis.py").read_text() == "print('mine')"


def test_a_symbolic_link_as_out_is_refused(tmp_path):
    real = tmp_path / "real"
    real.mkdir()
    link = tmp_path / "link"
    link.symlink_to(real)
    assert_refused(cli(*QUICK_RUN, "--out", str(link), cwd=tmp_path), "symbolic link")
    assert link.is_symlink() and list(real.iterdir()) == []


def test_an_empty_out_is_refused_not_the_default(tmp_path):
    assert_refused(cli(*QUICK_RUN, "--out", "", cwd=tmp_path), "empty")
    assert list(tmp_path.iterdir()) == []


def test_default_folders_of_runs_started_together_are_distinct(tmp_path):
    processes = [
        subprocess.Popen(
            [sys.executable, "-m", "knee_testbed", *QUICK_RUN, "--task", "hold", "--seed", seed],
            cwd=tmp_path,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for seed in ("1", "2")
    ]
    for process in processes:
        assert process.wait(timeout=300) == 0, process.stderr.read()
    runs = sorted((tmp_path / "renders").iterdir())
    assert len(runs) == 2
    assert {json.loads((r / "config.json").read_text())["seed"] for r in runs} == {1, 2}


def test_a_second_writer_to_the_same_folder_is_refused(tmp_path):
    out = tmp_path / "run"
    live = output._make_staging(out.absolute(), "partial")  # an earlier writer, still running
    fd = os.open(live, os.O_RDONLY | os.O_DIRECTORY)
    fcntl.flock(fd, fcntl.LOCK_EX)
    try:
        assert_refused(cli(*QUICK_RUN, "--out", str(out), cwd=tmp_path), "another")
        assert not out.exists() and live.is_dir()
    finally:
        os.close(fd)


def test_a_dead_writers_staging_folder_is_cleaned_by_the_next_write(tmp_path):
    out = tmp_path / "run"
    stale = output._make_staging(out.absolute(), "partial")  # its writer was killed
    (stale / "video.mp4").write_bytes(b"half a video")
    unrelated = tmp_path / ".run.keep"
    unrelated.mkdir()
    assert cli(*QUICK_RUN, "--out", str(out), cwd=tmp_path).returncode == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == [".run.keep", "run"]


@pytest.fixture(scope="module")
def folders_read(tmp_path_factory) -> Path:
    """A run folder, a compare folder and a sweep folder, each written by the testbed."""
    root = tmp_path_factory.mktemp("read")
    for args in (
        [*QUICK_RUN, "--out", "run"],
        [*COMMANDS["compare"], "--out", "cmp"],
        ["sweep", "--controllers", "pid", "--duration", "0.2", "--grid", "mesh_gap_deg=2:2.5:2"]
        + ["--workers", "1", "--quiet", "--out", "sw"],
    ):
        done = cli(*args, cwd=root)
        assert done.returncode == 0, done.stderr
    return root


def sweep_run(root: Path) -> str:
    return (
        "sw/"
        + next(p for p in sorted((root / "sw" / "runs").iterdir()))
        .relative_to(root / "sw")
        .as_posix()
    )


OVERLAPS = {
    "report --out D D": lambda root: ["report", "run", "--out", "run"],
    "report --out D/sub D": lambda root: ["report", "run", "--out", "run/sub"],
    "report --out C/runs/pid C": lambda root: ["report", "cmp", "--out", "cmp/runs/pid"],
    "report --out C C/runs/pid": lambda root: ["report", "cmp/runs/pid", "--out", "cmp"],
    "rerun D --out D": lambda root: ["rerun", "run", "--no-video", "--out", "run"],
    "rerun D --out D/again": lambda root: ["rerun", "run", "--no-video", "--out", "run/again"],
    "sweep-report S --out S/runs/R": lambda root: ["sweep-report", "sw", "--out", sweep_run(root)],
    "report --out S/runs S": lambda root: ["report", "sw", "--out", "sw/runs"],
}


@pytest.mark.parametrize("case", list(OVERLAPS))
def test_a_command_never_writes_over_a_folder_it_reads(folders_read, tmp_path, case):
    root = tmp_path / "root"
    shutil.copytree(folders_read, root)
    before = snapshot(root)
    assert_refused(cli(*OVERLAPS[case](root), cwd=root), "which this command reads")
    assert snapshot(root) == before
    assert not [p for p in root.rglob(".*") if p.name.endswith((".partial", ".old"))]


def test_a_sweep_report_inside_its_sweep_folder_is_still_written(folders_read, tmp_path):
    root = tmp_path / "root"
    shutil.copytree(folders_read, root)
    assert cli("sweep-report", "sw", "--quiet", cwd=root).returncode == 0
    assert cli("report", "sw", "--out", "sw/joint", cwd=root).returncode == 0
    assert (root / "sw" / "report" / MANIFEST_FILE).is_file()
    assert (root / "sw" / "joint" / MANIFEST_FILE).is_file()


@pytest.mark.parametrize("out", ["run", "run/again"])
def test_rerun_from_python_never_writes_over_the_run_it_repeats(folders_read, tmp_path, out):
    """The library refuses it too, not only the command line: before anything is run."""
    root = tmp_path / "root"
    shutil.copytree(folders_read, root)
    before = snapshot(root)
    for config in (root / "run", root / "run" / "config.json"):
        with pytest.raises(UnsafeOutputError, match="which this command reads"):
            knee_testbed.rerun(config, out=root / out, video=False)
    assert snapshot(root) == before


def test_a_second_stop_while_the_staging_folder_is_removed_leaves_nothing(tmp_path, monkeypatch):
    """Ctrl-C, then SIGTERM during the staging folder's removal (the pool's stop reaching a
    worker that Ctrl-C already interrupts): the folder is removed all the same, and the
    second stop is raised after it."""
    from knee_testbed.runs.stop_signals import Terminated, sigterm_as_exception

    remove = shutil.rmtree

    def removed_under_sigterm(path, *args, **kwargs):
        os.kill(os.getpid(), signal.SIGTERM)  # its handler runs before the next line
        remove(path, *args, **kwargs)

    monkeypatch.setattr(output.shutil, "rmtree", removed_under_sigterm)
    with (
        sigterm_as_exception(),
        pytest.raises(Terminated),
        output.staged_folder(tmp_path / "run") as staging,
    ):
        (staging / "timeseries.csv").write_text("t\n0\n")
        raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
