"""Sphinx configuration: the API reference from the numpydoc docstrings, and the guides."""

from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MUJOCO_GL", "disable")  # the reference renders nothing


def _documented_elsewhere() -> set[str]:
    """``module.name`` patterns of what each module imports (``Path``, ``Any``: Sphinx
    processes those members' docstrings too, and they are documented where they come
    from), and of dataclass fields (their class's Parameters section states them)."""
    import dataclasses
    import importlib
    import pkgutil
    import re

    patterns = set()
    for package_name in ("knee_testbed", "controllers"):
        package = importlib.import_module(package_name)
        names = [package_name]
        names += [m.name for m in pkgutil.walk_packages(package.__path__, package_name + ".")]
        for name in names:
            if name.endswith("__main__"):
                continue
            module = importlib.import_module(name)
            for attr, value in vars(module).items():
                home = getattr(value, "__module__", None)
                if home is not None and home != name and not attr.startswith("__"):
                    patterns.add(f"^{re.escape(name)}\\.{re.escape(attr)}$")
                elif dataclasses.is_dataclass(value) and isinstance(value, type):
                    for field in dataclasses.fields(value):
                        patterns.add(f"^{re.escape(name)}\\.{attr}\\.{field.name}$")
    return patterns


project = "knee-testbed"
author = "knee-testbed developers"
extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "numpydoc",
    "myst_parser",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build"]
autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": True, "show-inheritance": True, "ignore-module-all": True}
autodoc_typehints = "none"  # the numpydoc sections state the types
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
# Every public function and class documents its parameters and what it returns; a
# missing section is a warning, and `make docs` turns warnings into errors.
numpydoc_validation_checks = {"GL08", "PR01", "PR02", "RT01"}
numpydoc_validation_exclude = {r"\.__init__$", r"\.__call__$", *_documented_elsewhere()}
myst_heading_anchors = 2
html_theme = "alabaster"
html_title = "knee-testbed"
suppress_warnings = ["myst.xref_missing"]


def _plain_bars(app, what, name, obj, options, lines) -> None:
    """The docstrings write absolute values as plain text, ``|u|``; reStructuredText would
    read them as substitutions."""
    lines[:] = [line.replace("|", "\\|") for line in lines]


def setup(app) -> None:
    app.connect("autodoc-process-docstring", _plain_bars)
