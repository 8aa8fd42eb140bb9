"""The mock bus: in-memory servos behind the full ``Bus`` interface, registered as ``mock``.

Each servo has its model's limits and control table, moves toward its goal at a bounded speed only
while torque is on (time-based, on an injectable clock so tests are deterministic), reports a present
load, and can be blocked by an obstacle -- the dry-run's stand-in for the simulated object:

    obstacle(proposed: {servo_id: tick}) -> {servo_id: block tick or None}

is called once per motion step with the ticks the servos would reach if nothing were in the way; a
servo cannot move past its block tick from the side it is on (it may back away freely). A servo held
at its block with torque on and its goal beyond it reports ``contact_load`` (raw load units, signed
by the direction it pushes); while moving freely it reports ``free_load``; at rest 0. An obstacle
may instead have ``block_ticks(ids, ticks) -> blocks`` (arrays in the order of ``ids``, NaN for no
block; ``bridge.obstacle.SimObstacle`` has it): the same contract without a dict per step.

The motion is vectorised: the servos' positions, goals, speeds, torque, loads and blocks are arrays
(one entry per servo, in the order of ``servos``), stepped all at once; ``mock_servos[id]`` is a view
of one servo's entries (and holds its fault hooks and other registers). A dry-run's cycle is a few
array operations, not a loop over its servos.

The writes that reach the bus are recorded in ``writes`` (``MockWrite``s, oldest first): at least
the last ``history`` of them and at most twice as many (``writes.kept()``: exactly the last
``history``), default ``HISTORY``, bounded as the emulator's servos are; ``None`` keeps every one,
for a test that needs a whole long run; 0 keeps none, as a dry-run does. Fault hooks (``fail_reads``,
``silence``, ``set_fault``, ``vanish``, ``open_error=``) let the drive loop's error paths be tested
without hardware. The mock moves no bytes: ``stats.bytes_*`` stay 0.
"""

from __future__ import annotations

import errno
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from bridge.buses.base import Bus, StatusDecode
from bridge.errors import BusError
from bridge.servo_models import Register, ServoModel, decode_all, decode_value, encode_all, encode_value

__all__ = ["HISTORY", "ManualClock", "MockBus", "MockServo", "MockWrite", "Obstacle"]

HISTORY = 1000  # writes a mock bus remembers by default (each names every servo it wrote)

Obstacle = Callable[[dict[int, int]], Mapping[int, "int | None"]]


class ManualClock:
    """A clock that only moves when told: ``clock()`` -> seconds; ``clock.advance(dt)``."""

    def __init__(self, start: float = 0.0):
        self.now = float(start)

    def __call__(self) -> float:
        return self.now

    def advance(self, dt: float) -> float:
        self.now += dt
        return self.now


@dataclass(frozen=True)
class MockWrite:
    """One write that reached the mock bus. values: {servo_id: decoded value}; kind: "sync" (one
    packet for all listed servos) or "single" (one acknowledged write)."""

    time: float
    kind: str
    register: str
    values: dict[int, int]


class _History(list):
    """A list that keeps only its last ``limit`` items (None: all of them), so ``writes`` stays a
    plain list for tests (slices, ``== []``) and bounded for a long run."""

    def __init__(self, limit: int | None):
        super().__init__()
        self.limit = limit

    def append(self, item) -> None:  # type: ignore[override]
        if self.limit == 0:
            return
        super().append(item)
        if self.limit is not None and len(self) > 2 * self.limit:
            del self[: len(self) - self.limit]  # amortised: once every ``limit`` appends

    def kept(self) -> list:
        return self if self.limit is None else self[-self.limit :]


def _fault_hook(name: str) -> property:
    """A MockServo property over attribute ``name`` whose setter tells the bus to recount its unwell
    servos. At module level, not in the class body, so mutation testing can trampoline it."""

    def put(self, value) -> None:
        setattr(self, name, value)
        self._bus._recount()

    return property(lambda self: getattr(self, name), put)


