"""The examples run as a user runs them: the script as a process, the notebook cell by cell
in a Jupyter kernel (nbclient), each writing its comparison and plot."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # see pyproject.toml's markers

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def assert_compared(folder: Path) -> None:
    """The comparison folder of pid, robust and the zero baseline, and a PNG plot."""
    runs = folder / "comparison" / "runs"
    assert sorted(path.name for path in runs.iterdir()) == ["pid", "robust", "zero"]
    assert (folder / "comparison" / "summary.csv").is_file()
    assert (folder / "tracking.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_compare_and_plot_script(tmp_path):
    out = tmp_path / "out"
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / "compare_and_plot.py"), str(out)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=600,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr
    verdicts = done.stdout.splitlines()[:3]
    assert [line.split()[0] for line in verdicts] == ["pid", "robust", "zero"]
    assert all("RMS" in line and "deg" in line for line in verdicts), verdicts
    assert_compared(out)


def test_first_hour_notebook(tmp_path, monkeypatch):
    import nbclient
    import nbformat

    # The notebook writes into a new temporary folder: here, one under tmp_path.
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    notebook = nbformat.read(EXAMPLES / "first_hour.ipynb", as_version=4)
    assert sum(cell.cell_type == "markdown" for cell in notebook.cells) >= 5
    client = nbclient.NotebookClient(
        notebook, timeout=600, kernel_name="python3", resources={"metadata": {"path": tmp_path}}
    )
    client.execute()
    outputs = "".join(
        output.get("text", "") for cell in notebook.cells for output in cell.get("outputs", [])
    )
    assert "bit-identical: True" in outputs
    assert "RMS tracking error" in outputs
    (folder,) = tmp_path.glob("knee-first-hour-*")
    assert (folder / "pid" / "timeseries.parquet").is_file()
    assert (folder / "pid-again" / "timeseries.parquet").is_file()
    assert_compared(folder)
