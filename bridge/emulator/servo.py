"""One emulated servo: control-table memory, firmware write rules, motion, and what it received.

Memory holds every register in the model's byte order, exactly as the wire carries it. Motion is
computed from elapsed time (monotonic clock) whenever the servo is touched, never by a thread: the
servo moves toward its goal at its speed limit while torque is on, and stops at an obstacle set with
:meth:`EmulatedServo.block_at`.

Positions are in the frame the servo reports (present and goal position). Feetech STS firmware
reports ``(encoder - homing offset) mod 4096`` (register 31, "position correction"), which moves the
encoder's 4095/0 seam; Dynamixel X firmware reports ``encoder + Homing Offset (20)`` ("Present
Position = Actual Position + Homing Offset", ROBOTIS e-manual, X series #homing-offset), unwrapped.
:meth:`EmulatedServo.set_position` takes the encoder position (a hand turning the horn), and writing
the offset re-labels the shaft's present position accordingly (``FirmwareRules.homing_offset``).

Thread safety: every public method takes the emulator's lock, so tests may inspect a servo while the
emulator thread answers requests.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from collections.abc import Callable
from enum import Enum
from typing import NamedTuple

from ..servo_models import Register, ServoModel, decode_value, encode_value, get_model
from .models import MOTION, FirmwareRules, MotionFacts, motion_facts
from .spec import EmulatedServoSpec

# Fault kinds -> (Protocol 2.0 Hardware Error Status bit, Protocol 1.0 / Feetech status error bit).
FAULT_BITS = {"voltage": (0x01, 0x01), "overheat": (0x04, 0x04), "overload": (0x20, 0x20)}
OVERHEAT_TEMPERATURE = 85  # °C reported after an overheat fault
# A heating servo (``heat``): its temperature rises this fast, °C/s -- a stalled servo warms over
# minutes; a test has seconds. At OVERHEAT_TEMPERATURE the firmware reports overheating (the
# e-manual's Temperature Limit: "the Overheating Error Bit (0x04) in the Hardware Error Status (70)
# will be set" when Present Temperature exceeds it; AX/Feetech status bit 0x04).
HEAT_RATE_C_S = 20.0
HISTORY = 100_000  # writes and goals remembered per servo (the oldest are forgotten)


class WriteResult(Enum):
    """Why a firmware refused a write (protocol-neutral; each firmware maps it to its error byte)."""

    OK = "ok"
    ACCESS = "access"  # read-only or undefined address, or past the end of the table
    LENGTH = "length"  # part of a multi-byte item (Protocol 2.0)
    LOCKED = "locked"  # EEPROM while torque is on (P2) or while Lock is set (P1)
    RANGE = "range"  # a value the item does not take (Torque Enable other than 0/1)
    LIMIT = "limit"  # a goal outside the Min/Max Position Limit registers


class WriteRecord(NamedTuple):
    """A write the servo received (accepted or not): monotonic time (s), address, raw bytes."""

    time: float
    address: int
    data: bytes
    instruction: str  # "write", "sync_write", "bulk_write", "action"
    result: WriteResult


class GoalWrite(NamedTuple):
    """A goal position the servo received: value (ticks, host sign), whether the firmware took it,
    and whether it lay inside the spec's safe limits."""

    time: float
    value: int
    accepted: bool
    within_limits: bool


