"""Servo setup from the hand file: registers written once at the start of a run, with torque off, and
checked by reading them back.

A hand file's ``setup:`` (top level, and per servo over it) gives register values by name, in the
register's raw units: the operating mode (X series 5 = current-based position), the current or
torque limit, the goal current (the current cap of mode 5), the position gains, the Feetech P/I/D
coefficients and the Return Delay Time. ``apply_setup`` then, per bus:

1. turns torque off on the servos it sets (X series firmware refuses EEPROM writes while torque is
   on: "the EEPROM area can be written only when Torque Enable (64) is 0", ROBOTIS e-manual, e.g.
   https://emanual.robotis.com/docs/en/dxl/x/xc330-m288/#control-table);
2. reads every register it would set; a value already equal is not rewritten (EEPROM wears);
3. on Feetech, clears the EEPROM lock before an EEPROM write and sets it again after
   (``EEPROM_LOCKS``);
4. writes the others, in ``SETUP_REGISTERS`` order (the operating mode first), each acknowledged;
5. reads them back and refuses any that did not take.

Every refusal is a ``SetupError`` naming the servo ID, its joints, the register and the value.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING

from .errors import BusError

if TYPE_CHECKING:
    from .buses.base import Bus
    from .handfile import ServoSpec

# The registers a hand file's setup: may set, in the order they are written.
SETUP_REGISTERS: tuple[str, ...] = (
    "operating_mode",
    "current_limit",
    "max_torque_limit",
    "torque_limit",
    "goal_current",
    "position_p_gain",
    "position_i_gain",
    "position_d_gain",
    "p_coefficient",
    "i_coefficient",
    "d_coefficient",
    "return_delay_time",
)


@dataclass(frozen=True)
class EepromLock:
    """A protocol's EEPROM write lock: the register, and its unlocked and locked values."""

    register: str
    unlocked: int
    locked: int


# Feetech: Lock = 0 lets EEPROM writes be saved, 1 locks them again (FTServo_Python sms_sts.py
# unLockEprom / LockEprom write 0 / 1 to SMS_STS_LOCK; LeRobot's FeetechMotorsBus writes Lock 0 with
# torque off and 1 with torque on). Dynamixel X has none (torque off is the condition); the AX-12A's
# Lock (47) cannot be cleared until power-off, so a locked AX servo is refused by its firmware.
EEPROM_LOCKS = MappingProxyType(
    {"feetech-sts": EepromLock("lock", 0, 1), "feetech-scs": EepromLock("lock", 0, 1)}
)


class SetupError(BusError):
    """A setup value could not be read, written or verified: names the servo, register and value."""


@dataclass(frozen=True)
class SetupWrite:
    """One register the setup changed: servo ID, register, the value found and the value written."""

    servo_id: int
    register: str
    old: int
    new: int

    def __str__(self) -> str:
        return f"servo {self.servo_id}: {self.register} {self.old} -> {self.new}"


@dataclass
class SetupResult:
    written: list[SetupWrite]
    unchanged: int  # registers already at their value (not rewritten)


def apply_setup(bus: Bus, servos: Sequence[ServoSpec]) -> SetupResult:
    """Set and verify ``servos``' setup registers on ``bus`` (open), torque off. See the module
    docstring. Raises SetupError (or the bus's own error for a torque-off no servo acknowledged)."""
    todo = [s for s in servos if s.setup]
    result = SetupResult([], 0)
    if not todo:
        return result
    bus.set_torque([s.id for s in todo], False)
    found = _read_all(bus, todo, "before setting it")
    changes = [
        (s, name, found[(s.id, name)], value)
        for name in SETUP_REGISTERS
        for s in todo
        if name in s.setup and found[(s.id, name)] != (value := s.setup[name])
    ]
    result.unchanged = sum(len(s.setup) for s in todo) - len(changes)
    if not changes:
        return result
    locks = {
        s.id: (s, EEPROM_LOCKS[s.model.protocol])
        for s, name, _, _ in changes
        if s.model.reg(name).area == "eeprom"
        and s.model.protocol in EEPROM_LOCKS
        and s.model.has(EEPROM_LOCKS[s.model.protocol].register)
    }
    for s, lock in locks.values():
        _write(bus, s, lock.register, lock.unlocked, "to unlock its EEPROM")
    done = False
    try:
        for s, name, old, new in changes:
            _write(bus, s, name, new, "")
            result.written.append(SetupWrite(s.id, name, old, new))
        done = True
    finally:
        for s, lock in locks.values():
            try:
                _write(bus, s, lock.register, lock.locked, "to lock its EEPROM again")
            except BusError:
                if done:  # after a failed write, that write's error is the one to see
                    raise
    back = _read_all(bus, [s for s, *_ in changes], "after setting it", {(s.id, n) for s, n, *_ in changes})
    for s, name, _, new in changes:
        if back[(s.id, name)] != new:
            raise SetupError(
                f"{s.describe()}: setup {name} = {new} did not take: read back {back[(s.id, name)]}",
                servo_id=s.id,
            )
    return result


def summarize(writes: Sequence[SetupWrite]) -> list[str]:
    """One line per change, servos grouped: ``operating_mode 3 -> 5: servos 0-15``."""
    groups: dict[tuple[str, int, int], list[int]] = {}
    for w in writes:
        groups.setdefault((w.register, w.old, w.new), []).append(w.servo_id)
    out = []
    for (register, old, new), ids in groups.items():
        noun = "servo" if len(ids) == 1 else "servos"
        out.append(f"{register} {old} -> {new}: {noun} {_ranges(sorted(ids))}")
    return out


def _ranges(ids: list[int]) -> str:
    """[0, 1, 2, 4] -> ``0-2, 4``."""
    parts, start = [], None
    for k, sid in enumerate(ids):
        if start is None:
            start = sid
        if k + 1 == len(ids) or ids[k + 1] != sid + 1:
            parts.append(str(start) if start == sid else f"{start}-{sid}")
            start = None
    return ", ".join(parts)


def _read_all(
    bus: Bus, servos: Sequence[ServoSpec], when: str, only: set[tuple[int, str]] | None = None
) -> dict[tuple[int, str], int]:
    out: dict[tuple[int, str], int] = {}
    by_id = {s.id: s for s in servos}
    for name in SETUP_REGISTERS:
        ids = [s.id for s in servos if name in s.setup and (only is None or (s.id, name) in only)]
        if not ids:
            continue
        for sid, r in bus.read_register(name, ids).items():
            if not r.ok or r.value is None:
                s = by_id[sid]
                raise SetupError(
                    f"{s.describe()}: setup {name} = {s.setup[name]}: cannot read it {when} ({r.error})",
                    servo_id=sid,
                )
            out[(sid, name)] = int(r.value)
    return out


def _write(bus: Bus, s: ServoSpec, name: str, value: int, why: str) -> None:
    try:
        bus.write_register(s.id, name, value)
    except BusError as err:
        what = f"{name} = {value}" + (f" ({why})" if why else "")
        raise SetupError(f"{s.describe()}: setup {what} refused: {err}", servo_id=s.id) from err


__all__ = [
    "EEPROM_LOCKS",
    "SETUP_REGISTERS",
    "EepromLock",
    "SetupError",
    "SetupResult",
    "SetupWrite",
    "apply_setup",
]
