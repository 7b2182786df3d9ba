"""Hostile input through the real console process: one line on stderr naming the
problem, exit status 2, no traceback, nothing written, and no waiting for ever."""

from __future__ import annotations

import subprocess
import time
from pathlib import Path

import pytest
from console import console

pytestmark = pytest.mark.slow  # see pyproject.toml's markers

RUN = ["run", "--duration", "0.2", "--no-video", "--quiet"]
VIDEO_RUN = ["run", "--duration", "0.2", "--quiet"]
COMPARE = ["compare", "--duration", "0.2", "--no-video", "--quiet"]
SWEEP = ["sweep", "--controllers", "pid", "--duration", "0.2", "--quiet"]

CASES = {
    "tiny timestep overflows": ([*RUN, "--set", "timestep=1e-300"], "timestep"),
    "timestep far below any need": ([*RUN, "--set", "timestep=1e-8"], "timestep"),
    "duration below one control step": (["run", "--duration", "1e-9", "--no-video"], "duration"),
    "compare duration below one step": ([*COMPARE[:1], "--duration", "1e-9"], "duration"),
    "fps 0 without video": ([*RUN, "--fps", "0"], "--fps"),
    "fps 0": ([*VIDEO_RUN, "--fps", "0"], "--fps"),
    "fps nan": ([*VIDEO_RUN, "--fps", "nan"], "--fps"),
    "video size 0x0 without video": ([*RUN, "--video-size", "0x0"], "--video-size"),
    "video size superscript": ([*VIDEO_RUN, "--video-size", "²x480"], "--video-size"),
    "video size huge": ([*VIDEO_RUN, "--video-size", "100000x100000"], "--video-size"),
    "msaa 3 without video": ([*RUN, "--msaa", "3"], "--msaa"),
    "seed too large": ([*RUN, "--seed", "4294967296"], "--seed"),
    "seed negative": ([*RUN, "--seed", "-1"], "--seed"),
    "compare seed too large": ([*COMPARE, "--seed", "4294967296"], "--seed"),
    "compare empty controllers": ([*COMPARE, "--controllers", ""], "--controllers"),
    "compare a controller twice": ([*COMPARE, "--controllers", "pid,pid"], "--controllers"),
    "huge grid": ([*SWEEP, "--grid", "mesh_gap_deg=1:2:1e9"], "--max-runs"),
    "huge grid dry run": ([*SWEEP, "--grid", "mesh_gap_deg=1:2:1e9", "--dry-run"], "--max-runs"),
    "huge seed count": ([*SWEEP, "--seeds", "1000000000", "--dry-run"], "--seeds"),
    "huge sample": (
        [*SWEEP, "--sample", "1000000000", "--grid", "mesh_gap_deg=1:2:3", "--dry-run"],
        "--max-runs",
    ),
    "empty seed in a list": ([*SWEEP, "--seeds", "1,,2", "--dry-run"], "--seeds"),
    "sweep out in /proc": ([*SWEEP, "--grid", "mesh_gap_deg=1:2:2", "--out", "/proc/x"], "--out"),
    "sweep tiny timestep": (
        [*SWEEP, "--set", "timestep=1e-8", "--grid", "mesh_gap_deg=1:2:2"],
        "timestep",
    ),
    "sweep scheduler not a url": (
        [*SWEEP, "--grid", "mesh_gap_deg=1:2:2", "--scheduler", "notaurl"],
        "--scheduler",
    ),
    "sweep empty out": ([*SWEEP, "--grid", "mesh_gap_deg=1:2:2", "--out", ""], "--out"),
    "springs too stiff for the step": ([*RUN, "--set", "contact_stiffness=1e8"], "timestep"),
}


def snapshot(folder: Path) -> list[str]:
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*"))


def run_cli(args: list[str], cwd: Path, timeout: float = 60) -> subprocess.CompletedProcess[str]:
    return console(*args, cwd=cwd, timeout=timeout)


@pytest.mark.parametrize("case", list(CASES))
def test_bad_input_is_one_line_exit_2_and_nothing_written(tmp_path, case):
    args, needle = CASES[case]
    start = time.perf_counter()
    result = run_cli(args, tmp_path)
    elapsed = time.perf_counter() - start
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2, result.stdout + result.stderr
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("knee-testbed: error: ") and needle in lines[0], lines[0]
    assert "Traceback" not in result.stderr
    assert snapshot(tmp_path) == []
    assert elapsed < 30, f"took {elapsed:.0f} s to refuse"


def test_a_non_utf8_toml_file_is_named(tmp_path):
    spec = tmp_path / "study.toml"
    spec.write_bytes('controllers = ["p\xefd"]\n'.encode("latin-1"))
    result = run_cli(["sweep", str(spec), "--dry-run"], tmp_path)
    assert result.returncode == 2
    line = result.stderr.strip()
    assert "study.toml" in line and "UTF-8" in line and "\n" not in line


def test_a_large_dry_run_plans_without_running(tmp_path):
    # 10,000 runs checked, none simulated: 5 s on an idle 2-core machine, 24 s at a load of
    # 10. The bound only catches a dry run that simulates or hangs; speed is `make bench`'s.
    args = [*SWEEP, "--grid", "mesh_gap_deg=1:3:100", "--grid", "leg_length=0.3:0.5:100"]
    start = time.perf_counter()
    result = run_cli([*args, "--dry-run"], tmp_path)
    assert result.returncode == 0, result.stderr
    assert time.perf_counter() - start < 120
    assert "10000" in result.stdout
    assert snapshot(tmp_path) == []
