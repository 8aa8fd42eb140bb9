"""Checksums of the servo wire protocols.

- ``crc16``: Dynamixel Protocol 2.0. Polynomial 0x8005, MSB first, init 0, no reflection, no final
  XOR (CRC-16/BUYPASS); ``crc16(b"123456789") == 0xFEE8``. Sent little-endian after the packet.
- ``checksum``: Dynamixel Protocol 1.0 and Feetech SCS/STS, ``~(ID + LEN + INST + Σparams) & 0xFF``.
"""

from __future__ import annotations

from collections.abc import Iterable

POLY = 0x8005


def _make_table(poly: int) -> tuple[int, ...]:
    table = []
    for top in range(256):
        crc = top << 8
        for _ in range(8):
            crc = ((crc << 1) ^ poly) if crc & 0x8000 else (crc << 1)
        table.append(crc & 0xFFFF)
    return tuple(table)


CRC16_TABLE: tuple[int, ...] = _make_table(POLY)


def crc16(data: bytes | bytearray | memoryview, crc: int = 0) -> int:
    """CRC-16/BUYPASS of ``data``; pass a previous result as ``crc`` to continue over more bytes."""
    table = CRC16_TABLE
    for b in data:
        crc = ((crc << 8) & 0xFFFF) ^ table[((crc >> 8) ^ b) & 0xFF]
    return crc


def checksum(body: Iterable[int]) -> int:
    """Protocol 1.0 / Feetech checksum of ``body`` = ID, LEN, INST/ERR and the params (not the FF FF)."""
    return ~sum(body) & 0xFF
