"""Dynamixel Protocol 2.0 packets: build, parse, byte stuffing, and a streaming parser.

Framing (docs/protocols.md §1.1)::

    instruction  FF FF FD 00 | ID | LEN_L LEN_H | INST | params... | CRC_L CRC_H
    status       FF FF FD 00 | ID | LEN_L LEN_H | 55 | ERR | params... | CRC_L CRC_H

LEN counts the bytes after the LEN field, after stuffing. Byte stuffing (§1.2): from INST to the last
param, every ``FF FF FD`` becomes ``FF FF FD FD``; the CRC is computed over the stuffed packet. The
fast sync/bulk read status (one merged packet, ID 0xFE) is not stuffed, as the SDK does not unstuff it.
Multi-byte fields are little-endian.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Literal

from .crc import crc16
from .packets import BadPacket, Inst, Instruction, PacketError, Status, StreamBuffer

HEADER = b"\xff\xff\xfd\x00"
MAX_ID = 0xFC  # highest device ID; 0xFE is broadcast
MAX_LENGTH = 1024  # the SDK rejects status packets with a larger LEN
MIN_STATUS_BYTES = 11

Kind = Literal["instruction", "status"]


def stuff(body: bytes | bytearray) -> bytes:
    """Insert an extra FD after every FF FF FD in ``body`` (INST..last param)."""
    if b"\xff\xff\xfd" not in body:
        return bytes(body)
    out = bytearray()
    for i, b in enumerate(body):
        out.append(b)
        if b == 0xFD and i >= 2 and body[i - 1] == 0xFF and body[i - 2] == 0xFF:
            out.append(0xFD)
    return bytes(out)


def unstuff(body: bytes | bytearray) -> bytes:
    """Remove the FD that stuffing inserted after every FF FF FD in ``body``."""
    if b"\xff\xff\xfd\xfd" not in body:
        return bytes(body)
    out = bytearray()
    i, n = 0, len(body)
    while i < n:
        b = body[i]
        out.append(b)
        if b == 0xFD and i >= 2 and body[i - 1] == 0xFF and body[i - 2] == 0xFF and i + 1 < n:
            if body[i + 1] == 0xFD:
                i += 1  # skip the inserted FD
        i += 1
    return bytes(out)


def _frame(packet_id: int, body: bytes) -> bytes:
    length = len(body) + 2
    head = HEADER + bytes((packet_id, length & 0xFF, length >> 8))
    crc = crc16(body, crc16(head))
    return head + body + crc.to_bytes(2, "little")


def encode_instruction(packet_id: int, instruction: int, params: bytes | bytearray = b"") -> bytes:
    """A complete instruction packet, stuffed, with its CRC."""
    if not 0 <= packet_id <= 0xFE or packet_id == 0xFD:
        raise ValueError(f"Protocol 2.0 ID {packet_id} is not 0..252 or 254 (broadcast)")
    return _frame(packet_id, stuff(bytes((instruction,)) + bytes(params)))


def encode_status(packet_id: int, error: int, params: bytes | bytearray = b"") -> bytes:
    """A complete status packet (INST 0x55), stuffed, with its CRC."""
    if not 0 <= packet_id <= MAX_ID:
        raise ValueError(f"Protocol 2.0 status ID {packet_id} is not 0..{MAX_ID}")
    return _frame(packet_id, stuff(bytes((Inst.STATUS, error & 0xFF)) + bytes(params)))


def encode_fast_status(blocks: Sequence[tuple[int, int, bytes]]) -> bytes:
    """The merged status of FAST_SYNC_READ / FAST_BULK_READ: ``blocks`` = [(id, error, data)].

    Layout: ``FF FF FD 00 FE LEN 55`` then per servo ``ERR ID data CRC(2)``, each CRC covering every byte
    before it, so the last one is the packet CRC. Total bytes = 8 + Σ(len(data) + 4). Not stuffed.
    """
    length = 1 + sum(len(d) + 4 for _, _, d in blocks)
    out = bytearray(HEADER + bytes((0xFE, length & 0xFF, length >> 8, Inst.STATUS)))
    crc = crc16(out)
    for sid, err, data in blocks:
        part = bytes((err & 0xFF, sid)) + bytes(data)
        out += part
        crc = crc16(part, crc)
        out += crc.to_bytes(2, "little")
        crc = crc16(out[-2:], crc)
    return bytes(out)


def instruction_size(packet: Instruction) -> int:
    """Bytes ``packet`` takes on the wire (stuffing included): 10 + params + inserted FDs."""
    return 9 + len(stuff(bytes((packet.instruction,)) + packet.params))


def _find_header(buf: bytearray, start: int = 0) -> int:
    """Index of the next FF FF FD not followed by FD (-1 if none; len-3 if the 4th byte is missing)."""
    i = buf.find(b"\xff\xff\xfd", start)
    while i >= 0 and i + 3 < len(buf) and buf[i + 3] == 0xFD:
        i = buf.find(b"\xff\xff\xfd", i + 1)
    return i


class StreamParser(StreamBuffer):
    """Finds packets in a byte stream: header search, resync on garbage, length and CRC checks.

    ``kind="instruction"`` yields :class:`Instruction` (params unstuffed) and skips status packets;
    ``kind="status"`` yields :class:`Status` and skips instructions. A packet that fails its CRC
    yields a :class:`BadPacket` and the search resumes one byte later. Counters: ``skipped`` (garbage
    bytes dropped), ``bad`` (packets that failed a check).
    """

    def __init__(self, kind: Kind = "instruction", max_length: int = MAX_LENGTH):
        super().__init__(kind, max_length)

    def feed(self, data: bytes | bytearray) -> list[Instruction | Status | BadPacket]:
        """Add bytes; return every complete packet they finish, in order."""
        self._buf += data
        out: list[Instruction | Status | BadPacket] = []
        buf = self._buf
        while True:
            i = _find_header(buf)
            if i < 0:
                keep = 2 if buf.endswith(b"\xff\xff") else 1 if buf.endswith(b"\xff") else 0
                self._drop(len(buf) - keep)
                return out
            if i:
                self._drop(i)
            if len(buf) < 7:
                return out
            pid = buf[4]
            length = buf[5] | buf[6] << 8
            min_len = 3 if self.kind == "instruction" else 4
            id_ok = pid <= MAX_ID or pid == 0xFE
            if buf[3] != 0x00 or not id_ok or not min_len <= length <= self.max_length:
                self._drop(1)
                continue
            total = 7 + length
            if len(buf) < total:
                return out
            raw = bytes(buf[:total])
            if crc16(raw[:-2]) != (raw[-2] | raw[-1] << 8):
                self.bad += 1
                out.append(BadPacket("crc", raw))
                self._drop(1)
                continue
            del buf[:total]
            is_status = raw[7] == Inst.STATUS
            if is_status != (self.kind == "status"):
                self.skipped += total
                continue
            out.append(_decode_body(raw, self.kind))


def _decode_body(raw: bytes, kind: Kind) -> Instruction | Status:
    pid = raw[4]
    body = raw[7:-2]
    if kind == "instruction":
        body = unstuff(body)
        return Instruction(pid, body[0], body[1:])
    if pid != 0xFE:  # the merged fast-read status is not stuffed
        body = unstuff(body)
    if len(body) < 2:
        raise PacketError(f"status packet too short: {raw.hex(' ')}")
    return Status(pid, body[1], body[2:])


def _decode_one(packet: bytes | bytearray, kind: Kind) -> Instruction | Status:
    raw = bytes(packet)
    if not raw.startswith(HEADER):
        raise PacketError(f"no Protocol 2.0 header FF FF FD 00 at the start of {raw[:8].hex(' ')}")
    if len(raw) < 10:
        raise PacketError(f"{len(raw)} bytes is shorter than any Protocol 2.0 packet")
    length = raw[5] | raw[6] << 8
    if len(raw) != 7 + length:
        raise PacketError(f"LEN {length} says {7 + length} bytes, got {len(raw)}")
    crc = raw[-2] | raw[-1] << 8
    if crc16(raw[:-2]) != crc:
        raise PacketError(f"CRC {crc:#06x} does not match {crc16(raw[:-2]):#06x}")
    if (raw[7] == Inst.STATUS) != (kind == "status"):
        raise PacketError(f"expected an {kind} packet, got INST {raw[7]:#04x}")
    return _decode_body(raw, kind)


def decode_instruction(packet: bytes | bytearray) -> Instruction:
    """One complete instruction packet -> :class:`Instruction`; raises PacketError if it is not valid."""
    result = _decode_one(packet, "instruction")
    if not isinstance(result, Instruction):  # pragma: no cover - _decode_one checked the kind
        raise PacketError("not an instruction packet")
    return result


def decode_status(packet: bytes | bytearray) -> Status:
    """One complete status packet -> :class:`Status`; raises PacketError if it is not valid."""
    result = _decode_one(packet, "status")
    if not isinstance(result, Status):  # pragma: no cover - _decode_one checked the kind
        raise PacketError("not a status packet")
    return result


# --- params of each instruction (little-endian 2-byte addresses and lengths) ---------------------


def _u16(value: int) -> bytes:
    return value.to_bytes(2, "little")


def read_params(address: int, length: int) -> bytes:
    return _u16(address) + _u16(length)


def write_params(address: int, data: bytes | bytearray) -> bytes:
    return _u16(address) + bytes(data)


def sync_read_params(address: int, length: int, ids: Iterable[int]) -> bytes:
    return _u16(address) + _u16(length) + bytes(ids)


def sync_write_params(address: int, length: int, items: Iterable[tuple[int, bytes]]) -> bytes:
    out = bytearray(_u16(address) + _u16(length))
    for sid, data in items:
        if len(data) != length:
            raise ValueError(f"sync write data for ID {sid} has {len(data)} bytes, not {length}")
        out.append(sid)
        out += data
    return bytes(out)


def bulk_read_params(items: Iterable[tuple[int, int, int]]) -> bytes:
    """``items`` = [(id, address, length)]."""
    return b"".join(bytes((sid,)) + _u16(a) + _u16(n) for sid, a, n in items)


def bulk_write_params(items: Iterable[tuple[int, int, bytes]]) -> bytes:
    """``items`` = [(id, address, data)]."""
    return b"".join(bytes((sid,)) + _u16(a) + _u16(len(d)) + bytes(d) for sid, a, d in items)


def parse_read(params: bytes) -> tuple[int, int]:
    """READ params -> (address, length)."""
    if len(params) != 4:
        raise PacketError(f"READ has {len(params)} param bytes, not 4")
    return params[0] | params[1] << 8, params[2] | params[3] << 8


def parse_write(params: bytes) -> tuple[int, bytes]:
    """WRITE / REG_WRITE params -> (address, data)."""
    if len(params) < 3:
        raise PacketError(f"WRITE has {len(params)} param bytes, at least 3 needed")
    return params[0] | params[1] << 8, bytes(params[2:])


def parse_sync_read(params: bytes) -> tuple[int, int, list[int]]:
    """SYNC_READ / FAST_SYNC_READ params -> (address, length, ids)."""
    if len(params) < 5:
        raise PacketError(f"SYNC_READ has {len(params)} param bytes, at least 5 needed")
    return params[0] | params[1] << 8, params[2] | params[3] << 8, list(params[4:])


def parse_sync_write(params: bytes) -> tuple[int, int, list[tuple[int, bytes]]]:
    """SYNC_WRITE params -> (address, length, [(id, data)])."""
    if len(params) < 4:
        raise PacketError(f"SYNC_WRITE has {len(params)} param bytes, at least 4 needed")
    address, length = params[0] | params[1] << 8, params[2] | params[3] << 8
    rest = params[4:]
    step = length + 1
    if length == 0 or len(rest) % step:
        raise PacketError(f"SYNC_WRITE data of {len(rest)} bytes is not a multiple of 1 + {length}")
    return address, length, [(rest[i], bytes(rest[i + 1 : i + step])) for i in range(0, len(rest), step)]


def parse_bulk_read(params: bytes) -> list[tuple[int, int, int]]:
    """BULK_READ / FAST_BULK_READ params -> [(id, address, length)]."""
    if not params or len(params) % 5:
        raise PacketError(f"BULK_READ has {len(params)} param bytes, not a multiple of 5")
    return [
        (params[i], params[i + 1] | params[i + 2] << 8, params[i + 3] | params[i + 4] << 8)
        for i in range(0, len(params), 5)
    ]


def parse_bulk_write(params: bytes) -> list[tuple[int, int, bytes]]:
    """BULK_WRITE params -> [(id, address, data)]."""
    out, i = [], 0
    while i < len(params):
        if i + 5 > len(params):
            raise PacketError("BULK_WRITE ends inside an item header")
        sid, address, n = params[i], params[i + 1] | params[i + 2] << 8, params[i + 3] | params[i + 4] << 8
        if i + 5 + n > len(params):
            raise PacketError(f"BULK_WRITE item for ID {sid} wants {n} bytes past the end")
        out.append((sid, address, bytes(params[i + 5 : i + 5 + n])))
        i += 5 + n
    return out
