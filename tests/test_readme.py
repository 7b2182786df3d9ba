"""The README's Python examples run as a newcomer copies them (shortened: 0.5 s runs)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"

pytestmark = pytest.mark.slow


def examples() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(), re.S)


def shortened(code: str) -> str:
    """The example with every run 0.5 s long and one seed, so that the test stays quick."""
    code = re.sub(r"duration=\d+(\.\d+)?", "duration=0.5", code)
    return re.sub(r"seeds=\d+", "seeds=1", code)


def test_the_readme_has_its_examples():
    assert len(examples()) >= 2
    assert any("def proportional" in code for code in examples())


def test_the_readme_examples_run_in_order(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for index, code in enumerate(examples()):
        exec(compile(shortened(code), f"README example {index + 1}", "exec"), namespace)
    comparison = namespace["comparison"]
    assert set(comparison.controllers) >= {"pid"}
    assert any("proportional" in name for name in comparison.verdicts)
    assert "RMS" in capsys.readouterr().out or namespace["result"].metrics["rms_error"] > 0
    assert not any(tmp_path.iterdir())  # nothing written without out=
