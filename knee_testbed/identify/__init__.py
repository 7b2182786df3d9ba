"""Gap identification: the total dead-zone width from logged encoder readings.

``from_encoders`` (motor and knee encoders), ``from_motor`` (command and motor encoder
only), ``identify_folder`` / ``write_identified`` for run folders, and ``excite``, a
short designed motion that measures the gap on a ``knee_testbed.load`` environment.
"""

from knee_testbed.identify.encoders import from_encoders
from knee_testbed.identify.estimate import GapEstimate
from knee_testbed.identify.excite import Excitation, excite
from knee_testbed.identify.files import (
    identify_folder,
    read_log,
    run_model,
    save_excitation,
    write_identified,
)
from knee_testbed.identify.motor import from_motor

__all__ = [
    "Excitation",
    "GapEstimate",
    "excite",
    "from_encoders",
    "from_motor",
    "identify_folder",
    "read_log",
    "run_model",
    "save_excitation",
    "write_identified",
]
