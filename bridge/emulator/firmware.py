"""The servos' side of each protocol: turn one instruction packet into the status packets the bus
would carry back, in order, applying reads and writes to the servos.

Rules common to all: replies go out in request order; nothing is sent unasked; broadcast writes and
sync/bulk writes get no reply; a dead servo neither answers nor obeys; PING is always answered; the
Status Return Level decides the rest (``models.FirmwareRules``).

Error bytes:
- Protocol 2.0: error number (0x04 Data Range, 0x05 Data Length, 0x06 Data Limit, 0x07 Access, 0x02
  Instruction) | 0x80 Alert while Hardware Error Status is non-zero.
- Protocol 1.0 (AX-12A): bits — 0x02 Angle Limit for a goal outside the CW/CCW limits, 0x08 Range for
  any other refused write or read, 0x40 Instruction, plus the latched fault bits (0x01, 0x04, 0x20).
- Feetech: only the latched fault bits (0x01 voltage, 0x04 overheat, 0x20 overload); refused writes
  (read-only items) change nothing and carry no error bit; goals outside the limits are clamped.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import ModuleType

from ..wire import protocol1, protocol2
from ..wire.packets import BROADCAST_ID, Inst, Instruction, PacketError
from .models import FirmwareRules
from .servo import EmulatedServo, WriteResult


@dataclass(frozen=True)
class Reply:
    """One status packet to send, and the servo that sends it (for its return delay and counters)."""

    servo: EmulatedServo
    packet: bytes


_P2_ERRNUM = {
    WriteResult.OK: 0,
    WriteResult.RANGE: 0x04,
    WriteResult.LENGTH: 0x05,
    WriteResult.LIMIT: 0x06,
    WriteResult.ACCESS: 0x07,
    WriteResult.LOCKED: 0x07,
}
_P2_INSTRUCTION_ERROR = 0x02
_P1_BITS = {
    WriteResult.OK: 0,
    WriteResult.RANGE: 0x08,
    WriteResult.LENGTH: 0x08,
    WriteResult.LIMIT: 0x02,
    WriteResult.ACCESS: 0x08,
    WriteResult.LOCKED: 0x08,
}
_P1_INSTRUCTION_ERROR = 0x40


class Firmware:
    """Base: the dispatch shared by both framings. Subclasses build status packets."""

    codec: ModuleType

    def __init__(self, rules: FirmwareRules, servos: Mapping[int, EmulatedServo]):
        self.rules = rules
        self.servos = servos
        # the speed the client's line runs at (set by the emulator before each packet): a servo whose
        # Baud Rate register says another speed does not understand the packet (``hears``)
        self.line_baud = 0

    # hooks
    def status(self, servo: EmulatedServo, result: WriteResult, params: bytes = b"") -> bytes:
        raise NotImplementedError

    def instruction_error(self, servo: EmulatedServo) -> bytes | None:
        raise NotImplementedError

    def parse(self, name: str, params: bytes):
        return getattr(self.codec, f"parse_{name}")(params)

    # dispatch
    def _live(self, sid: int) -> EmulatedServo | None:
        s = self.servos.get(sid)
        return None if s is None or s.dead or not s.hears(self.line_baud) else s

    def _all_live(self) -> list[EmulatedServo]:
        return [s for _, s in sorted(self.servos.items()) if not s.dead and s.hears(self.line_baud)]

    def handle(self, inst: Instruction, now: float) -> list[Reply]:
        """The replies to ``inst``, in the order they go on the wire."""
        code, pid = inst.instruction, inst.id
        if code == Inst.PING:
            return self._ping(pid)
        if pid == BROADCAST_ID:
            return self._broadcast(inst, now)
        servo = self._live(pid)
        if servo is None:
            return []
        try:
            return self._unicast(servo, inst, now)
        except PacketError:
            packet = self.instruction_error(servo)
            return [Reply(servo, packet)] if packet is not None else []

    def _ping(self, pid: int) -> list[Reply]:
        if pid == BROADCAST_ID:
            targets = self._all_live() if self.rules.broadcast_ping else []
        else:
            servo = self._live(pid)
            targets = [servo] if servo else []
        for s in targets:
            s.counters["pings"] += 1
        return [Reply(s, self.ping_status(s)) for s in targets]

    def ping_status(self, servo: EmulatedServo) -> bytes:
        return self.status(servo, WriteResult.OK)

    def _reply(
        self, servo: EmulatedServo, answer: bool, result: WriteResult, params: bytes = b""
    ) -> list[Reply]:
        return [Reply(servo, self.status(servo, result, params))] if answer else []

    def _unicast(self, servo: EmulatedServo, inst: Instruction, now: float) -> list[Reply]:
        """One servo's instruction. Whether it replies follows its Status Return Level as it was when
        the packet arrived (a write that changes the level is still answered by the old one)."""
        code = inst.instruction
        if code == Inst.READ:
            address, length = self.parse("read", inst.params)
            answer = servo.answers("read")
            result, data = servo.read(address, length, now)
            return self._reply(servo, answer, result, self.read_data(result, data, length))
        answer = servo.answers("write")
        if code == Inst.WRITE:
            address, data = self.parse("write", inst.params)
            return self._reply(servo, answer, servo.write(address, data, now))
        if code == Inst.REG_WRITE:
            address, data = self.parse("write", inst.params)
            result = servo.check(address, data)
            if result is WriteResult.OK:
                servo.pending_write = (address, data)
            return self._reply(servo, answer, result)
        if code == Inst.ACTION:
            if servo.pending_write is None:
                packet = self.instruction_error(servo)
                return [Reply(servo, packet)] if packet is not None and answer else []
            address, data = servo.pending_write
            servo.pending_write = None
            return self._reply(servo, answer, servo.write(address, data, now, "action"))
        if code == Inst.FACTORY_RESET or (code == Inst.REBOOT and self.rules.name != "dynamixel1"):
            replies = self._reply(servo, answer, WriteResult.OK)  # the status goes out before the reset
            servo.reboot(now)
            return replies
        packet = self.instruction_error(servo)
        return [Reply(servo, packet)] if packet is not None else []

    def read_data(self, result: WriteResult, data: bytes, length: int) -> bytes:
        return data if result is WriteResult.OK else b""

    def _broadcast(self, inst: Instruction, now: float) -> list[Reply]:
        code, params = inst.instruction, inst.params
        try:
            if code == Inst.SYNC_WRITE:
                address, _, items = self.parse("sync_write", params)
                for sid, data in items:
                    s = self._live(sid)
                    if s is not None:
                        s.write(address, data, now, "sync_write")
                return []
            if code == Inst.SYNC_READ and self.rules.sync_read:
                # a servo whose firmware has no SYNC_READ ignores it (SCS0009: model data)
                address, length, ids = self.parse("sync_read", params)
                return self._group_read([(sid, address, length) for sid in ids], now, "sync_read")
            if code == Inst.WRITE:
                address, data = self.parse("write", params)
                for s in self._all_live():
                    s.write(address, data, now)
                return []
            if code == Inst.ACTION:
                for s in self._all_live():
                    if s.pending_write is not None:
                        address, data = s.pending_write
                        s.pending_write = None
                        s.write(address, data, now, "action")
                return []
            return self.broadcast_extra(inst, now)
        except PacketError:
            return []

    def broadcast_extra(self, inst: Instruction, now: float) -> list[Reply]:
        return []

    def _group_read(
        self, items: list[tuple[int, int, int]], now: float, support: str | None = None
    ) -> list[Reply]:
        """Each listed live servo's status, in list order. ``support``: the model flag a servo needs to
        answer at all (``sync_read``); a servo without it stays silent, as its firmware does."""
        replies = []
        for sid, address, length in items:
            s = self._live(sid)
            if s is None or not s.answers("read") or (support and not getattr(s.model, support)):
                continue
            result, data = s.read(address, length, now)
            replies.append(Reply(s, self.status(s, result, self.read_data(result, data, length))))
        return replies


class Protocol2Firmware(Firmware):
    """Dynamixel Protocol 2.0 (X-series)."""

    codec = protocol2

    def _err(self, servo: EmulatedServo, number: int) -> int:
        return number | (0x80 if servo.alert() else 0)

    def status(self, servo: EmulatedServo, result: WriteResult, params: bytes = b"") -> bytes:
        return protocol2.encode_status(servo.id, self._err(servo, _P2_ERRNUM[result]), params)

    def ping_status(self, servo: EmulatedServo) -> bytes:
        number = servo.model.model_number
        params = number.to_bytes(2, "little") + bytes((servo.firmware_version(),))
        return protocol2.encode_status(servo.id, self._err(servo, 0), params)

    def instruction_error(self, servo: EmulatedServo) -> bytes | None:
        return protocol2.encode_status(servo.id, self._err(servo, _P2_INSTRUCTION_ERROR))

    def broadcast_extra(self, inst: Instruction, now: float) -> list[Reply]:
        code, params = inst.instruction, inst.params
        if code == Inst.BULK_READ:
            return self._group_read(protocol2.parse_bulk_read(params), now)
        if code == Inst.BULK_WRITE:
            for sid, address, data in protocol2.parse_bulk_write(params):
                s = self._live(sid)
                if s is not None:
                    s.write(address, data, now, "bulk_write")
            return []
        if code == Inst.FAST_SYNC_READ:
            address, length, ids = protocol2.parse_sync_read(params)
            return self._fast_read([(sid, address, length) for sid in ids], now)
        if code == Inst.FAST_BULK_READ:
            return self._fast_read(protocol2.parse_bulk_read(params), now)
        if code == Inst.REBOOT:
            for s in self._all_live():
                s.reboot(now)
        return []

    def _fast_read(self, items: list[tuple[int, int, int]], now: float) -> list[Reply]:
        """FAST_SYNC_READ / FAST_BULK_READ: one merged status of every listed live servo whose model
        answers 0x8A (``fast_sync_read``); a servo without it adds nothing."""
        blocks, first = [], None
        for sid, address, length in items:
            s = self._live(sid)
            if s is None or not s.answers("read") or not s.model.fast_sync_read:
                continue
            result, data = s.read(address, length, now)
            payload = data if result is WriteResult.OK else bytes(length)
            blocks.append((sid, self._err(s, _P2_ERRNUM[result]), payload))
            first = first or s
        return [Reply(first, protocol2.encode_fast_status(blocks))] if first else []


class Protocol1Firmware(Firmware):
    """The FF FF ID LEN framing: Dynamixel 1.0 (AX-12A) and Feetech STS/SCS, told apart by rules."""

    codec = protocol1

    @property
    def feetech(self) -> bool:
        return self.rules.name.startswith("feetech")

    def status(self, servo: EmulatedServo, result: WriteResult, params: bytes = b"") -> bytes:
        bits = 0 if self.feetech else _P1_BITS[result]
        return protocol1.encode_status(servo.id, bits | servo.status_error_bits(), params)

    def instruction_error(self, servo: EmulatedServo) -> bytes | None:
        if self.feetech:
            return None
        return protocol1.encode_status(servo.id, _P1_INSTRUCTION_ERROR | servo.status_error_bits())

    def read_data(self, result: WriteResult, data: bytes, length: int) -> bytes:
        if result is WriteResult.OK:
            return data
        return bytes(length) if self.feetech else b""  # Feetech: zeros past the end of the table


FIRMWARE: dict[str, type[Firmware]] = {
    "dynamixel2": Protocol2Firmware,
    "dynamixel1": Protocol1Firmware,
    "feetech-sts": Protocol1Firmware,
    "feetech-scs": Protocol1Firmware,
}
