"""Bus backends by protocol name, imported only when used (so ``import bridge`` never imports a
vendor SDK).

``BUSES`` maps a protocol name to ``(module, class name)``; ``PROTOCOL_CHOICES`` is the list for a
CLI's ``choices=``. ``bus_class(name)`` imports one backend; ``create_bus(...)`` builds a bus without
opening it; ``open_bus(...)`` builds and opens it (use it as a context manager to close it).
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping

from bridge.buses.base import Bus
from bridge.errors import BusError
from bridge.servo_models import ServoModel

__all__ = ["BUSES", "PROTOCOL_CHOICES", "bus_class", "create_bus", "open_bus"]

BUSES: dict[str, tuple[str, str]] = {
    "mock": ("bridge.buses.mock", "MockBus"),
    "dynamixel1": ("bridge.buses.dynamixel", "Dynamixel1Bus"),
    "dynamixel2": ("bridge.buses.dynamixel", "Dynamixel2Bus"),
    "feetech-sts": ("bridge.buses.feetech", "FeetechSTSBus"),
    "feetech-scs": ("bridge.buses.feetech", "FeetechSCSBus"),
}

PROTOCOL_CHOICES: tuple[str, ...] = tuple(BUSES)


def bus_class(protocol: str) -> type[Bus]:
    """The ``Bus`` subclass for ``protocol``; an unknown name raises ``BusError`` listing the valid
    ones. Imports the backend (and its SDK) on first use."""
    try:
        module, name = BUSES[protocol]
    except KeyError:
        raise BusError(f"unknown bus protocol {protocol!r}; valid: {', '.join(BUSES)}") from None
    try:
        return getattr(importlib.import_module(module), name)
    except ImportError as err:
        raise BusError(
            f"the {protocol} bus needs a package that is not installed ({err.name}): "
            "pip install dynamixel-sdk feetech-servo-sdk"
        ) from err


def create_bus(protocol: str, port: str, baud: int, servos: Mapping[int, ServoModel | str], **kw) -> Bus:
    """A bus for ``protocol``, not yet opened. ``kw`` go to the backend (retries, timeout_s,
    safe_ranges, clock; the mock also takes speed, positions, obstacle...)."""
    return bus_class(protocol)(port, baud, servos, **kw)


def open_bus(protocol: str, port: str, baud: int, servos: Mapping[int, ServoModel | str], **kw) -> Bus:
    """``create_bus(...)`` then ``open()``: an open bus (``with open_bus(...) as bus:`` closes it).
    A missing or busy port raises ``PortError`` and nothing is sent."""
    return create_bus(protocol, port, baud, servos, **kw).open()
