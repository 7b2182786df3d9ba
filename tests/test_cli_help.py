"""Every command's --help prints, exit 0: argparse formats help strings with %."""

from __future__ import annotations

import argparse
import contextlib
import io

import pytest

from knee_testbed.cli import COMMANDS, main


def _nested_commands() -> list[list[str]]:
    from knee_testbed.cli import build_parser

    found: list[list[str]] = [[]]
    parser = build_parser()
    stack: list[tuple[list[str], argparse.ArgumentParser]] = [([], parser)]
    while stack:
        prefix, each = stack.pop()
        for action in each._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, child in action.choices.items():
                    found.append([*prefix, name])
                    stack.append(([*prefix, name], child))
    return found


def test_the_walk_finds_every_command() -> None:
    names = {tuple(path) for path in _nested_commands()}
    assert {(name,) for name in COMMANDS} <= names
    assert ("thesis", "ch4") in names


@pytest.mark.parametrize("path", _nested_commands(), ids=lambda p: " ".join(p) or "top")
def test_help_prints(path: list[str]) -> None:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), pytest.raises(SystemExit) as stop:
        main([*path, "--help"])
    assert stop.value.code == 0
    assert "usage: knee-testbed" in out.getvalue()
