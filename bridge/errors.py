"""One error hierarchy for the bridge. Expected failures subclass ``BridgeError``; the CLI prints
them as one line and exits 2. Anything else is a bug and keeps its traceback.

Messages name what a user needs to act: the servo ID *and* its joint, the value, and the limit.
"""

from __future__ import annotations

from sim.infra.errors import ConfigError


class BridgeError(Exception):
    """Base of every expected bridge failure."""


class HandFileError(BridgeError, ConfigError):
    """A hand file is wrong (``file:line: field: problem``); may hold several problems, one a line."""

    def __init__(self, message: str, *, key: str | None = None, where: str | None = None):
        ConfigError.__init__(self, message, key=key, where=where)


class BusError(BridgeError):
    """Talking to a bus failed."""

    def __init__(self, message: str, *, servo_id: int | None = None, joint: str | None = None):
        self.servo_id = servo_id
        self.joint = joint
        super().__init__(message)


class PortError(BusError, OSError):
    """A serial port is missing, busy or vanished. ``port`` names it where known."""

    port: str | None = None


class BusTimeoutError(BusError, TimeoutError):
    """A servo did not answer within the bus's retry budget."""


class ServoFaultError(BusError):
    """A servo reports a hardware fault (overload, overheating, voltage...)."""


class SafetyError(BridgeError):
    """A command was refused because it would break a limit (never reaches a bus)."""


class LogFormatError(BridgeError, ConfigError):
    """A trajectory log cannot be used (missing columns, NaN, time going backwards...)."""

    def __init__(self, message: str, *, key: str | None = None, where: str | None = None):
        ConfigError.__init__(self, message, key=key, where=where)


class LogWriteError(BridgeError):
    """The drive log could not be written during a run (disk full, file too large): the run stopped
    with torque off; the rows already written are kept."""
