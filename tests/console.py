"""The ``knee-testbed`` console as a user runs it: a real process, its exit status and streams."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path


def console(
    *args: str, cwd: Path, timeout: float = 300, env: dict[str, str] | None = None
) -> subprocess.CompletedProcess[str]:
    """``python -m knee_testbed ARGS`` in ``cwd`` (headless GL unless ``env`` says otherwise)."""
    environment = {"MUJOCO_GL": "egl", **os.environ, **(env or {})}
    return subprocess.run(
        [sys.executable, "-m", "knee_testbed", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=timeout,
        env=environment,
    )
