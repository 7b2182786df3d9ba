"""Kill -9 a real sweep (2 worker processes) midway, rerun the same command: every run once."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from processes import alive, descendants

pytestmark = pytest.mark.slow  # see pyproject.toml's markers

COMMAND = [
    "sweep",
    "--controller", "pid,robust",
    "--grid", "mesh_gap_deg=1.5:3.0:3",
    "--seeds", "2",
    "--fidelity", "ideal",
    "--duration", "0.5",
    "--workers", "2",
    "--quiet",
]  # fmt: skip
N_RUNS = 2 * 3 * 2


def _complete_rows(path: Path) -> int:
    if not path.exists():
        return 0
    return max(0, path.read_bytes().count(b"\n") - 1)


def test_kill_9_midway_then_rerun_gives_every_run_exactly_once(tmp_path):
    out = tmp_path / "sweep"
    command = [sys.executable, "-m", "knee_testbed", *COMMAND, "--out", str(out)]
    env = {**os.environ, "MUJOCO_GL": "egl", "PYOPENGL_PLATFORM": "egl"}
    results = out / "results.csv"
    process = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    workers: set[int] = set()
    deadline = time.monotonic() + 120
    try:
        while _complete_rows(results) < 3:
            assert process.poll() is None, process.communicate()
            assert time.monotonic() < deadline, "the sweep wrote no rows in time"
            workers |= descendants(process.pid, zombies=True)
            time.sleep(0.02)
        workers |= descendants(process.pid, zombies=True)
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=10)
    finally:
        if process.poll() is None:
            process.kill()
        process.communicate()
    killed_text = results.read_bytes()
    rows_at_kill = _complete_rows(results)
    assert 3 <= rows_at_kill < N_RUNS, "the sweep finished before the kill: nothing was tested"
    assert workers, "no worker processes seen"
    # The workers notice that their parent is gone and exit (no orphan keeps writing).
    deadline = time.monotonic() + 15
    while any(alive(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(alive(pid) for pid in workers), "orphaned workers still running"

    # A torn last line, as a crash during the write would leave it.
    with results.open("ab") as handle:
        handle.write(b"0123456789ab,7,ok,,pid,track_si")

    rerun = subprocess.run(command, env=env, capture_output=True, text=True, timeout=180)
    assert rerun.returncode == 0, rerun.stderr
    assert f"{N_RUNS} of {N_RUNS} runs done" in rerun.stdout
    ran_now = int(rerun.stdout.split("ran ")[1].split()[0])
    assert ran_now <= N_RUNS - rows_at_kill

    expected = json.loads((out / "sweep.json").read_text())["run_ids"]
    assert len(expected) == N_RUNS
    text = results.read_text()
    assert text.endswith("\n")
    rows = list(csv.DictReader(text.splitlines()))
    ids = [row["run_id"] for row in rows]
    assert sorted(ids) == sorted(expected), "a run is missing or duplicated"
    assert len(ids) == len(set(ids))
    assert all(row["status"] == "ok" for row in rows)
    # The rows written before the kill are kept as they were.
    kept = killed_text[: killed_text.rfind(b"\n") + 1]
    assert text.encode().startswith(kept)
    for row in rows:
        assert (out / row["run_dir"] / "metrics.json").is_file()
    leftovers = [p.name for p in (out / "runs").iterdir() if p.name.startswith(".")]
    assert leftovers == []
