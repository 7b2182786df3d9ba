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
    "Comparison",
    "Fidelity",
    "KneeParams",
    "KneeTestbedError",
    "PlantLibraryError",
    "KneePhysics",
    "Report",
    "Result",
    "SweepPlan",
    "SweepSummary",
    "TaskInfo",
    "build_model",
    "build_spec",
    "compare",
    "excite",
    "identify",
    "load",
    "load_result",
    "plan_sweep",
    "report",
    "rerun",
    "run_experiment",
    "run_sweep",
    "task_info",
]

_LAZY = {
    "run_experiment": "knee_testbed.experiment",
    "Result": "knee_testbed.experiment",
    "load_result": "knee_testbed.experiment",
    "rerun": "knee_testbed.experiment",
    "compare": "knee_testbed.comparison",
    "Comparison": "knee_testbed.comparison",
    "report": "knee_testbed.redraw",
    "Report": "knee_testbed.redraw",
    "run_sweep": "knee_testbed.sweep.study",
    "plan_sweep": "knee_testbed.sweep.study",
    "SweepPlan": "knee_testbed.sweep.study",
    "SweepSummary": "knee_testbed.sweep.runner",
    "identify": "knee_testbed.identify",
    "excite": "knee_testbed.identify",
}
"""Public name -> its module, imported on first use (they pull in rendering)."""


def __getattr__(name: str):
    """The names of ``_LAZY`` (runs, comparisons, reports, sweeps, identification) are
    imported on first use: they pull in rendering or matplotlib."""
    if name in _LAZY:
        import importlib

        module = importlib.import_module(_LAZY[name])
        # The identify package is callable as its identify() (a module attribute of that
        # name would be replaced by the subpackage as soon as it is imported).
        return module if name == "identify" else getattr(module, name)
    raise AttributeError(f"module 'knee_testbed' has no attribute {name!r}")
