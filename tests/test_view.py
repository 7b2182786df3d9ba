"""``knee-testbed view``: the interactive viewer under a virtual display, and the
one-line error where there is no display."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time

import pytest

pytestmark = pytest.mark.slow  # see pyproject.toml's markers


def _view(*args: str, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "knee_testbed", "view", *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )


def test_without_a_display_it_is_one_line_and_exit_2(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    result = subprocess.run(
        [sys.executable, "-m", "knee_testbed", "view", "--duration", "0.5"],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=120,
    )
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        "knee-testbed: error: view: no display to open a window on (DISPLAY is not set);"
        " `knee-testbed run` renders the same run to video.mp4 offscreen"
    ]
    assert list(tmp_path.iterdir()) == []


def test_bad_input_is_refused_before_a_window_opens():
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    result = _view("--controller", "nope", env=env)
    assert result.returncode == 2 and "unknown controller 'nope'" in result.stderr
    result = _view("--speed", "0", env=env)
    assert result.returncode == 2 and "--speed" in result.stderr


@pytest.mark.skipif(shutil.which("Xvfb") is None, reason="needs Xvfb (Debian's xvfb)")
def test_the_viewer_runs_the_controller_under_a_virtual_display():
    display = f":{90 + os.getpid() % 100}"
    server = subprocess.Popen(
        ["Xvfb", display, "-screen", "0", "800x600x24"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        time.sleep(1.5)
        result = _view(
            "--duration",
            "1",
            "--speed",
            "4",
            "--fidelity",
            "ideal",
            env={**os.environ, "DISPLAY": display},
        )
        assert result.returncode == 0, result.stderr
        assert result.stdout.strip() == "viewed pid on track_sine (ideal): 1 s"
    finally:
        server.terminate()
        server.wait(timeout=10)