class MockServo:
    """One mock servo: a view of its entries in the bus's motion arrays (positions are float
    ticks), plus its own fault hooks and registers. Inspect it in tests."""

    def __init__(self, bus: MockBus, index: int, model: ServoModel, registers: dict[str, int]):
        self._bus = bus
        self._i = index
        self.model = model
        self.registers = registers  # other items, decoded values
        self._faults: tuple[str, ...] = ()
        self._silent = False
        self._failing: int | None = 0
        self.fail_reason = "no reply (timeout)"

    # the fault hooks: setting one tells the bus to take its careful path (see ``MockBus._unwell``)
    faults = _fault_hook("_faults")  # hardware faults reported in every status, by name
    silent = _fault_hook("_silent")  # answers nothing, hears no sync write
    failing_reads = _fault_hook("_failing")  # the next N read attempts fail (None = all of them)

    def _get(self, name: str):
        return getattr(self._bus, name)[self._i]

    def _put(self, name: str, value) -> None:
        getattr(self._bus, name)[self._i] = value
        self._bus._loads_due = True

    position = property(lambda s: float(s._get("_pos")), lambda s, v: s._put("_pos", v))
    goal = property(lambda s: int(s._get("_goal")), lambda s, v: s._put("_goal", v))
    speed = property(lambda s: float(s._get("_speed")), lambda s, v: s._put("_speed", v))  # ticks/s
    torque = property(lambda s: bool(s._get("_torque")), lambda s, v: s._put("_torque", v))
    load = property(lambda s: int(s._get("_load")), lambda s, v: s._put("_load", v))
    side = property(lambda s: int(s._get("_side")))  # which side of its block: -1 below, +1 above, 0

    @property
    def block(self) -> int | None:
        """The current block tick from the obstacle, or None."""
        b = self._get("_block")
        return None if math.isnan(b) else int(b)

    @property
    def ticks(self) -> int:
        return math.floor(self.position + 0.5)

    @property
    def pressed(self) -> bool:
        """Held at its block with torque on, its goal on the far side."""
        return bool(self._bus._pressed()[self._i])

    def __repr__(self) -> str:
        return (
            f"MockServo({self.model.name}, position={self.position:g}, goal={self.goal}, "
            f"torque={self.torque}, load={self.load}, block={self.block})"
        )


