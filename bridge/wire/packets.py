"""Plain packet data shared by every protocol codec: instruction codes, the broadcast ID, and the
decoded forms of instruction and status packets.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

from ..errors import BridgeError

BROADCAST_ID = 0xFE


class Inst(IntEnum):
    """Instruction codes. Not every protocol has every code (see each codec's docstring)."""

    PING = 0x01
    READ = 0x02
    WRITE = 0x03
    REG_WRITE = 0x04
    ACTION = 0x05
    FACTORY_RESET = 0x06
    REBOOT = 0x08
    CLEAR = 0x10
    STATUS = 0x55  # Protocol 2.0 status packets carry this in the INST position
    SYNC_READ = 0x82
    SYNC_WRITE = 0x83
    FAST_SYNC_READ = 0x8A
    BULK_READ = 0x92
    BULK_WRITE = 0x93
    FAST_BULK_READ = 0x9A


@dataclass(frozen=True)
class Instruction:
    """An instruction packet: ``id`` (0xFE = broadcast), instruction code, params (unstuffed)."""

    id: int
    instruction: int
    params: bytes = b""


@dataclass(frozen=True)
class Status:
    """A status packet: ``id``, the error byte, params (unstuffed)."""

    id: int
    error: int
    params: bytes = b""


@dataclass(frozen=True)
class BadPacket:
    """Bytes that looked like a packet but failed a check (``reason``: 'crc', 'checksum', ...)."""

    reason: str
    raw: bytes


class PacketError(BridgeError, ValueError):
    """A byte string is not a valid packet of the protocol (wrong header, length or CRC)."""


class StreamBuffer:
    """What every stream parser keeps: the bytes not yet parsed and two counters.

    ``skipped``: garbage bytes dropped while searching for a header; ``bad``: packets that failed a
    check. Subclasses implement ``feed(data) -> list`` for their framing. ``kind`` picks what a
    parser returns (instructions, as the emulator reads them, or statuses, as a client does).
    """

    def __init__(self, kind: str = "instruction", max_length: int = 0):
        if kind not in ("instruction", "status"):
            raise ValueError(f"kind must be 'instruction' or 'status', not {kind!r}")
        self.kind = kind
        self.max_length = max_length
        self.skipped = 0
        self.bad = 0
        self._buf = bytearray()

    @property
    def pending(self) -> int:
        """Bytes held back waiting for the rest of a packet."""
        return len(self._buf)

    def clear(self) -> None:
        """Forget a partial packet (e.g. after a silence on the line)."""
        self.skipped += len(self._buf)
        self._buf.clear()

    def _drop(self, n: int) -> None:
        del self._buf[:n]
        self.skipped += n
