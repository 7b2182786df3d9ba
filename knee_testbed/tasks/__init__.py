"""The knee's dm_control tasks: one module each, registered beside its class.

``load(task, fidelity=..., params=..., seed=...)`` returns a ``control.Environment`` (a
``KneeEnvironment``), as dm_control's suite does; ``TASKS`` lists the task names and
``task_info`` what each takes. Each module of this package other than ``knee`` (the common
base and ``load``), ``environment`` (``KneeEnvironment``) and ``registry`` is a task: its class registers itself with ``registry.register``, so adding a
task is adding its module.
"""

import importlib
import pkgutil

from knee_testbed.tasks.knee import OBSERVATION_KEYS, KneeTask, load
from knee_testbed.tasks.registry import TaskInfo, register, task_info, task_names

# Importing every module of the package registers its task; they are not named here, so
# that a new task needs no line but its own module.
for _module in pkgutil.iter_modules(__path__):
    importlib.import_module(f"{__name__}.{_module.name}")


def __getattr__(name: str):
    """``TASKS``: the registered tasks' names, read from the registry at each access."""
    if name == "TASKS":
        return task_names()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "OBSERVATION_KEYS",
    "TASKS",
    "KneeTask",
    "TaskInfo",
    "load",
    "register",
    "task_info",
    "task_names",
]
