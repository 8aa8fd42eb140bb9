"""A servo hand on a pseudo-terminal: answers the real protocols as the servos of a hand file.

- :class:`Emulator` (``emulator.py``): the pty and its thread; start/stop, inspection, test hooks.
- :class:`EmulatedServoSpec` (``spec.py``): what one servo is.
- :class:`EmulatedServo` (``servo.py``): its memory, firmware write rules, motion, recorded writes.
- ``firmware.py``: each protocol's request -> replies; ``models.py``: per-model and per-protocol data.
- ``faults.py``: the ``--faults`` spec (:func:`parse_faults`) and the seeded fault chooser.
"""

from .emulator import Emulator, EmulatorConfigError
from .faults import FaultEvent, FaultSpec, FaultSpecError, parse_faults
from .servo import EmulatedServo, GoalWrite, WriteRecord, WriteResult
from .spec import EmulatedServoSpec, parse_ids

__all__ = [
    "EmulatedServo",
    "EmulatedServoSpec",
    "Emulator",
    "EmulatorConfigError",
    "FaultEvent",
    "FaultSpec",
    "FaultSpecError",
    "GoalWrite",
    "WriteRecord",
    "WriteResult",
    "parse_faults",
    "parse_ids",
]
