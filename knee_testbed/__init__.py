"""knee-testbed: a MuJoCo testbed for controlling the NUSBIP-I knee with gear backlash."""

import contextlib
import ctypes.util
import os

# Headless by default, and chosen before mujoco and dm_control are imported (they pick
# their GL backend then; a backend whose library is missing breaks `import mujoco`).
# Without libEGL or libOSMesa, rendering is disabled and a video request fails with a
# message naming the package to install (knee_testbed.video.gl.gl_context).
if "MUJOCO_GL" not in os.environ:
    if ctypes.util.find_library("EGL"):
        os.environ["MUJOCO_GL"] = "egl"
    elif ctypes.util.find_library("OSMesa"):
        os.environ["MUJOCO_GL"] = "osmesa"
    else:
        os.environ["MUJOCO_GL"] = "disable"
if os.environ["MUJOCO_GL"] in ("egl", "osmesa"):
    os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])

# ruff: noqa: E402

from knee_testbed import plant_library
from knee_testbed.errors import KneeTestbedError, PlantLibraryError

# The drive-train plugin: MJCF that declares it loads from here on. A library that is
# missing or built for another MuJoCo is refused again, as one line, by the first model
# build (knee_testbed.model), so that `import knee_testbed` and `knee-testbed --help` work.
with contextlib.suppress(PlantLibraryError):
    plant_library.load()

from knee_testbed.model import build_model, build_spec
from knee_testbed.params import FIDELITIES, Fidelity, KneeParams
from knee_testbed.physics import KneePhysics
from knee_testbed.task_registry import TaskInfo, task_info
from knee_testbed.tasks import TASKS, load

__version__ = "0.1.0"

__all__ = [
    "FIDELITIES",
    "TASKS",
    "Fidelity",
    "KneeParams",
    "KneeTestbedError",
    "PlantLibraryError",
    "KneePhysics",
    "Result",
    "TaskInfo",
    "build_model",
    "build_spec",
    "excite",
    "identify",
    "load",
    "load_result",
    "rerun",
    "run_experiment",
    "task_info",
]


def __getattr__(name: str):
    """``run_experiment``, ``Result``, ``load_result`` and ``rerun`` (they pull in rendering),
    ``identify`` and ``excite`` (matplotlib) are imported on first use."""
    if name in ("run_experiment", "Result", "load_result", "rerun"):
        from knee_testbed import experiment

        return getattr(experiment, name)
    if name in ("identify", "excite"):
        import importlib

        identification = importlib.import_module("knee_testbed.identify")  # callable: identify()
        return identification if name == "identify" else identification.excite
    raise AttributeError(f"module 'knee_testbed' has no attribute {name!r}")
