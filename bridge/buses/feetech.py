"""Feetech buses through ``scservo_sdk``: STS/SMS (little-endian, e.g. STS3215) and SCS
(big-endian, e.g. SCS0009).

Byte order. The SDK keeps its byte order in a module global (``SCS_END``) that ``PacketHandler(e)``
sets, so two Feetech buses of different series in one process would fight over it (docs/protocols.md
§3.2). These buses never touch it: the packet handler is made directly (its framing -- checksum,
header search, lengths -- does not depend on the order), every register value is encoded and decoded
here per servo model (``servo_models.to_bytes`` / ``int.from_bytes`` in its byte order), and the SDK
only ever sees raw byte lists (``GroupSyncWrite.addParam``, ``readTxRx``, ``writeTxRx``). Its
``ping()``, which decodes the model number with the global, is replaced by PING + READ(model number)
decoded here. Whatever
another library sets ``SCS_END`` to, an STS and an SCS bus in one process both stay correct.

Draining. The SDK's ``clearPort`` only flushes output; ``UrlPort.clearPort`` (called before every
transmit) and ``_drain`` (between retries) discard pending input, so a late reply is never read as
the next answer.

Per cycle: one SYNC_WRITE of the goals and one SYNC_READ (both series; SCS firmware support for
SYNC_READ is disputed, so a model table may turn it off and the bus then reads servo by servo).
"""

from __future__ import annotations

from types import ModuleType
from typing import ClassVar

import scservo_sdk
from scservo_sdk.protocol_packet_handler import protocol_packet_handler as _framing_only_handler

from bridge.buses.sdkbus import SerialSdkBus
from bridge.buses.serialport import collect_replies

__all__ = ["FeetechBus", "FeetechSCSBus", "FeetechSTSBus"]

_PING = 0x01


class FeetechBus(SerialSdkBus):
    """A Feetech bus; use ``FeetechSTSBus`` or ``FeetechSCSBus`` (registry: feetech-sts/-scs).
    Constructor: see ``Bus``."""

    id_range = range(0, 254)  # 0..253; 0xFE is broadcast
    has_sync_read = True
    has_broadcast_ping = True
    model_number_address: ClassVar[int] = 3  # both series: 2 bytes at address 3
    _ID_AT, _ERROR_AT, _DATA_AT = 2, 4, 5

    def _sdk(self) -> ModuleType:
        return scservo_sdk

    def _new_packet_handler(self):
        # Not scservo_sdk.PacketHandler(end): that would set the SDK's global byte order.
        return _framing_only_handler()

    def _rx(self) -> tuple[list[int], int]:
        return self._ph.rxPacket(self._port)

    def _data_length(self, packet: list[int]) -> int:
        return packet[3] - 2  # LEN counts ERR, data, checksum

    def _ping(self, servo_id: int) -> int | None:
        packet = [0, 0, servo_id, 2, _PING, 0]  # header and checksum are filled in by the SDK
        _, result, error = self._ph.txRxPacket(self._port, packet)
        if result != scservo_sdk.COMM_SUCCESS:
            self._record_failure(servo_id, self._why(result))
            return None
        self._record_status(servo_id, error)
        self.stats.packets_sent += 1  # the READ of the model number
        data, result, error = self._ph.readTxRx(self._port, servo_id, self.model_number_address, 2)
        if result != scservo_sdk.COMM_SUCCESS or len(data) != 2:
            self._record_failure(servo_id, self._why(result))
            return None
        self._record_status(servo_id, error)
        return int.from_bytes(bytes(data), self.byte_order)  # the series' order, whatever the model

    def _broadcast_ping(self) -> dict[int, int]:
        # A PING to 0xFE: every servo answers with its 6-byte status, in turn (as LeRobot's Feetech
        # broadcast ping expects). Those statuses carry no model number: each servo found is then
        # pinged on its own (PING + READ of the model number).
        sdk = scservo_sdk
        result = self._ph.txPacket(self._port, [0, 0, 0xFE, 2, _PING, 0])
        if result != sdk.COMM_SUCCESS:
            self._port.is_using = False
            return {}
        self._port.setPacketTimeout(6 * len(self.id_range))  # room for every servo's status
        got, _ = collect_replies(
            self._rx,
            list(self.id_range),
            success=sdk.COMM_SUCCESS,
            timeout=sdk.COMM_RX_TIMEOUT,
            id_at=self._ID_AT,
            error_at=self._ERROR_AT,
            data_at=self._DATA_AT,
            size=0,
            data_length=self._data_length,
        )
        self._port.is_using = False
        found = {}
        for sid in sorted(got):
            self.stats.packets_sent += 1
            number = self._ping(sid)
            if number is not None:
                found[sid] = number
        return found


class FeetechSTSBus(FeetechBus):
    """Feetech STS/SMS series (STS3215): little-endian."""

    protocol = "feetech-sts"
    byte_order = "little"


class FeetechSCSBus(FeetechBus):
    """Feetech SCS series (SCS0009): big-endian."""

    protocol = "feetech-scs"
    byte_order = "big"