class EmulatedServo:
    """The state of one servo. Created by :class:`bridge.emulator.Emulator`; tests get it from
    ``emulator.servo(id)``."""

    def __init__(
        self,
        spec: EmulatedServoSpec,
        rules: FirmwareRules,
        lock: threading.RLock | None = None,
        clock: Callable[[], float] = time.monotonic,
        history: int = HISTORY,
    ):
        self.spec = spec
        self.id = spec.id
        self.model: ServoModel = spec.model or get_model(spec.model_name)
        shipped = MOTION.get(self.model.name)
        self.facts: MotionFacts = (
            shipped if spec.model is None and shipped is not None else motion_facts(self.model)
        )
        self.rules = rules
        self._lock = lock or threading.RLock()
        self._clock = clock
        regs = self.model.registers
        self._regs: dict[str, Register] = dict(regs)
        self._order = self.model.byte_order
        self._torque_address = regs["torque_enable"].address
        self._shown: tuple | None = None  # what the present-value registers show (skip rewriting them)
        # name -> (first address, end address, the Register if signed else None): _get without lookups
        self._layout: dict[str, tuple[int, int, Register | None]] = {
            name: (r.address, r.address + r.size, None if r.sign_bit is None else r)
            for name, r in regs.items()
        }
        # facts computed from registers (limits, speed cap, reply level...), dropped whenever a register
        # other than the goal and the present values is written (see _touch)
        self._derived: dict[str, object] = {}
        self._plain = frozenset(
            n
            for n in (
                "goal_position",
                "present_position",
                "moving",
                self.facts.velocity_register,
                self.facts.load_register,
            )
            if n in regs
        )
        self._has_moving = "moving" in regs
        self._checks: dict[tuple[int, int], tuple] = {}  # (address, length) -> what _check can precompute
        size = max(rules.memory_size, max(r.address + r.size for r in regs.values()))
        self._mem = bytearray(size)
        self._owner: list[str | None] = [None] * size
        for name, reg in regs.items():
            for a in range(reg.address, reg.address + reg.size):
                self._owner[a] = name
        # the homing offset as the firmware applies it (``FirmwareRules.homing_offset``): the reading is
        # encoder - sign·offset, wrapped to a turn where the firmware wraps it
        mode = rules.homing_offset if self.model.has("homing_offset") else None
        self._offset_sign = {"subtract_wrapped": 1, "add": -1}.get(mode or "", 0)
        self._offset_wraps = mode == "subtract_wrapped"
        self._turn = int(self.model.ticks_per_rev)
        lo, hi = self.model.tick_range
        self.limits: tuple[int, int] = tuple(spec.limits) if spec.limits else (lo, hi)  # type: ignore[assignment]
        start = spec.initial_position
        self._pos: float = float(start if start is not None else (self.limits[0] + self.limits[1] + 1) // 2)
        self._t = clock()
        self._load = 0
        self._block: tuple[int, int, int] | None = None  # (tick, side, load)
        self._fault_bits = 0  # P1/Feetech status error bits latched by a fault
        self._heating: tuple[float, float] | None = None  # (start time, start °C) of a heat-up
        self.dead = False
        self.pending_write: tuple[int, bytes] | None = None  # REG_WRITE waiting for ACTION
        # the last ``history`` writes and goals (a long drive would otherwise fill memory); every
        # violation is kept, and counted
        self.writes: deque[WriteRecord] = deque(maxlen=history)
        self.goal_writes: deque[GoalWrite] = deque(maxlen=history)
        self._violations: list[GoalWrite] = []
        # called as moved(servo, old_id, new_id) when a write changes its ID register: the emulator
        # answers it at the new ID from the next packet on, as the firmware does
        self.moved: Callable[[EmulatedServo, int, int], None] | None = None
        self.counters: dict[str, int] = dict.fromkeys(
            ("pings", "reads", "writes", "refused", "violations", "replies", "dropped", "corrupted", "late"),
            0,
        )
        self._power_on()

    # --- registers ---------------------------------------------------------------------------------

    def _reg(self, name: str) -> Register:
        reg = self._regs.get(name)
        return reg if reg is not None else self.model.reg(name)  # the model's KeyError names it

    def _get(self, name: str) -> int:
        layout = self._layout.get(name)
        if layout is None:
            self.model.reg(name)  # raises the KeyError naming the model
        start, end, signed = layout
        raw = int.from_bytes(self._mem[start:end], self._order)
        return raw if signed is None else decode_value(signed, raw)

    def _set(self, name: str, value: int) -> None:
        reg = self._reg(name)
        raw = encode_value(reg, int(value))
        self._mem[reg.address : reg.address + reg.size] = raw.to_bytes(reg.size, self._order)
        self._shown = None
        if name not in self._plain:
            self._derived.clear()

    def _touch(self, touched: set[str] | frozenset[str]) -> None:
        """Registers ``touched`` were written: forget the facts derived from them."""
        if not touched <= self._plain:
            self._derived.clear()

    def _set_clamped(self, name: str, value: float) -> None:
        reg = self._reg(name)
        if reg.sign_bit is None:
            top = (1 << (8 * reg.size)) - 1
            v = min(max(round(abs(value)) if value < 0 else round(value), 0), top)
        else:
            top = (1 << reg.sign_bit) - 1 if reg.sign_magnitude else (1 << (8 * reg.size - 1)) - 1
            v = min(max(round(value), -top), top)
        self._set(name, v)

    def _power_on(self) -> None:
        """Power-on memory: register defaults, model number, per-model facts, then the spec."""
        self._mem[:] = bytes(len(self._mem))
        self._derived.clear()
        for name, reg in self.model.registers.items():
            if reg.default:
                self._set(name, reg.default)
        if self.model.model_number is not None:  # else the spec's registers must give it (_validate)
            self._set("model_number", self.model.model_number)
        self._set("id", self.id)
        for name, value in self.facts.power_on.items():
            if self.model.has(name):
                self._set(name, value)
        if self.spec.register_limits:
            self._set("min_position_limit", self.spec.register_limits[0])
            self._set("max_position_limit", self.spec.register_limits[1])
        for name, value in self.spec.registers.items():
            self._set(name, value)
        self._set_clamped("goal_position", self._pos)  # real servos power up holding where they are
        self._refresh(0.0, self._pos)

    # --- motion ------------------------------------------------------------------------------------

    def _torque(self) -> bool:
        return self._mem[self._torque_address] == 1

    def _latched(self) -> bool:
        """A fault that holds torque off (P2: Hardware Error Status bits in Shutdown; others: any)."""
        if self.model.has("hardware_error_status"):
            return bool(self._get("hardware_error_status") & self._get("shutdown"))
        return bool(self._fault_bits)

    def _limits_active(self) -> bool:
        active = self._derived.get("limits_active")
        if active is None:
            active = self._derived["limits_active"] = self._compute_limits_active()
        return active  # type: ignore[return-value]

    def _compute_limits_active(self) -> bool:
        lo, hi = self._get("min_position_limit"), self._get("max_position_limit")
        if self.model.has("operating_mode"):
            mode = self._get("operating_mode")
            if self.rules.name == "dynamixel2" and mode not in (3, 5):  # position, current-based position
                return False
            if self.rules.name != "dynamixel2" and mode != 0:  # Feetech position mode
                return False
        return not (lo == 0 and hi == 0)  # AX wheel mode / Feetech multi-turn

    def _clamp_range(self) -> tuple[int, int] | None:
        """(min, max) position limits the goal is clamped to, or None when the firmware does not clamp."""
        d = self._derived
        if "clamp" not in d:
            clamps = self.rules.goal_outside_limits == "clamp" and self._limits_active()
            d["clamp"] = self._position_limits() if clamps else None
        return d["clamp"]  # type: ignore[return-value]

    def _target(self) -> int:
        goal = self._get("goal_position")
        clamp = self._clamp_range()
        if clamp is not None:
            goal = min(max(goal, clamp[0]), clamp[1])
        return goal

    def speed(self) -> float:
        """The speed limit on the way to the goal (ticks/s)."""
        v = self._derived.get("speed")
        if v is None:
            v = self._derived["speed"] = self._compute_speed()
        return v  # type: ignore[return-value]

    def _compute_speed(self) -> float:
        f = self.facts
        cap = f.max_speed if self.spec.speed is None else float(self.spec.speed)
        if f.speed_limit_register and self.spec.speed is None:
            limit = self._get(f.speed_limit_register) * f.speed_unit
            if limit > 0:
                cap = limit
        v = abs(self._get(f.speed_register)) * f.speed_unit
        return min(v, cap) if v > 0 else cap

    def _advance(self, now: float | None = None) -> None:
        """Bring the shaft and the present-value registers up to ``now`` (monotonic s)."""
        now = self._clock() if now is None else now
        if self._heating is not None:
            self._heat_to(now)
        dt = now - self._t
        self._t = max(now, self._t)
        velocity = 0.0
        load = self._load
        if self._mem[self._torque_address] == 1:
            target = float(self._target())
            pushing = False
            if self._block is not None:
                tick, side, _ = self._block
                if (side > 0 and target > tick) or (side < 0 and target < tick):
                    target, pushing = float(tick), True
            if self._pos != target:
                v = self.speed()
                d = target - self._pos
                if dt > 0:
                    step = v * dt
                    self._pos = target if abs(d) <= step else self._pos + math.copysign(step, d)
                if self._pos != target:
                    velocity = math.copysign(v, d)
            if pushing and self._pos == target and self._block is not None:
                load = self._block[1] * self._block[2]
        self._refresh(velocity, self._pos, load)

    def _refresh(self, velocity: float, pos: float, load: int | None = None) -> None:
        f = self.facts
        load = self._load if load is None else load
        shown = (round(pos), round(velocity / f.speed_unit), load)
        if shown == self._shown:
            return
        self._set_clamped("present_position", pos)
        self._set_clamped(f.velocity_register, velocity / f.speed_unit)
        if self._has_moving:
            self._set("moving", 1 if velocity else 0)
        self._set_clamped(f.load_register, load)
        self._shown = shown

    # --- firmware operations (called by the protocol handlers, under the lock) ---------------------

    def answers(self, kind: str) -> bool:
        """Whether the Status Return Level lets the servo reply to a ``kind`` ("read"/"write")."""
        kinds = self._derived.get("answers")
        if kinds is None:
            level = self._get(self.rules.srl_register)
            kinds = self._derived["answers"] = self.rules.srl_replies.get(level, frozenset({"read", "write"}))
        return kind in kinds  # type: ignore[operator]

    def return_delay_s(self) -> float:
        """Return Delay Time register × 2 µs."""
        delay = self._derived.get("return_delay")
        if delay is None:
            delay = self._derived["return_delay"] = (
                self._get("return_delay_time") * 2e-6 if self.model.has("return_delay_time") else 0.0
            )
        return delay  # type: ignore[return-value]

    def read(self, address: int, length: int, now: float) -> tuple[WriteResult, bytes]:
        self._advance(now)
        self.counters["reads"] += 1
        if length <= 0 or address + length > len(self._mem):
            return WriteResult.ACCESS, b""
        return WriteResult.OK, bytes(self._mem[address : address + length])

    def check(self, address: int, data: bytes) -> WriteResult:
        """What the firmware would say to writing ``data`` at ``address`` (nothing is changed)."""
        return self._check(address, data)[0]

    def _position_limits(self) -> tuple[int, int]:
        """(Min, Max Position Limit) registers, decoded."""
        limits = self._derived.get("limits")
        if limits is None:
            limits = self._derived["limits"] = (
                self._get("min_position_limit"),
                self._get("max_position_limit"),
            )
        return limits  # type: ignore[return-value]

    def _layout_of(self, address: int, length: int) -> tuple:
        """What a write of ``length`` bytes at ``address`` touches, independent of the memory:
        (inside the table, registers named, an undefined byte among them, [(register, its static
        complaint or "eeprom")] in address order). Cached per (address, length)."""
        key = (address, length)
        found = self._checks.get(key)
        if found is not None:
            return found
        end = address + length
        if not length or end > len(self._mem):
            found = (False, frozenset(), False, ())
        else:
            names = self._owner[address:end]
            touched = frozenset(n for n in names if n)
            issues = []
            for name in sorted(touched, key=lambda n: self._regs[n].address):
                reg = self._regs[name]
                if reg.access == "r":
                    issues.append(WriteResult.ACCESS)
                elif not self.rules.partial_writes and not address <= reg.address <= end - reg.size:
                    issues.append(WriteResult.LENGTH)
                elif reg.area == "eeprom":
                    issues.append("eeprom")
            found = (True, touched, None in names, tuple(issues))
        self._checks[key] = found
        return found

    def _check(self, address: int, data: bytes) -> tuple[WriteResult, frozenset[str], int | None]:
        """(verdict, registers touched, the goal position as the write would leave it: None when the
        write does not touch it or lies past the end of the table)."""
        inside, touched, undefined, issues = self._layout_of(address, len(data))
        if not inside:
            return WriteResult.ACCESS, touched, None
        goal = self._peek("goal_position", address, data) if "goal_position" in touched else None
        if undefined:
            return WriteResult.ACCESS, touched, goal
        rules = self.rules
        if issues:
            lock_reg = rules.eeprom_locked_by
            locked = lock_reg is not None and lock_reg in self._regs and self._get(lock_reg) != 0
            for issue in issues:
                if issue == "eeprom":
                    if locked:
                        return WriteResult.LOCKED, touched, goal
                else:
                    return issue, touched, goal
        if (
            "torque_enable" in touched
            and rules.torque_values
            and data[self._torque_address - address] not in rules.torque_values
        ):
            return WriteResult.RANGE, touched, goal
        if rules.value_checks:
            for name in touched:
                reg = self._regs[name]
                if reg.values is None and reg.range is None and reg.max_from is None:
                    continue
                value = self._peek(name, address, data)
                if not reg.allows(value):
                    return WriteResult.RANGE, touched, goal
                if reg.max_from is not None and abs(value) > self._peek(reg.max_from, address, data):
                    return WriteResult.LIMIT, touched, goal
        if goal is not None and rules.goal_outside_limits == "refuse" and self._limits_active():
            if "min_position_limit" in touched or "max_position_limit" in touched:
                lo = self._peek("min_position_limit", address, data)
                hi = self._peek("max_position_limit", address, data)
            else:
                lo, hi = self._position_limits()
            if not lo <= goal <= hi:
                return WriteResult.LIMIT, touched, goal
        return WriteResult.OK, touched, goal

    def _peek(self, name: str, address: int, data: bytes) -> int:
        """Register ``name`` (decoded) as it would be after writing ``data`` at ``address``."""
        start, end, signed = self._layout[name]
        w_end = address + len(data)
        if address <= start and end <= w_end:
            raw_bytes = data[start - address : end - address]
        elif end <= address or w_end <= start:
            raw_bytes = self._mem[start:end]
        else:
            buf = bytearray(self._mem[start:end])
            lo, hi = max(start, address), min(end, w_end)
            buf[lo - start : hi - start] = data[lo - address : hi - address]
            raw_bytes = buf
        raw = int.from_bytes(raw_bytes, self._order)
        return raw if signed is None else decode_value(signed, raw)

    def write(self, address: int, data: bytes, now: float, instruction: str = "write") -> WriteResult:
        """Apply a write as the firmware would; record it (and the goal in it) either way."""
        self._advance(now)
        data = bytes(data)
        result, touched, value = self._check(address, data)
        self.counters["writes"] += 1
        self.writes.append(WriteRecord(now, address, data, instruction, result))
        if value is not None:
            lo, hi = self.limits
            goal = GoalWrite(now, value, result is WriteResult.OK, lo <= value <= hi)
            self.goal_writes.append(goal)
            if not goal.within_limits:
                self._violations.append(goal)
                self.counters["violations"] += 1
        if result is not WriteResult.OK:  # also every write past the end of the table (ACCESS)
            self.counters["refused"] += 1
            return result
        # after a shutdown only a reboot (or clearing the fault) re-enables torque
        keep_off = "torque_enable" in touched and self._latched()
        old_offset = self._offset() if "homing_offset" in touched else 0
        # present-value registers are read-only, so what they show is unchanged
        self._mem[address : address + len(data)] = data
        if keep_off:
            self._mem[self._torque_address] = 0
        self._touch(touched)
        if "homing_offset" in touched and self._offset() != old_offset:
            self._pos = self._wrap(self._pos + old_offset - self._offset())
            self._shown = None
            self._refresh(0.0, self._pos)
        if "id" in touched and self._get("id") != self.id and self.moved is not None:
            self.moved(self, self.id, self._get("id"))  # the reply to this write still has the old ID
        return result

    def hears(self, baud: int) -> bool:
        """Whether the servo understands a line at ``baud`` bit/s: its Baud Rate register's speed
        (``ServoModel.baud_rates``) is that one. A servo at another speed sees noise and stays silent,
        as every firmware does. A model without a baud table hears every speed."""
        bps = self._derived.get("baud")
        if bps is None:
            table = self.model.baud_rates
            bps = table.get(self._get("baud_rate"), -1) if table and self.model.has("baud_rate") else 0
            self._derived["baud"] = bps
        return bps == 0 or bps == baud

    def _offset(self) -> int:
        """The Feetech homing offset the readings subtract (0 where the model has none modelled)."""
        return self._offset_sign * self._get("homing_offset") if self._offset_sign else 0

    def _wrap(self, ticks: float) -> float:
        """A reading in the reported frame: wrapped to one turn where the firmware wraps it."""
        return float(ticks % self._turn) if self._offset_wraps else float(ticks)

    def reboot(self, now: float) -> None:
        """REBOOT: faults cleared, torque off, RAM back to power-on values, holding where it is. The
        EEPROM area keeps what was written to it (non-volatile: ID, baud, operating mode, limits,
        homing offset ...), as on the real servo."""
        self._advance(now)
        offset = self._offset()
        encoder = self._wrap(self._pos + offset) if offset else self._pos  # the shaft stays put
        kept = {n: self._get(n) for n, r in self._regs.items() if r.area == "eeprom" and r.access == "rw"}
        self._fault_bits = 0
        self._power_on()
        for name, value in kept.items():
            self._set(name, value)
        offset = self._offset()
        pos = self._wrap(encoder - offset) if offset else encoder
        self._pos = pos
        self._set_clamped("goal_position", pos)
        self._refresh(0.0, pos)

    def firmware_version(self) -> int:
        for name in ("firmware_version", "firmware_major"):
            if self.model.has(name):
                return self._get(name)
        return 0

    def status_error_bits(self) -> int:
        """Latched P1/Feetech status error bits (0 on Protocol 2.0, which uses the Alert bit)."""
        return self._fault_bits

    def alert(self) -> bool:
        """Protocol 2.0: Hardware Error Status is non-zero (the Alert bit of every status)."""
        alert = self._derived.get("alert")
        if alert is None:
            alert = self._derived["alert"] = (
                self.model.has("hardware_error_status") and self._get("hardware_error_status") != 0
            )
        return alert  # type: ignore[return-value]

    # --- test hooks and inspection (public, locked) ------------------------------------------------

    def reg(self, name: str) -> int:
        """A register's value by name (host units, sign decoded), after bringing motion up to now."""
        with self._lock:
            self._advance()
            return self._get(name)

    def set_reg(self, name: str, value: int) -> None:
        """Set a register directly, bypassing the firmware's rules (a test's hand on the memory)."""
        with self._lock:
            self._advance()
            self._set(name, value)
            if name == "present_position":
                self._pos = float(value)

    @property
    def memory(self) -> bytes:
        """A snapshot of the control table, as the wire carries it."""
        with self._lock:
            self._advance()
            return bytes(self._mem)

    @property
    def position(self) -> float:
        """The shaft position as the servo reports it (ticks, fractional while moving)."""
        with self._lock:
            self._advance()
            return self._pos

    def set_position(self, ticks: float) -> None:
        """Move the shaft from outside (e.g. a person turning a finger with torque off). ``ticks``
        is the encoder position; with a Feetech homing offset the servo then reports
        ``(ticks - offset) mod 4096``."""
        with self._lock:
            self._advance()
            offset = self._offset()
            self._pos = self._wrap(ticks - offset) if offset else float(ticks)
            self._refresh(0.0, self._pos)

    @property
    def torque(self) -> bool:
        with self._lock:
            return self._torque()

    @property
    def violations(self) -> list[GoalWrite]:
        """Every goal received outside the safe limits (accepted by the firmware or not), all kept."""
        with self._lock:
            return list(self._violations)

    def set_load(self, value: int) -> None:
        """The load/current the servo reports when not pressed against an obstacle (register units)."""
        with self._lock:
            self._advance()
            encode_value(self._reg(self.facts.load_register), int(value))  # raises if it does not fit
            self._load = int(value)
            self._advance()

    def block_at(self, tick: int, load: int | None = None, direction: int | None = None) -> None:
        """An obstacle at ``tick``: the servo cannot pass it, and while pushed against it reports
        ``load`` (default: the model's contact load), signed by the push direction.

        ``direction`` (+1/-1) is the side it approaches from; default: from where it is now.
        """
        with self._lock:
            self._advance()
            side = direction if direction is not None else (1 if self._pos <= tick else -1)
            if side not in (1, -1):
                raise ValueError(f"direction must be +1 or -1, not {direction}")
            self._block = (int(tick), side, self.facts.contact_load if load is None else int(load))
            self._advance()

    def clear_block(self) -> None:
        with self._lock:
            self._advance()
            self._block = None
            self._advance()

    def trigger(self, kind: str) -> None:
        """A hardware fault: ``overload``, ``overheat`` or ``voltage`` (see faults.py)."""
        if kind not in FAULT_BITS:
            raise ValueError(f"unknown hardware fault {kind!r}; known: {', '.join(FAULT_BITS)}")
        with self._lock:
            self._advance()
            p2_bit, bit = FAULT_BITS[kind]
            if self.model.has("hardware_error_status"):
                self._set("hardware_error_status", self._get("hardware_error_status") | p2_bit)
            else:
                self._fault_bits |= bit
            if kind == "overheat":
                self._set("present_temperature", OVERHEAT_TEMPERATURE)
            if kind == "overload":
                self._load = self.facts.contact_load
            if self._latched():
                self._set("torque_enable", 0)
            self._advance()

    def heat(self, rate_c_s: float = HEAT_RATE_C_S) -> None:
        """Start heating up from now: the present temperature rises by ``rate_c_s`` °C/s until the
        firmware reports overheating at OVERHEAT_TEMPERATURE (see ``trigger``)."""
        with self._lock:
            self._advance()
            self._heat_rate = float(rate_c_s)
            self._heating = (self._clock(), float(self._get("present_temperature")))

    def _heat_to(self, now: float) -> None:
        start, t0 = self._heating  # type: ignore[misc]
        temperature = t0 + self._heat_rate * max(now - start, 0.0)
        if temperature >= OVERHEAT_TEMPERATURE:
            self._heating = None
            self.trigger("overheat")
        else:
            self._set("present_temperature", int(temperature))

    def clear_fault(self) -> None:
        """Clear latched hardware faults (as a power cycle would); torque stays off."""
        with self._lock:
            self._advance()
            self._fault_bits = 0
            self._heating = None
            if self.model.has("hardware_error_status"):
                self._set("hardware_error_status", 0)
            self._set("present_temperature", self.facts.power_on.get("present_temperature", 30))
            self._load = 0
            self._advance()

    def __repr__(self) -> str:
        return f"EmulatedServo(id={self.id}, model={self.model.name!r})"