class MockBus(Bus):
    """In-memory servos; see the module docstring.

    speed: ticks/s toward the goal, one number or {servo_id: number}; default one turn per second.
    positions: {servo_id: start tick}; default each servo's safe-range centre. Goals start there too.
    obstacle: see ``Obstacle``; None = nothing in the way.
    contact_load / free_load: raw load reported when pressed against a block / while moving.
    open_error: "missing", "busy" or "denied" makes ``open()`` fail as such a port would.
    max_step_s: longest motion step (s) between obstacle checks.
    history: how many writes ``writes`` keeps (the last ones; None: all; 0: none).
    """

    protocol = "mock"
    id_range = range(0, 254)
    has_fast_sync_read = True  # as the models say (only Dynamixel 2.0 models have it)

    def __init__(
        self,
        port: str = "mock",
        baud: int = 1_000_000,
        servos: Mapping[int, ServoModel | str] | None = None,
        *,
        retries: int = 2,
        timeout_s: float | None = None,
        safe_ranges: Mapping[int, tuple[int, int]] | None = None,
        clock: Callable[[], float] | None = None,
        sync_read: str = "on",
        speed: float | Mapping[int, float] | None = None,
        positions: Mapping[int, int] | None = None,
        obstacle: Obstacle | None = None,
        contact_load: int = 400,
        free_load: int = 20,
        open_error: str | None = None,
        max_step_s: float = 0.005,
        history: int | None = HISTORY,
    ):
        super().__init__(
            port,
            baud,
            servos or {},
            retries=retries,
            timeout_s=timeout_s,
            safe_ranges=safe_ranges,
            clock=clock,
            sync_read=sync_read,
        )
        if open_error not in (None, "missing", "busy", "denied"):
            raise BusError(f"open_error must be missing, busy or denied, got {open_error!r}")
        if history is not None and (not isinstance(history, int) or history < 0):
            raise BusError(f"history must be a whole number >= 0 or None, got {history!r}")
        self.obstacle = obstacle
        self.contact_load = int(contact_load)
        self.free_load = int(free_load)
        self.open_error = open_error
        self.max_step_s = float(max_step_s)
        self.writes: list[MockWrite] = _History(history)
        self.refused: list[MockWrite] = _History(history)  # goals the firmware limits refused
        self._vanished = False
        self._names = {
            sid: {(r.address, r.size): n for n, r in m.registers.items()} for sid, m in self.servos.items()
        }
        self._ids: tuple[int, ...] = tuple(self.servos)
        self._index = {sid: i for i, sid in enumerate(self._ids)}
        n = len(self._ids)
        start = [
            int((positions or {}).get(sid, (lo + hi + 1) // 2)) for sid, (lo, hi) in self.safe_ranges.items()
        ]
        speeds = []
        for sid, model in self.servos.items():
            sp = speed.get(sid) if isinstance(speed, Mapping) else speed
            speeds.append(float(sp if sp is not None else model.ticks_per_rev))
        # the motion state, one entry per servo in ``_ids`` order
        self._pos = np.array(start, dtype=float)
        self._goal = np.array(start, dtype=float)  # whole ticks
        self._speed = np.array(speeds, dtype=float)
        self._torque = np.zeros(n, dtype=bool)
        self._load = np.zeros(n, dtype=np.int64)
        self._block = np.full(n, np.nan)  # block tick from the obstacle, NaN = none
        self._side = np.zeros(n)  # -1 below its block, +1 above, 0 unknown
        self._lim_lo = np.zeros(n)  # the firmware's position limit registers
        self._lim_hi = np.zeros(n)
        self._unwell = 0  # servos with a fault hook set (silent, failing reads, faults)
        self.mock_servos: dict[int, MockServo] = {}
        for i, (sid, model) in enumerate(self.servos.items()):
            regs = {name: reg.default for name, reg in model.registers.items()}
            regs.update(
                model_number=model.model_number,
                id=sid,
                min_position_limit=model.tick_range[0],
                max_position_limit=model.tick_range[1],
            )
            self._lim_lo[i], self._lim_hi[i] = model.tick_range
            self.mock_servos[sid] = MockServo(self, i, model, regs)
        # (sid, address, size) -> block layout; ("pack", address, size, ids, support) -> ``_packing``
        self._layouts: dict[tuple, tuple | None] = {}
        self._signed: dict[tuple[int, int], dict[int, Register | None]] = {}  # (address, size) -> id -> item
        self._rows: dict[tuple[int, ...], np.ndarray] = {}  # IDs -> rows (``_rows_of``)
        # a subclass that changes what a servo answers (tests do) always takes the per-servo path
        self._plain = (
            type(self)._answers is MockBus._answers and type(self)._status_byte is MockBus._status_byte
        )
        self._loads_due = True
        self._t = self._clock()

    # ------------------------------------------------------------------ test and dry-run hooks
    def positions_now(self) -> dict[int, int]:
        """{servo_id: present tick} after advancing the motion to now (no bus traffic)."""
        self._advance()
        return dict(zip(self._ids, np.floor(self._pos + 0.5).astype(np.int64).tolist(), strict=True))

    def goal_writes(self, servo_id: int | None = None) -> list[MockWrite]:
        """The goal-position writes recorded so far (optionally only those naming ``servo_id``)."""
        return [
            w
            for w in self.writes
            if w.register == "goal_position" and (servo_id is None or servo_id in w.values)
        ]

    def fail_reads(self, servo_id: int, count: int | None = 1, reason: str = "no reply (timeout)") -> None:
        """The next ``count`` read attempts of ``servo_id`` get no answer (None = all from now on)."""
        s = self.mock_servos[servo_id]
        s.failing_reads, s.fail_reason = count, reason
        self._recount()

    def silence(self, servo_id: int, silent: bool = True) -> None:
        """The servo stops answering anything (and hears no sync writes), or starts again."""
        self.mock_servos[servo_id].silent = silent
        self._recount()

    def set_fault(self, servo_id: int, *names: str, torque_off: bool = False) -> None:
        """Report hardware faults by name (from the model's ``hardware_error_bits`` or ``error_bits``,
        e.g. "overload", "overheating") in every status; no names clears them. ``torque_off`` also
        drops torque, as a shutdown would."""
        s = self.mock_servos[servo_id]
        known = {*s.model.hardware_error_bits.values(), *s.model.error_bits.values()}
        unknown = [n for n in names if n not in known]
        if unknown:
            raise ValueError(f"{s.model.name} has no fault {unknown[0]!r}; known: {sorted(known)}")
        s.faults = tuple(names)
        self._recount()
        if torque_off:
            self._advance()
            s.torque = False

    def vanish(self) -> None:
        """The port goes away (unplugged): every later transaction raises ``PortError``."""
        self._vanished = True

    def _recount(self) -> None:
        self._layouts.clear()  # (hardware_error_status may lie inside a block)
        self._unwell = sum(1 for s in self.mock_servos.values() if s._silent or s._failing != 0 or s._faults)

    # ------------------------------------------------------------------ motion
    def _advance(self) -> None:
        now = self._clock()
        dt, self._t = now - self._t, now
        steps = min(max(1, math.ceil(dt / self.max_step_s)), 100_000) if dt > 0 else 0
        for _ in range(steps):
            self._loads_due = True
            if not self._step(dt / steps):
                break
        if self._loads_due:  # something moved, or a goal or torque changed, since the loads were set
            self._update_loads()

    def _blocks(self, proposed: np.ndarray) -> np.ndarray:
        """The obstacle's block ticks for ``proposed`` positions: (n,) floats, NaN = no block."""
        ticks = np.floor(proposed + 0.5)
        array_form = getattr(self.obstacle, "block_ticks", None)
        if array_form is not None:
            return np.asarray(array_form(self._ids, ticks), dtype=float)
        assert self.obstacle is not None
        got = self.obstacle(dict(zip(self._ids, ticks.astype(np.int64).tolist(), strict=True)))
        return np.array([np.nan if got.get(sid) is None else int(got[sid]) for sid in self._ids], dtype=float)

    def _step(self, h: float) -> bool:
        """One motion step of ``h`` seconds, every servo at once; False when nothing can move any
        more. Per servo: toward its goal by at most speed·h while torque is on; a new block (or none)
        resets which side of it the servo is on; a servo sitting exactly on a block whose side is
        unknown may leave either way (the way it goes is its side); one that would cross its block
        stops on it; once more than half a tick away, the side is where it is."""
        pos = self._pos
        reach = self._speed * h
        # np.clip's arithmetic (max, then min), without its overhead
        step = np.minimum(np.maximum(self._goal - pos, -reach), reach)
        proposed = np.where(self._torque, pos + step, pos)
        if self.obstacle is None:
            moved = bool((proposed != pos).any())
            self._pos = proposed
            return moved
        b = self._blocks(proposed)
        has, had = ~np.isnan(b), ~np.isnan(self._block)
        if not (has.any() or had.any()):  # no block now nor before: sides and blocks stay as they are
            moved = bool((proposed != pos).any())
            self._pos = proposed
            return moved
        new = (has != had) | (has & had & (b != self._block))
        side = np.where(new, np.where(has, np.sign(pos - b), 0.0), self._side)
        self._block = np.where(new, b, self._block)
        unknown = has & (side == 0)
        side = np.where(unknown, np.sign(proposed - b), side)
        crossing = has & ~unknown & ((proposed - b) * side < 0)
        q = np.where(crossing, b, proposed)
        far = has & (np.abs(q - b) > 0.5)
        self._side = np.where(far, np.sign(q - b), side)
        moved = bool((q != pos).any())
        self._pos = q
        return moved

    def _pressed(self) -> np.ndarray:
        """(n,) bool: held at its block with torque on, its goal on the far side."""
        b = self._block
        if np.isnan(b).all():  # no servo has a block
            return np.zeros(len(b), dtype=bool)
        with np.errstate(invalid="ignore"):
            at = ~np.isnan(b) & (np.abs(self._pos - b) <= 0.5)
            return self._torque & at & (self._side != 0) & ((self._goal - b) * self._side < 0)

    def _update_loads(self) -> None:
        self._loads_due = False
        ahead = self._goal - self._pos
        towards = np.sign(ahead).astype(np.int64)
        moving = self._torque & (np.abs(ahead) > 0.5)
        self._load = np.where(
            self._pressed(), self.contact_load * towards, np.where(moving, self.free_load * towards, 0)
        )

    # ------------------------------------------------------------------ register access
    def _name(self, sid: int, reg: Register) -> str:
        return self._names[sid][(reg.address, reg.size)]

    def _get(self, sid: int, name: str) -> int:
        s = self.mock_servos[sid]
        if name == "present_position":
            return s.ticks
        if name == s.model.load_register:
            return s.load
        if name == "goal_position":
            return s.goal
        if name == "torque_enable":
            return int(s.torque)
        if name == "hardware_error_status":
            return sum(b for b, n in s.model.hardware_error_bits.items() if n in s.faults)
        return s.registers.get(name, 0)

    def _set(self, sid: int, name: str, value: int) -> bool:
        """Apply a write as the firmware would; False if refused (goal outside the limit registers)."""
        s = self.mock_servos[sid]
        i = self._index[sid]
        self._loads_due = True
        if name == "goal_position":
            if not self._lim_lo[i] <= value <= self._lim_hi[i]:
                return False
            self._goal[i] = value
        elif name == "torque_enable":
            self._torque[i] = bool(value)
        else:
            s.registers[name] = value
            self._layouts.clear()  # a block that holds this item reads it anew
            if name == "min_position_limit":
                self._lim_lo[i] = value
            elif name == "max_position_limit":
                self._lim_hi[i] = value
        return True

    def _status_byte(self, s: MockServo) -> int:
        if not s.faults:
            return 0
        if s.model.hardware_error_bits:  # Dynamixel 2.0 style: the alert bit, details in register 70
            return 0x80
        return sum(b for b, n in s.model.error_bits.items() if n in s.faults)

    def _decode_status(self, model: ServoModel, error_byte: int) -> StatusDecode:
        if model.hardware_error_bits:
            return StatusDecode(detail=bool(error_byte & 0x80))
        return super()._decode_status(model, error_byte)

    def _answers(self, sid: int, *, is_read: bool) -> bool:
        s = self.mock_servos.get(sid)
        if s is None or s.silent:
            if s is not None:
                self._record_failure(sid, "no reply (timeout)")
            return False
        if is_read and (s.failing_reads is None or s.failing_reads > 0):
            if s.failing_reads is not None:
                s.failing_reads -= 1
            self._record_failure(sid, s.fail_reason)
            return False
        self._record_status(sid, self._status_byte(s))
        return True

    def _check_port(self) -> None:
        if self._vanished:
            raise OSError(errno.EIO, "Input/output error (mock port vanished)")

    # ------------------------------------------------------------------ hooks
    def _open(self) -> None:
        reasons = {
            "missing": (errno.ENOENT, "No such file or directory"),
            "busy": (errno.EBUSY, "Device or resource busy"),
            "denied": (errno.EACCES, "Permission denied"),
        }
        if self.open_error:
            from bridge.buses.serialport import port_error

            raise port_error(self.port, OSError(*reasons[self.open_error]))
        self._vanished = False
        self._t = self._clock()

    def _close(self) -> None:
        pass

    def _drain(self) -> None:
        pass

    def _ping(self, servo_id: int) -> int | None:
        self._check_port()
        if not self._answers(servo_id, is_read=False):
            return None
        return self.mock_servos[servo_id].model.model_number

    def _sync_write(self, reg: Register, raw: Mapping[int, int]) -> None:
        self._check_port()
        self._advance()
        ids = list(raw)
        name = self._name(ids[0], reg)
        # each servo's own item at this address, where it has a sign to decode (most have none)
        signed = self._signed.setdefault((reg.address, reg.size), {})
        for sid in ids:
            if sid not in signed:
                r = self.servos[sid].reg(self._name(sid, reg))
                signed[sid] = r if r.sign_bit is not None else None
        first = signed[ids[0]]
        if all(signed[sid] is first or signed[sid] == first for sid in ids):  # one convention: at once
            got = list(raw.values())
            values = dict(zip(ids, got if first is None else decode_all(first, got), strict=True))
        else:
            values = {
                sid: v if signed[sid] is None else decode_value(signed[sid], v) for sid, v in raw.items()
            }
        now = self._clock()
        if self.writes.limit != 0:
            self.writes.append(MockWrite(now, "sync", name, values))
        if name == "goal_position":  # every cycle of a drive: at once
            idx = self._rows_of(tuple(ids))
            v = np.array(list(values.values()), dtype=float)
            hears = np.ones(len(ids), dtype=bool)
            if self._unwell:
                hears = np.array([not self.mock_servos[sid].silent for sid in ids])
            ok = hears & (self._lim_lo[idx] <= v) & (v <= self._lim_hi[idx])
            self._goal[idx[ok]] = v[ok]
            self._loads_due = True
            if ok.all():
                refused = {}
            else:
                refused = {
                    sid: values[sid] for sid, bad in zip(ids, (hears & ~ok).tolist(), strict=True) if bad
                }
        else:
            refused = {}
            for sid, value in values.items():
                if self.mock_servos[sid].silent:
                    continue
                if not self._set(sid, name, value):
                    refused[sid] = value
        if refused:
            self.refused.append(MockWrite(now, "sync", name, refused))

    def _rows_of(self, ids: tuple[int, ...]) -> np.ndarray:
        """The motion arrays' rows of ``ids`` (kept per ID list)."""
        rows = self._rows.get(ids)
        if rows is None:
            if len(self._rows) >= 64:
                self._rows.clear()
            rows = self._rows[ids] = np.array([self._index[sid] for sid in ids], dtype=np.intp)
        return rows

    def _layout(self, sid: int, reg: Register) -> tuple:
        """How servo ``sid`` fills the byte range ``reg`` (the present block): ``(position shift and
        register or None, load shift and register or None, the rest)``, each item at the bit shift
        that places it in the range's raw value (in the model's byte order); "the rest" is every
        other item inside the range, already encoded (bytes no item covers read as 0). Kept until a
        register or a fault changes (``_set``, ``_recount``)."""
        key = (sid, reg.address, reg.size)
        hit = self._layouts.get(key)
        if hit is None:
            model = self.servos[sid]
            pos = load = None
            rest = 0
            for item, r in model.registers.items():
                start = r.address - reg.address
                if not (0 <= start and start + r.size <= reg.size):
                    continue
                shift = 8 * (start if model.byte_order == "little" else reg.size - start - r.size)
                if item == "present_position":
                    pos = (shift, r)
                elif item == model.load_register:
                    load = (shift, r)
                else:
                    rest |= encode_value(r, self._get(sid, item)) << shift
            hit = self._layouts[key] = (pos, load, rest)
        return hit

    def _raw(self, sid: int, reg: Register, now: tuple | None = None) -> int:
        """What a read of ``reg``'s bytes returns, unsigned, in the model's byte order: one named item,
        or a range of them (the present block) laid out as the control table lays them out.
        ``now``: (ticks, loads) of every servo, taken once for a group read."""
        name = self._names[sid].get((reg.address, reg.size))
        if name is not None:
            return encode_value(self.servos[sid].reg(name), self._get(sid, name))
        pos, load, out = self._layout(sid, reg)
        i = self._index[sid]
        if pos is not None:
            out |= encode_value(pos[1], self.mock_servos[sid].ticks if now is None else now[0][i]) << pos[0]
        if load is not None:
            out |= encode_value(load[1], self.mock_servos[sid].load if now is None else now[1][i]) << load[0]
        return out

    def _group_read(self, reg: Register, ids: list[int], support: str | None) -> dict[int, int | None]:
        """Each servo's raw value; a servo whose model lacks ``support`` (``sync_read``,
        ``fast_sync_read``) stays silent, as its firmware does."""
        self._check_port()
        self._advance()
        now = (np.floor(self._pos + 0.5).astype(np.int64).tolist(), self._load.tolist())
        out: dict[int, int | None] = {}
        servos = self.servos
        if not self._unwell and self._plain:  # every servo answers, with a clean status
            status = self._status_seen
            pack = self._packing(reg, ids, support)
            if pack is not None:  # a present block of every servo: ``_raw``'s layout, at once
                ticks, loads = now
                each, one = pack
                if one is not None:  # one layout (one model): each item encoded at once
                    ps, preg, ls, lreg, rest, rows, sids = one
                    pe = encode_all(preg, [ticks[i] for i in rows])
                    if lreg is None:
                        got = [rest | (p << ps) for p in pe]
                    else:
                        le = encode_all(lreg, [loads[i] for i in rows])
                        got = [rest | (p << ps) | (v << ls) for p, v in zip(pe, le, strict=True)]
                    status.update(dict.fromkeys(sids, 0))
                    return dict(zip(sids, got, strict=True))
                for sid, i, ps, preg, ls, lreg, rest in each:
                    status[sid] = 0
                    v = rest | (encode_value(preg, ticks[i]) << ps)
                    out[sid] = v if lreg is None else v | (encode_value(lreg, loads[i]) << ls)
                return out
            for sid in ids:
                if support is None or getattr(servos[sid], support):
                    status[sid] = 0
                    out[sid] = self._raw(sid, reg, now)
                else:
                    out[sid] = None
            return out
        for sid in ids:
            answers = support is None or getattr(servos[sid], support)
            out[sid] = self._raw(sid, reg, now) if answers and self._answers(sid, is_read=True) else None
        return out

    def _packing(self, reg: Register, ids: list[int], support: str | None) -> tuple | None:
        """For a group read of ``reg`` from ``ids`` where it is every servo's present block (a byte
        range holding its present position) and every servo answers (``support``): per servo
        ``(id, index, position shift, register, load shift, register or None, the rest)`` of its
        ``_layout``, and where every servo has the same layout ``(position shift, register, load
        shift, register, the rest, the indices, the IDs)``, else None; or None. Kept with the
        layouts (cleared when they are)."""
        key = ("pack", reg.address, reg.size, tuple(ids), support)
        if key in self._layouts:
            return self._layouts[key]
        pack: list[tuple] | None = []
        for sid in ids:
            if (reg.address, reg.size) in self._names[sid] or (
                support is not None and not getattr(self.servos[sid], support)
            ):
                pack = None
                break
            pos, load, rest = self._layout(sid, reg)
            if pos is None:
                pack = None
                break
            ls, lreg = (0, None) if load is None else load
            pack.append((sid, self._index[sid], pos[0], pos[1], ls, lreg, rest))  # type: ignore[union-attr]
        if pack is None:
            self._layouts[key] = None
            return None
        one = None
        if pack and all(p[2:] == pack[0][2:] for p in pack):
            one = (*pack[0][2:], [p[1] for p in pack], [p[0] for p in pack])
        hit = self._layouts[key] = (tuple(pack), one)
        return hit

    def _sync_read(self, reg: Register, ids: list[int]) -> dict[int, int | None]:
        return self._group_read(reg, ids, "sync_read")

    def _fast_sync_read(self, reg: Register, ids: list[int]) -> dict[int, int | None]:
        return self._group_read(reg, ids, "fast_sync_read")

    def _read(self, servo_id: int, reg: Register) -> int | None:
        return self._group_read(reg, [servo_id], None)[servo_id]

    def _write(self, servo_id: int, reg: Register, raw: int) -> bool:
        self._check_port()
        self._advance()
        name = self._name(servo_id, reg)
        value = decode_value(self.servos[servo_id].reg(name), raw)
        record = MockWrite(self._clock(), "single", name, {servo_id: value})
        self.writes.append(record)
        if not self._answers(servo_id, is_read=False):
            return False
        if not self._set(servo_id, name, value):
            self.refused.append(record)
            raise BusError(
                f"servo {servo_id} refused {name}={value}: outside its limit registers", servo_id=servo_id
            )
        return True
