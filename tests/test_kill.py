"""``compare`` killed with SIGKILL: its worker processes end with it, and the next write to
the same folder removes what it left."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from processes import alive, descendants

pytestmark = pytest.mark.slow  # see pyproject.toml's markers


def test_workers_die_with_a_killed_compare_and_the_debris_is_cleaned(tmp_path):
    out = tmp_path / "cmp"
    command = [sys.executable, "-m", "knee_testbed", "compare", "--controllers", "pid,robust"]
    command += ["--jobs", "2", "--no-video", "--quiet", "--out", str(out)]
    parent = subprocess.Popen([*command, "--duration", "60"], cwd=tmp_path)
    deadline = time.monotonic() + 60
    workers: set[int] = set()
    while time.monotonic() < deadline and len(workers) < 2:  # the two workers
        time.sleep(0.5)
        workers = descendants(parent.pid)
    assert len(workers) >= 2, workers
    time.sleep(2)  # the runs are under way
    os.kill(parent.pid, signal.SIGKILL)
    parent.wait()
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(alive(pid) for pid in workers):
        time.sleep(0.2)
    assert not [pid for pid in workers if alive(pid)], "orphaned worker processes"
    debris = [p.name for p in tmp_path.iterdir() if p.name.endswith(".partial")]
    assert len(debris) == 1 and not out.exists()
    finished = subprocess.run([*command, "--duration", "0.2"], cwd=tmp_path, timeout=300)
    assert finished.returncode == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cmp"]


def test_a_sigterm_to_a_sweep_stops_its_workers_and_leaves_no_staging(tmp_path):
    """SIGTERM to the sweep: it stops its pool (the server passes the signal on: the workers
    end their runs and remove their staging folders) and exits 143, none of them left."""
    out = tmp_path / "sweep"
    command = [sys.executable, "-m", "knee_testbed", "sweep", "--controller", "pid,robust"]
    command += ["--workers", "2", "--quiet", "--out", str(out)]
    parent = subprocess.Popen([*command, "--duration", "60"], stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    staging: list[Path] = []
    while time.monotonic() < deadline and len(staging) < 2:  # both runs under way
        time.sleep(0.2)
        staging = list((out / "runs").glob(".*.partial")) if (out / "runs").is_dir() else []
    assert len(staging) == 2, staging
    tree = descendants(parent.pid)  # the fork server and its two workers
    assert len(tree) == 3, tree
    parent.send_signal(signal.SIGTERM)
    _, stderr = parent.communicate(timeout=60)
    assert parent.returncode == 143, stderr
    assert not [pid for pid in tree if alive(pid)], "workers left running"
    assert not list((out / "runs").iterdir()), "a run's staging folder was left"
