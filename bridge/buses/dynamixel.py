"""Dynamixel buses through ``dynamixel_sdk``: Protocol 2.0 (X series) and Protocol 1.0 (AX-12A).

Per cycle, goals go out as one SYNC_WRITE (``GroupSyncWrite``); positions and currents come back
with one SYNC_READ (``GroupSyncRead``'s request; the replies are collected by ID, see ``sdkbus``)
on Protocol 2.0. Protocol 1.0 has no SYNC_READ, so each servo is read with its own READ. The SDK's
``GroupBulkRead`` is not used: under Protocol 1.0 it is broken in SDK 4.1.0 (docs/protocols.md §2).

Status error byte: Protocol 2.0 carries an error number (bits 0-6: an instruction the servo
refused) and an alert bit (bit 7: a hardware fault, whose names are read from Hardware Error Status,
register 70). Protocol 1.0 carries a bit mask; voltage, overheating and overload are faults, the
other bits (angle limit, range, checksum, instruction) are refusals.

Writes that want an answer assume the factory Status Return Level (2: every instruction answers).
"""

from __future__ import annotations

from types import ModuleType
from typing import ClassVar

import dynamixel_sdk
from dynamixel_sdk.protocol2_packet_handler import Protocol2PacketHandler

from bridge.buses.base import StatusDecode
from bridge.buses.sdkbus import SerialSdkBus
from bridge.servo_models import Register, ServoModel
from bridge.wire.crc import crc16

__all__ = ["Dynamixel1Bus", "Dynamixel2Bus", "DynamixelBus"]

# Protocol 2.0 status error numbers (docs/protocols.md §1.4).
P2_ERROR_NUMBERS = {
    0x01: "result fail",
    0x02: "instruction error",
    0x03: "CRC error",
    0x04: "data range error",
    0x05: "data length error",
    0x06: "data limit error",
    0x07: "access error",
}
P2_ALERT = 0x80
# Protocol 1.0 error bits that are hardware faults; the others say the instruction was refused.
P1_FAULT_BITS = 0x01 | 0x04 | 0x20  # input voltage, overheating, overload


class _Protocol2Handler(Protocol2PacketHandler):
    """The SDK's Protocol 2.0 packet handler; only its CRC differs: the same CRC-16 (poly 0x8005),
    computed with a table built once instead of on every call (it runs for every packet)."""

    def updateCRC(self, crc_accum, data_blk_ptr, data_blk_size):  # noqa: N802 - SDK method name
        return crc16(data_blk_ptr[:data_blk_size], crc_accum)


class DynamixelBus(SerialSdkBus):
    """A Dynamixel bus; use ``Dynamixel2Bus`` or ``Dynamixel1Bus`` (registry: dynamixel2/dynamixel1).
    Constructor: see ``Bus``."""

    protocol_version: ClassVar[float] = 2.0

    def _sdk(self) -> ModuleType:
        return dynamixel_sdk

    def _new_packet_handler(self):
        return dynamixel_sdk.PacketHandler(self.protocol_version)

    def _ping(self, servo_id: int) -> int | None:
        number, result, error = self._ph.ping(self._port, servo_id)
        if result != dynamixel_sdk.COMM_SUCCESS:
            self._record_failure(servo_id, self._why(result))
            return None
        self._record_status(servo_id, error)
        return number


