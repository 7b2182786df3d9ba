"""Gap identification: the total dead-zone width from logged encoder readings.

Calling the package identifies: ``knee_testbed.identify(folder_or_log, motor_only=...,
out=...)`` is ``knee_testbed.identify.identify`` (a run folder or a log; writes
identified.json and .png only into ``out``). ``excite`` runs a short designed motion that
measures the gap on a ``knee_testbed.load`` environment (a folder only with ``out``).
Beneath them: ``from_encoders`` (motor and knee encoders), ``from_motor`` (command and
motor encoder only), ``identify_folder`` / ``write_identified`` for run folders.
"""

import inspect
import sys
import types

from knee_testbed.identify.api import excite, identify
from knee_testbed.identify.encoders import from_encoders
from knee_testbed.identify.estimate import GapEstimate
from knee_testbed.identify.excite import Excitation
from knee_testbed.identify.files import (
    identify_folder,
    read_log,
    run_model,
    save_excitation,
    write_identified,
)
from knee_testbed.identify.motor import from_motor


class _CallablePackage(types.ModuleType):
    """This package, callable as its ``identify``: once any module of the package is
    imported, ``knee_testbed.identify`` is the package, so ``knee_testbed.identify(...)``
    can only work if the package itself calls the function."""

    __call__ = staticmethod(identify)


sys.modules[__name__].__class__ = _CallablePackage
__signature__ = inspect.signature(identify)  # what help() and inspect show for the call

__all__ = [
    "Excitation",
    "GapEstimate",
    "excite",
    "from_encoders",
    "from_motor",
    "identify",
    "identify_folder",
    "read_log",
    "run_model",
    "save_excitation",
    "write_identified",
]
