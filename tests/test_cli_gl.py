"""Without a GL backend a video request fails in one line that says what to install."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.slow  # see pyproject.toml's markers


def test_missing_gl_backend_names_the_package(tmp_path):
    out = tmp_path / "run"
    env = dict(os.environ, MUJOCO_GL="disable")
    env.pop("PYOPENGL_PLATFORM", None)
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "knee_testbed",
            "run",
            "--controller",
            "pid",
            "--duration",
            "0.5",
            "--out",
            str(out),
            "--quiet",
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert done.returncode == 2
    lines = [line for line in done.stderr.splitlines() if line.startswith("knee-testbed: error")]
    assert len(lines) == 1 and "libegl1" in lines[0], done.stderr
    assert "Traceback" not in done.stderr
    assert not out.exists()
