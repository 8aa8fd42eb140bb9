"""Dynamixel Protocol 1.0 packets, whose framing Feetech SCS/STS share: build, parse, stream parser.

Framing (docs/protocols.md §2, §3.1)::

    instruction  FF FF | ID | LEN | INST | params... | CHK
    status       FF FF | ID | LEN | ERR  | params... | CHK      LEN = len(params) + 2

``CHK = ~(ID + LEN + INST/ERR + Σparams) & 0xFF``. No byte stuffing. Addresses and lengths are one
byte. Data byte order is the servo's (Dynamixel and Feetech STS: little-endian; Feetech SCS:
big-endian), which is the caller's business: these functions move bytes.

Instructions: PING, READ, WRITE, REG_WRITE, ACTION, SYNC_WRITE (both); SYNC_READ (Feetech only; not in
Dynamixel 1.0).
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Literal

from .crc import checksum
from .packets import BadPacket, Instruction, PacketError, Status, StreamBuffer

HEADER = b"\xff\xff"
MAX_ID = 0xFD  # the SDKs reject a status ID above this; 0xFE is broadcast
MAX_LENGTH = 250  # the SDKs reject a larger LEN
MIN_STATUS_BYTES = 6

Kind = Literal["instruction", "status"]


def _frame(packet_id: int, code: int, params: bytes) -> bytes:
    length = len(params) + 2
    if length > MAX_LENGTH:
        raise ValueError(f"packet of {len(params)} param bytes exceeds LEN {MAX_LENGTH}")
    body = bytes((packet_id, length, code)) + params
    return HEADER + body + bytes((checksum(body),))


def encode_instruction(packet_id: int, instruction: int, params: bytes | bytearray = b"") -> bytes:
    """A complete instruction packet with its checksum."""
    if not 0 <= packet_id <= 0xFE:
        raise ValueError(f"ID {packet_id} is not 0..253 or 254 (broadcast)")
    return _frame(packet_id, instruction, bytes(params))


def encode_status(packet_id: int, error: int, params: bytes | bytearray = b"") -> bytes:
    """A complete status packet with its checksum. ``error`` must be 0..0x7F (the SDKs reject more)."""
    if not 0 <= packet_id <= MAX_ID:
        raise ValueError(f"status ID {packet_id} is not 0..{MAX_ID}")
    if not 0 <= error <= 0x7F:
        raise ValueError(f"status error byte {error:#x} is not 0..0x7f")
    return _frame(packet_id, error, bytes(params))


def instruction_size(packet: Instruction) -> int:
    """Bytes ``packet`` takes on the wire: 6 + params."""
    return 6 + len(packet.params)


class StreamParser(StreamBuffer):
    """Finds packets in a byte stream: header search, resync on garbage, length and checksum checks.

    The framing does not tell instructions from statuses, so ``kind`` only picks what is returned
    (:class:`Instruction` or :class:`Status`) and which IDs are valid (broadcast only for
    instructions). A failed checksum yields a :class:`BadPacket` and the search resumes one byte later.
    """

    def __init__(self, kind: Kind = "instruction", max_length: int = MAX_LENGTH):
        super().__init__(kind, max_length)

    def feed(self, data: bytes | bytearray) -> list[Instruction | Status | BadPacket]:
        """Add bytes; return every complete packet they finish, in order."""
        self._buf += data
        buf = self._buf
        out: list[Instruction | Status | BadPacket] = []
        status = self.kind == "status"
        while True:
            i = buf.find(HEADER)
            if i < 0:
                self._drop(len(buf) - (1 if buf.endswith(b"\xff") else 0))
                return out
            if i:
                self._drop(i)
            if len(buf) < 4:
                return out
            pid, length = buf[2], buf[3]
            id_ok = pid <= MAX_ID or (pid == 0xFE and not status)
            if not id_ok or not 2 <= length <= self.max_length:
                self._drop(1)
                continue
            total = length + 4
            if len(buf) < total:
                return out
            if status and buf[4] > 0x7F:
                self._drop(1)
                continue
            raw = bytes(buf[:total])
            if checksum(raw[2:-1]) != raw[-1]:
                self.bad += 1
                out.append(BadPacket("checksum", raw))
                self._drop(1)
                continue
            del buf[:total]
            out.append(_decode_body(raw, self.kind))


def _decode_body(raw: bytes, kind: Kind) -> Instruction | Status:
    if kind == "instruction":
        return Instruction(raw[2], raw[4], raw[5:-1])
    return Status(raw[2], raw[4], raw[5:-1])


def _decode_one(packet: bytes | bytearray, kind: Kind) -> Instruction | Status:
    raw = bytes(packet)
    if not raw.startswith(HEADER):
        raise PacketError(f"no header FF FF at the start of {raw[:6].hex(' ')}")
    if len(raw) < 6:
        raise PacketError(f"{len(raw)} bytes is shorter than any packet (6)")
    if len(raw) != raw[3] + 4:
        raise PacketError(f"LEN {raw[3]} says {raw[3] + 4} bytes, got {len(raw)}")
    if checksum(raw[2:-1]) != raw[-1]:
        raise PacketError(f"checksum {raw[-1]:#04x} does not match {checksum(raw[2:-1]):#04x}")
    return _decode_body(raw, kind)


def decode_instruction(packet: bytes | bytearray) -> Instruction:
    """One complete packet -> :class:`Instruction`; raises PacketError if it is not valid."""
    result = _decode_one(packet, "instruction")
    if not isinstance(result, Instruction):  # pragma: no cover
        raise PacketError("not an instruction packet")
    return result


def decode_status(packet: bytes | bytearray) -> Status:
    """One complete packet -> :class:`Status`; raises PacketError if it is not valid."""
    result = _decode_one(packet, "status")
    if not isinstance(result, Status):  # pragma: no cover
        raise PacketError("not a status packet")
    return result


# --- params of each instruction (one-byte addresses and lengths) ---------------------------------


def read_params(address: int, length: int) -> bytes:
    return bytes((address, length))


def write_params(address: int, data: bytes | bytearray) -> bytes:
    return bytes((address,)) + bytes(data)


def sync_read_params(address: int, length: int, ids: Iterable[int]) -> bytes:
    """Feetech SYNC_READ: ``addr L id1 .. idN``."""
    return bytes((address, length)) + bytes(ids)


def sync_write_params(address: int, length: int, items: Iterable[tuple[int, bytes]]) -> bytes:
    out = bytearray((address, length))
    for sid, data in items:
        if len(data) != length:
            raise ValueError(f"sync write data for ID {sid} has {len(data)} bytes, not {length}")
        out.append(sid)
        out += data
    return bytes(out)


def parse_read(params: bytes) -> tuple[int, int]:
    if len(params) != 2:
        raise PacketError(f"READ has {len(params)} param bytes, not 2")
    return params[0], params[1]


def parse_write(params: bytes) -> tuple[int, bytes]:
    if len(params) < 2:
        raise PacketError(f"WRITE has {len(params)} param bytes, at least 2 needed")
    return params[0], bytes(params[1:])


def parse_sync_read(params: bytes) -> tuple[int, int, list[int]]:
    if len(params) < 3:
        raise PacketError(f"SYNC_READ has {len(params)} param bytes, at least 3 needed")
    return params[0], params[1], list(params[2:])


def parse_sync_write(params: bytes) -> tuple[int, int, list[tuple[int, bytes]]]:
    if len(params) < 2:
        raise PacketError(f"SYNC_WRITE has {len(params)} param bytes, at least 2 needed")
    address, length = params[0], params[1]
    rest = params[2:]
    step = length + 1
    if length == 0 or len(rest) % step:
        raise PacketError(f"SYNC_WRITE data of {len(rest)} bytes is not a multiple of 1 + {length}")
    return address, length, [(rest[i], bytes(rest[i + 1 : i + step])) for i in range(0, len(rest), step)]
