"""Sphinx configuration: the API reference from the numpydoc docstrings, and the guides."""

from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MUJOCO_GL", "disable")  # the reference renders nothing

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
numpydoc_validation_exclude = {r"\.__init__$", r"\.__call__$"}
myst_heading_anchors = 2
html_theme = "alabaster"
html_title = "knee-testbed"
suppress_warnings = ["myst.xref_missing"]