class Dynamixel2Bus(DynamixelBus):
    """Dynamixel Protocol 2.0 (XL330-M288, XM430-W350): sync write + sync read."""

    protocol = "dynamixel2"
    protocol_version = 2.0
    id_range = range(0, 253)  # 0..252 (0xFC); 0xFD is never used, 0xFE is broadcast
    has_sync_read = True
    has_fast_sync_read = True
    has_broadcast_ping = True
    _ID_AT, _ERROR_AT, _DATA_AT = 4, 8, 9

    def _broadcast_ping(self) -> dict[int, int]:
        # the SDK's broadcastPing: PING to 0xFE, then every status until its timeout (about
        # 3 ms x 253 IDs + the bytes' time): {id: [model number, firmware]}
        found, _result = self._ph.broadcastPing(self._port)
        return {int(sid): int(v[0]) for sid, v in found.items()}

    _SYNC_READ_ARGS = (False,)  # fast_option off: a plain SYNC_READ, as GroupSyncRead.txPacket sends

    def _new_packet_handler(self):
        return _Protocol2Handler()

    def _rx(self) -> tuple[list[int], int]:
        return self._ph.rxPacket(self._port, False)

    def _data_length(self, packet: list[int]) -> int:
        return (packet[5] | packet[6] << 8) - 4  # LEN counts INST, ERR, data, CRC (after unstuffing)

    def _fast_sync_read(self, reg: Register, ids: list[int]) -> dict[int, int | None]:
        """FAST_SYNC_READ (0x8A): the request GroupSyncRead.fastSyncReadTxPacket sends, and ONE merged
        status ``FF FF FD 00 FE LEN 55`` + per servo ``[ERR ID data CRC]`` (the last CRC is the packet's,
        checked by the SDK's receiver; the packet is not stuffed). Each servo's part is taken by the
        ID it carries; a servo whose part is missing costs only its own value."""
        sdk = dynamixel_sdk
        sent = self._ph.syncReadTx(self._port, reg.address, reg.size, list(ids), len(ids), True)
        out: dict[int, int | None] = dict.fromkeys(ids)
        if sent != sdk.COMM_SUCCESS:
            for sid in ids:
                self._record_failure(sid, f"read request not sent: {self._why(sent)}")
            return out
        why = "no reply (timeout)"
        for _ in range(3):  # the merged status, after at most a stray packet or a corrupt chunk
            packet, result = self._ph.rxPacket(self._port, True)
            if result == sdk.COMM_RX_TIMEOUT:
                break
            parts = _fast_parts(packet, reg.size) if result == sdk.COMM_SUCCESS else None
            if parts is None or not {sid for sid, _, _ in parts} <= out.keys():
                # corrupt, or a late merged status of another length or other servos (its part CRCs
                # do not fall where this read's do): skipped, never decoded as this read's values
                why = "no valid reply (a corrupt or stray packet was seen)"
                continue
            for sid, error, data in parts:
                if out[sid] is None:
                    self._status_seen[sid] = error  # _record_status
                    model = self.servos.get(sid)
                    order = model.byte_order if model else self.byte_order
                    out[sid] = int.from_bytes(data, order)  # type: ignore[arg-type]
            break
        for sid, value in out.items():
            if value is None:
                self._record_failure(
                    sid, why if why != "no reply (timeout)" else "no part in the fast sync read reply"
                )
        return out

    def _decode_status(self, model: ServoModel, error_byte: int) -> StatusDecode:
        number = error_byte & 0x7F
        errors = (P2_ERROR_NUMBERS.get(number, f"error {number}"),) if number else ()
        return StatusDecode(errors=errors, detail=bool(error_byte & P2_ALERT))


def _fast_parts(packet: list[int], size: int) -> list[tuple[int, int, bytes]] | None:
    """The servos' parts of a merged fast sync read status, [(id, error, data)], or None when it is
    not one of ``size``-byte parts: ID 0xFE, every part ``ERR ID data(size) CRC`` with its CRC over
    every byte before it (the last one is the packet's CRC; ``bridge.wire.protocol2``), no ID twice."""
    part = size + 4
    body = packet[8:]
    if len(packet) < 8 or packet[4] != 0xFE or not body or len(body) % part:
        return None
    raw = bytes(packet)
    out, seen = [], set()
    crc = crc16(raw[:8])
    for k in range(8, len(raw), part):
        end = k + 2 + size
        crc = crc16(raw[k:end], crc)
        if int.from_bytes(raw[end : end + 2], "little") != crc:
            return None
        crc = crc16(raw[end : end + 2], crc)
        sid = raw[k + 1]
        if sid in seen:
            return None
        seen.add(sid)
        out.append((sid, raw[k], raw[k + 2 : end]))
    return out


class Dynamixel1Bus(DynamixelBus):
    """Dynamixel Protocol 1.0 (AX-12A): sync write + one READ per servo (no SYNC_READ in 1.0)."""

    protocol = "dynamixel1"
    protocol_version = 1.0
    id_range = range(0, 254)  # 0..253; 0xFE is broadcast
    has_sync_read = False
    _ID_AT, _ERROR_AT, _DATA_AT = 2, 4, 5

    def _rx(self) -> tuple[list[int], int]:
        return self._ph.rxPacket(self._port)

    def _data_length(self, packet: list[int]) -> int:
        return packet[3] - 2  # LEN counts ERR, data, checksum

    def _ping(self, servo_id: int) -> int | None:
        self.stats.packets_sent += 1  # the SDK's ping is PING + READ(model number)
        return super()._ping(servo_id)

    def _decode_status(self, model: ServoModel, error_byte: int) -> StatusDecode:
        faults = tuple(n for bit, n in model.error_bits.items() if error_byte & bit & P1_FAULT_BITS)
        errors = tuple(n for bit, n in model.error_bits.items() if error_byte & bit & ~P1_FAULT_BITS)
        return StatusDecode(faults=faults, errors=errors)
