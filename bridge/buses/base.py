"""The ``Bus`` interface: one servo bus (a serial port with servos on it) in raw ticks.

Public methods live here and own everything the backends share: the open/closed lifecycle, retries
within a bus-level budget (the receive buffer is drained between tries, and after a transaction
with a failed try the next one first waits for the line to go quiet, which keeps most late replies
from being read as the answer to another request; ``read_present`` reads position and load as one
block so that no late reply of another register can be), per-servo freshness of every read,
statistics, status-byte decoding, and the last-line safety guard on goal positions. A backend
(mock, Dynamixel, Feetech) implements only the small private hooks at the bottom of ``Bus``.

Units: positions, goals and limits are raw servo ticks (ints, signed after decoding); loads are the
model's raw load/current units (``ServoModel.load_unit``); times are ``clock()`` seconds
(``time.monotonic`` unless a clock is injected).

Freshness policy: a read that failed after the retry budget is returned as ``Reading(value=None,
ok=False, time=None, error=...)``. The last good value is never handed out in its place, so a stale
value can only be used by a caller that kept it itself and knows it is old.

Errors: a failed *read* never raises; the servo's ``Reading`` says it failed (the caller decides how
many misses to tolerate: ``BusStats.consecutive_failures``). An acknowledged write (torque, a
register) that gets no answer within the budget raises ``BusTimeoutError``; a port that vanishes
raises ``PortError``; a goal outside a servo's safe range raises ``SafetyError`` and nothing is sent.
Every ``BusError`` carries ``servo_id`` where one servo is to blame; ``joint`` is left None here
(this layer does not know joints) for the drive loop to fill in.
"""

from __future__ import annotations

import numbers
import threading
import time
from abc import ABC, abstractmethod
from collections import Counter
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from bridge.buses.health import health_block
from bridge.buses.present import PresentRead, present_block
from bridge.buses.serialport import port_error
from bridge.errors import BusError, BusTimeoutError, PortError, SafetyError, ServoFaultError
from bridge.servo_models import Register, ServoModel, decode_value, encode_all, encode_value, get_model

__all__ = [
    "PRESENT_BLOCK",
    "SYNC_READ_MODES",
    "Bus",
    "BusStats",
    "PresentRead",
    "Reading",
    "StatusDecode",
    "fresh_values",
]


@dataclass(frozen=True)
class Reading:
    """One servo's answer to one read.

    value: the decoded (signed) register value, or None when the read failed.
    ok: True only when ``value`` came from this read (fresh).
    time: ``clock()`` seconds when the answer arrived; None when the read failed.
    error: why the read failed (``ok=False``), else None.
    attempts: how many tries it took (1 = first try), or were spent before giving up.
    fault: hardware faults the servo's status reported with this answer ("overload, overheating"),
        else None. A reading can be ``ok`` and carry a fault: the value is fresh, the servo is unwell.
    """

    value: int | None
    ok: bool
    time: float | None
    error: str | None = None
    attempts: int = 1
    fault: str | None = None


@dataclass(frozen=True)
class StatusDecode:
    """What a status packet's error byte says.

    faults: hardware faults by name (overload, overheating, input voltage...).
    errors: complaints about the instruction (access error, data limit, angle limit...).
    detail: the byte only says "a hardware fault, ask me" (Dynamixel 2.0 alert bit): read the model's
        ``hardware_error_status`` register for the names.
    """

    faults: tuple[str, ...] = ()
    errors: tuple[str, ...] = ()
    detail: bool = False


@dataclass
class BusStats:
    """Counters since the bus was made (or ``reset_stats()``).

    packets_sent: instruction packets put on the wire (a sync read counts once; a ping that also reads
        the model number -- Protocol 1.0, Feetech -- counts as its PING + READ).
    retries: per-servo re-tries of reads and acknowledged writes (a sync read re-tried for 2 servos
        counts 2).
    attempt_failures: per servo, tries that got no usable answer (each one, including those a retry
        later fixed).
    read_failures: per servo, reads handed back as not ok after the whole budget.
    consecutive_failures: per servo, failed reads since its last good one (0 when healthy).
    bytes_written / bytes_read: bytes through the serial port (0 on the mock).
    """

    packets_sent: int = 0
    retries: int = 0
    attempt_failures: Counter = field(default_factory=Counter)
    read_failures: Counter = field(default_factory=Counter)
    consecutive_failures: Counter = field(default_factory=Counter)
    bytes_written: int = 0
    bytes_read: int = 0

    def copy(self) -> BusStats:
        return BusStats(
            self.packets_sent,
            self.retries,
            Counter(self.attempt_failures),
            Counter(self.read_failures),
            Counter(self.consecutive_failures),
            self.bytes_written,
            self.bytes_read,
        )


def fresh_values(readings: Mapping[int, Reading]) -> dict[int, int]:
    """Only the fresh values of a read: {servo_id: value} for the readings that are ok."""
    return {sid: r.value for sid, r in readings.items() if r.ok and r.value is not None}


class _Group:
    """Servos whose item lives at the same (address, size): one sync op. ``reg`` is the first
    servo's register (what goes on the wire); ``regs`` each servo's own (for its sign encoding).
    ``fast``: the sync op is a FAST_SYNC_READ (every servo of ``sync`` has it)."""

    __slots__ = ("fast", "ids", "reg", "regs_by_id", "single", "sync", "uniform")

    def __init__(self, reg: Register, ids: tuple[int, ...], regs: tuple[Register, ...], sync, single, fast):
        self.reg = reg
        self.ids = ids
        self.sync: list[int] = sync  # read with one sync read
        self.single: list[int] = single  # read one by one (protocol or model has no sync read)
        self.fast: bool = fast
        self.regs_by_id = dict(zip(ids, regs, strict=True))
        self.uniform = all(r == reg for r in regs)  # every servo's item is the first's: encoded at once


SYNC_READ_MODES = ("auto", "on", "off")  # a bus's ``sync_read`` setting (hand file ``buses.<name>``)


PRESENT_BLOCK = "present block"  # the plan name of ``read_present`` (no register has a space in its name)
HEALTH_BLOCK = "health block"  # the plan name of ``read_health``
_MAX_PLANS = 64  # cached transaction plans per bus (callers use a handful of ID sets)


class Bus(ABC):
    """One servo bus. Construct, then ``open()`` (or use it as a context manager); ``close()`` is
    idempotent and safe after a failed open.

    port: any string the backend opens (a device path, a pty path, a pyserial URL; "mock" for the mock).
    baud: line speed (bit/s).
    servos: {servo_id: ServoModel (or a model name)} -- the servos this bus commands and reads.
    retries: re-tries per servo after a failed read or unacknowledged write (the bus's budget).
    timeout_s: per-reply timeout; None = the SDK's own (about 34 ms at 1 Mbps).
    safe_ranges: {servo_id: (lo, hi)} ticks a goal may take; default the model's ``tick_range``.
    clock: the time source for ``Reading.time`` (seconds, monotonic).
    sync_read: how present values are read where the models have group reads -- ``"on"``: as the
        model data says (a FAST_SYNC_READ when every servo of a group has it, else a SYNC_READ for
        the servos that have it, one READ for the others) -- the default; ``"off"``: one READ per
        servo; ``"auto"`` (a hand file's default): as ``"on"``, but the first group read is a
        probe: when no servo answers a fast sync read the bus falls back to the plain sync read, and
        when none answers that, to one READ per servo, for the rest of its life (``read_report()``
        says what it chose and why).
    """

    protocol: ClassVar[str] = ""  # the registry name: "mock", "dynamixel2", ...
    id_range: ClassVar[range] = range(0, 253)  # the servo IDs a scan tries by default
    has_sync_read: ClassVar[bool] = True  # the protocol has SYNC_READ (per-model support is data too)
    has_fast_sync_read: ClassVar[bool] = False  # the backend speaks FAST_SYNC_READ (Dynamixel 2.0)
    has_broadcast_ping: ClassVar[bool] = False  # the backend can PING the broadcast ID (Dynamixel 2.0)

    def __init__(
        self,
        port: str,
        baud: int,
        servos: Mapping[int, ServoModel | str],
        *,
        retries: int = 2,
        timeout_s: float | None = None,
        safe_ranges: Mapping[int, tuple[int, int]] | None = None,
        clock: Callable[[], float] | None = None,
        sync_read: str = "on",
    ):
        self._is_open = False  # first, so close() on a half-built bus is harmless
        self._lock = threading.RLock()
        self.port = str(port)
        self.baud = int(baud)
        if not isinstance(retries, int) or retries < 0:
            raise BusError(f"retries must be a whole number >= 0, got {retries!r}")
        self.retries = retries
        if timeout_s is not None and not timeout_s > 0:
            raise BusError(f"timeout_s must be > 0 s, got {timeout_s!r}")
        self.timeout_s = timeout_s
        if sync_read not in SYNC_READ_MODES:
            raise BusError(f"sync_read must be one of {', '.join(SYNC_READ_MODES)}, got {sync_read!r}")
        self.sync_read = sync_read
        self._probe = sync_read == "auto"  # the next group read decides what this bus's firmware answers
        self._no_fast = self._no_sync = sync_read == "off"
        self._read_notes: list[str] = []
        self._clock = clock or time.monotonic
        self.servos: dict[int, ServoModel] = {}
        for sid, model in servos.items():
            model = get_model(model) if isinstance(model, str) else model
            if not isinstance(sid, int) or sid not in self.id_range:
                raise BusError(
                    f"servo ID {sid!r} is outside {self.protocol}'s IDs "
                    f"{self.id_range.start}..{self.id_range.stop - 1}",
                    servo_id=sid if isinstance(sid, int) else None,
                )
            if self.protocol != "mock" and model.protocol != self.protocol:
                raise BusError(
                    f"servo {sid} is a {model.name}, which speaks {model.protocol}, not {self.protocol}",
                    servo_id=sid,
                )
            self.servos[sid] = model
        self.safe_ranges: dict[int, tuple[int, int]] = {}
        for sid, model in self.servos.items():
            lo, hi = (safe_ranges or {}).get(sid, model.tick_range)
            mlo, mhi = model.tick_range
            if not (mlo <= lo <= hi <= mhi):
                raise SafetyError(
                    f"servo {sid}: safe range {lo}..{hi} ticks must be ordered and inside the "
                    f"{model.name}'s range {mlo}..{mhi}"
                )
            self.safe_ranges[sid] = (int(lo), int(hi))
        unknown = sorted(set(safe_ranges or {}) - set(self.servos))
        if unknown:
            raise BusError(f"safe_ranges names servos not on this bus: {unknown}", servo_id=unknown[0])
        self.stats = BusStats()
        self._status_seen: dict[int, int] = {}  # filled by backends during one hook call
        self._failure_seen: dict[int, str] = {}
        self._last_status: dict[int, int] = {}
        self._faults: dict[int, tuple[str, ...]] = {}
        self._unsettled = False  # the last transaction had a failed try, whose replies may still come
        # (model name, error byte) -> StatusDecode: _decode_status is a pure function of the two
        self._status_cache: dict[tuple[str, int], StatusDecode] = {}
        self._zero: dict[int, StatusDecode] | None = None  # ``_zero_decodes``, made on first use
        # (item name, servo IDs) -> how a transaction on them is grouped (``servos`` is fixed once made)
        self._plans: dict[tuple[str, tuple[int, ...]], tuple[_Group, ...]] = {}
        self._present_blocks: dict[tuple[int, ...], tuple] = {}  # IDs -> ``_blocks_of``

    # ------------------------------------------------------------------ lifecycle
    @property
    def is_open(self) -> bool:
        return self._is_open

    def open(self) -> Bus:
        """Open the port. A missing, busy or inaccessible port raises ``PortError``; nothing is sent.
        Opening an open bus does nothing. Returns self."""
        with self._lock:
            if self._is_open:
                return self
            try:
                self._open()
            except BaseException as err:
                try:
                    self._close()
                except Exception:  # cleanup of a half-open port must not mask err
                    pass
                if isinstance(err, BusError) or not isinstance(err, OSError):
                    raise
                raise port_error(self.port, err) from err
            self._is_open = True  # last: a failed open leaves the bus closed
            return self

    def close(self) -> None:
        """Close the port. Idempotent; never raises for a port that is already gone. Torque is left
        as it is: call ``torque_off_all()`` first on an exit path."""
        with self._lock:
            if not self._is_open:
                return
            self._is_open = False
            try:
                self._close()
            except OSError:
                pass

    def __enter__(self) -> Bus:
        return self.open()

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "open" if self._is_open else "closed"
        return f"{type(self).__name__}({self.port!r}, {self.baud}, servos={sorted(self.servos)}, {state})"

    # ------------------------------------------------------------------ discovery
    def ping(self, servo_id: int, *, retries: int | None = None) -> int | None:
        """The model number servo ``servo_id`` answers with, or None if it does not answer within
        ``retries`` re-tries (default: the bus's budget)."""
        self._require_open()
        budget = self.retries if retries is None else retries
        with self._lock:
            for attempt in range(budget + 1):
                if attempt:
                    self._retry_pause()
                    self.stats.retries += 1
                self.stats.packets_sent += 1
                number = self._call(self._ping, servo_id)
                self._absorb_statuses()
                self._failure_seen.clear()
                if number is not None:
                    return int(number)
            return None

    def broadcast_ping(self) -> dict[int, int] | None:
        """{servo ID: model number} of every servo that answers one PING to the broadcast ID (each
        replies in turn, in ID order), or None where the backend has no broadcast ping. Much faster
        than pinging every ID: one wait instead of one timeout per absent ID."""
        self._require_open()
        if not self.has_broadcast_ping:
            return None
        with self._lock:
            self.stats.packets_sent += 1
            found = self._call(self._broadcast_ping)
            self._status_seen.clear()
            self._failure_seen.clear()
            return dict(sorted(found.items()))

    def _broadcast_ping(self) -> dict[int, int]:
        """Backends with ``has_broadcast_ping``: {id: model number} of the servos that answered."""
        raise NotImplementedError(f"{type(self).__name__} has no broadcast ping")

    def scan(
        self, ids: Iterable[int] | None = None, *, retries: int = 0
    ) -> list[tuple[int, int, str | None]]:
        """Ping every ID in ``ids`` (default: every ID the protocol allows) and list the servos that
        answer: [(servo_id, model_number, model name or None if the number is unknown)]."""
        from bridge.servo_models import model_by_number

        found = []
        for sid in self.id_range if ids is None else ids:
            number = self.ping(sid, retries=retries)
            if number is not None:
                model = model_by_number(self.protocol, number)
                found.append((sid, number, model.name if model else None))
        return found

    # ------------------------------------------------------------------ goals and torque
    def check_goals(self, goals: Mapping[int, int]) -> None:
        """Raise ``SafetyError`` (naming every servo, value and limit) if any goal is not an integer
        tick inside its servo's safe range, or names a servo not on this bus. Sends nothing."""
        problems = []
        first: tuple[int, object, tuple[int, int] | None] | None = None
        for sid, ticks in goals.items():
            if sid not in self.servos:
                problems.append(f"servo {sid} is not on this bus (servos: {sorted(self.servos)})")
                first = first or (sid, ticks, None)
                continue
            lo, hi = self.safe_ranges[sid]
            if type(ticks) is int and lo <= ticks <= hi:  # the usual case, without the ABC check
                continue
            if isinstance(ticks, bool) or not isinstance(ticks, numbers.Integral):
                problems.append(f"servo {sid}: goal {ticks!r} is not a whole number of ticks")
            elif not lo <= ticks <= hi:
                problems.append(f"servo {sid}: goal {int(ticks)} ticks is outside its safe range {lo}..{hi}")
            else:
                continue
            first = first or (sid, ticks, (lo, hi))
        if problems:
            err = SafetyError("refused, nothing sent: " + "; ".join(problems))
            err.servo_id, err.value, err.limit = first  # type: ignore[attr-defined]
            err.joint = None  # type: ignore[attr-defined]  # the drive loop may name it
            raise err

    def write_goals(self, goals: Mapping[int, int]) -> None:
        """Send goal positions {servo_id: ticks} -- one sync-write packet for the whole bus where the
        protocol has it. The last-line guard runs first: one bad goal and nothing is sent."""
        self._require_open()
        self.check_goals(goals)
        if not goals:
            return
        self._sync_write_named("goal_position", {sid: int(v) for sid, v in goals.items()})

    def set_torque(self, ids: Iterable[int], on: bool) -> None:
        """Turn torque on or off on each servo, acknowledged per servo, re-tried within the budget.
        Every servo is tried; then ``BusTimeoutError`` names those that never acknowledged."""
        self._require_open()
        failed = self._write_each("torque_enable", {sid: int(bool(on)) for sid in self._check_ids(ids)})
        if failed:
            sid = next(iter(failed))
            raise BusTimeoutError(
                f"torque {'on' if on else 'off'} not acknowledged by servo(s) "
                + ", ".join(f"{s} ({why})" for s, why in failed.items()),
                servo_id=sid,
            )

    def torque_off_all(self) -> list[BusError]:
        """Turn torque off on every servo of this bus, for exit paths: never raises. A broadcast sync
        write goes first (reaches every live servo at once), then an acknowledged write per servo.
        Returns one ``BusError`` (with ``servo_id``) per servo that did not acknowledge; [] = all off."""
        with self._lock:
            if not self._is_open:
                return [
                    BusError(
                        f"servo {sid}: torque not turned off: bus on {self.port} is not open", servo_id=sid
                    )
                    for sid in self.servos
                ]
            try:
                self._call(self._drain)
            except Exception:  # best effort on the way out
                pass
            try:
                self._sync_write_named("torque_enable", dict.fromkeys(self.servos, 0))
            except Exception:  # the per-servo writes below report what failed
                pass
            try:
                failed = self._write_each("torque_enable", dict.fromkeys(self.servos, 0))
            except Exception as err:  # the port is gone (PortError) or worse: every servo failed
                kind = type(err) if isinstance(err, BusError) else BusError
                return [
                    kind(f"servo {sid}: torque not turned off: {err}", servo_id=sid) for sid in self.servos
                ]
            return [
                BusTimeoutError(f"servo {sid}: torque off not acknowledged ({why})", servo_id=sid)
                for sid, why in failed.items()
            ]

    # ------------------------------------------------------------------ reads
    def read_positions(self, ids: Iterable[int] | None = None) -> dict[int, Reading]:
        """Present position (ticks) of each servo (default: all), from one read of its present block
        (``read_present``): one sync-read request per cycle where the protocol and model have it,
        else one READ per servo. Failed servos are re-tried (only they) within the budget; good
        values from a partly failed sync read are kept. Reading the block, not the bare register,
        gives every present-value read the same length, so a late reply of a load read can never
        be taken for a position (and the other way round)."""
        return self.read_present(ids, loads=())[0]

    def read_loads(self, ids: Iterable[int] | None = None) -> dict[int, Reading]:
        """Present load or current of each servo (the model's ``load_register``; signed, in
        ``ServoModel.load_unit``), from one read of its present block like ``read_positions``. A
        model with no load register gives ``Reading(None, ok=False, error="... has no load
        register")``."""
        ids = self._check_ids(ids)
        return self.read_present(ids, loads=ids)[1]

    def read_present(
        self, ids: Iterable[int] | None = None, *, loads: Iterable[int] | None = None
    ) -> tuple[dict[int, Reading], dict[int, Reading]]:
        """Present position and present load of each servo (default: all) from ONE read of its
        model's present block (``buses.present``: the byte range from present position through
        present load): one sync read per block where the protocol and model have it, else one READ
        per servo, re-tried like ``read_register``. Returns ({id: position}, {id: load}); a servo's
        two readings come from the same reply (same ``ok``, ``time``, ``attempts``, ``fault``).
        ``loads``: the servos whose load is handed back (default: all); the block is read whole
        either way. A model with no load register gives ``Reading(None, ok=False, error="... has no
        load register")`` for its load, as ``read_loads`` does.

        What this read guarantees, and what it does not:

        - A reply of another register is never decoded as this one, however late it comes: every
          present-value read (``read_positions`` and ``read_loads`` too) has the block's length and a
          status of any other length is skipped.
        - A late reply to the same block from an earlier transaction cannot be told apart by its
          length. It is bounded in time: a reply that comes while its own transaction still waits is
          that transaction's answer (the same moment); after a transaction with a failed try the
          next one first waits until the line has been quiet for two reply timeouts (``_settle``).
          So a block is taken for a later transaction's only if it arrives after that settle: more
          than three reply timeouts after the request it answers (``timeout_s``, else the SDK's
          34 ms: about 0.1 s), with the line silent for the last two. It is then a true position and
          load of that same servo, taken together at one moment, but older than the ``time`` this
          reading carries; nothing in a Feetech or Protocol 1.0 status bounds by how much.
        """
        self._require_open()
        ids = self._check_ids(ids)
        wanted = ids if loads is None else self._check_ids(loads)
        read = self.read_present_arrays(ids)
        positions: dict[int, Reading] = {}
        out_loads: dict[int, Reading] = {}
        wanted_set = set(wanted)
        columns = (read.positions, read.loads, read.ok, read.times, read.attempts)
        for sid, p, load, ok, t, tries in zip(read.ids, *(c.tolist() for c in columns), strict=True):
            fault = read.faults.get(sid)
            if ok:
                # the same reply: the same ok, time, attempts and fault
                positions[sid] = Reading(p, True, t, None, tries, fault)
            else:
                positions[sid] = Reading(None, False, None, error=read.errors[sid], attempts=tries)
            if sid not in wanted_set:
                continue
            if present_block(self.servos[sid]).load is None:
                out_loads[sid] = self._no_load(sid)
            elif ok:
                out_loads[sid] = Reading(load, True, t, None, tries, fault)
            else:
                out_loads[sid] = positions[sid]
        return positions, {sid: out_loads[sid] for sid in wanted if sid in out_loads}

    def read_present_arrays(self, ids: Iterable[int] | None = None) -> PresentRead:
        """``read_present`` as arrays, in the order of ``ids`` (default: all): the same one read of
        each servo's present block, the same retries and the same guarantees, without a ``Reading``
        per servo and value. Where a servo's read failed its position and load are 0 and ``ok`` /
        ``load_ok`` False: use the masks, never the value, of a failed read."""
        self._require_open()
        ids = self._check_ids(ids)
        values, times, tries, faults, errors = self._read_plan_raw(self._plan(PRESENT_BLOCK, ids), ids)
        n = len(ids)
        ok = np.fromiter((sid in values for sid in ids), dtype=bool, count=n)
        blocks = self._blocks_of(ids)
        if blocks[0] is not None and not errors:  # one model's block, every servo fresh: at once
            p, v = blocks[0].split_all([values[sid] for sid in ids])
            positions = np.array(p, dtype=np.int64)
            loads = np.zeros(n, dtype=np.int64) if v is None else np.array(v, dtype=np.int64)
            load_ok = ok if v is not None else np.zeros(n, dtype=bool)
        else:
            positions, loads = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
            load_ok = np.zeros(n, dtype=bool)
            for i, (sid, block) in enumerate(zip(ids, blocks[1], strict=True)):
                if sid in values:
                    position, load = block.split(values[sid])
                    positions[i] = position
                    if load is not None:
                        loads[i], load_ok[i] = load, True
        return PresentRead(
            tuple(ids),
            positions,
            loads,
            ok,
            load_ok,
            np.array([times.get(sid, np.nan) for sid in ids], dtype=float),
            np.array([tries[sid] for sid in ids], dtype=np.int64),
            faults,
            errors,
        )

    def _blocks_of(self, ids: list[int]):
        """(the one present block of ``ids``' models, or None when they differ; each servo's block),
        kept per ID list like the plans."""
        key = tuple(ids)
        hit = self._present_blocks.get(key)
        if hit is None:
            each = tuple(present_block(self.servos[sid]) for sid in ids)
            one = each[0] if each and all(b is each[0] for b in each) else None
            if len(self._present_blocks) >= _MAX_PLANS:
                self._present_blocks.clear()
            hit = self._present_blocks[key] = (one, each)
        return hit

    def read_health(
        self, ids: Iterable[int] | None = None
    ) -> tuple[dict[int, Reading], dict[int, float | None]]:
        """Present temperature (°C) and input voltage of each servo (default: all) from ONE read of
        its model's health block (``buses.health``: one sync read per block where the protocol and
        model have it, else one READ per servo, re-tried like ``read_register``). Returns
        ({id: temperature Reading}, {id: voltage in V}: the float, or None when the read failed);
        a model without a health block is left out of both."""
        self._require_open()
        ids = [sid for sid in self._check_ids(ids) if health_block(self.servos[sid]) is not None]
        if not ids:
            return {}, {}
        raw = self._read_plan(self._plan(HEALTH_BLOCK, ids), ids, None)
        temperatures: dict[int, Reading] = {}
        volts: dict[int, float | None] = {}
        for sid in ids:
            r = raw[sid]
            if r.ok:
                v, c = health_block(self.servos[sid]).split(r.value)  # type: ignore[union-attr, arg-type]
                temperatures[sid] = Reading(c, True, r.time, None, r.attempts, r.fault)
                volts[sid] = v
            else:
                temperatures[sid], volts[sid] = r, None
        return temperatures, volts

    def _no_load(self, sid: int) -> Reading:
        model = self.servos[sid]
        why = "has no load register" if model.load_register is None else "has its load too far from position"
        return Reading(None, False, None, error=f"{model.name} {why}")

    def read_register(self, name: str, ids: Iterable[int] | None = None) -> dict[int, Reading]:
        """Any control-table item by name (see ``servo_models``), decoded, per servo, with retries.
        Status packets of Feetech and Protocol 1.0 do not say which address they answer: a late
        reply to a read of another item of the same width can be taken for this one's (see
        ``read_present``, which the drive loop uses for the values it reads every cycle)."""
        self._require_open()
        ids = self._check_ids(ids)
        plan = self._plan(name, ids)  # KeyError naming the model if it has no such item
        regs = {sid: reg for g in plan for sid, reg in g.regs_by_id.items()}
        return self._read_plan(plan, ids, regs)

    def _read_plan(
        self, plan: tuple[_Group, ...], ids: list[int], regs: Mapping[int, Register] | None
    ) -> dict[int, Reading]:
        """Read a plan with retries: {id: Reading}. ``regs``: decode each value with its servo's
        register (sign conventions); None: hand back the raw unsigned value."""
        values, times, tries, faults, errors = self._read_plan_raw(plan, ids)
        results: dict[int, Reading] = {}
        for sid in ids:
            value = values.get(sid)
            if value is None:
                results[sid] = Reading(None, False, None, error=errors[sid], attempts=tries[sid])
                continue
            reg = None if regs is None else regs[sid]
            results[sid] = Reading(
                value if reg is None or reg.sign_bit is None else decode_value(reg, value),
                True,
                times[sid],
                None,
                tries[sid],
                faults.get(sid),
            )
        return results

    def _read_plan_raw(
        self, plan: tuple[_Group, ...], ids: list[int]
    ) -> tuple[dict[int, int], dict[int, float], dict[int, int], dict[int, str], dict[int, str]]:
        """Read a plan with retries, the raw form of ``_read_plan``: ({id: raw value} of the fresh,
        {id: clock() of its answer}, {id: tries}, {id: fault names} where its status reported a
        hardware fault with the answer, {id: why} of the servos that failed)."""
        with self._lock:
            values: dict[int, int] = {}
            times: dict[int, float] = {}
            faults_at: dict[int, str] = {}
            attempts = dict.fromkeys(ids, 0)
            pending = ids
            reasons: dict[int, str] = {}
            self._settle_line()
            for attempt in range(self.retries + 1):
                if not pending:
                    break
                if attempt:
                    self._retry_pause()
                    self.stats.retries += len(pending)
                raw = self._read_once(plan, pending, reasons)
                now = self._clock()
                failed = []
                faults = self._faults
                stats = self.stats
                if not attempt and all(raw.get(sid) is not None for sid in pending):
                    # every servo answered the first try (the usual read): the loop below, at once
                    values = {sid: raw[sid] for sid in pending}
                    times = dict.fromkeys(pending, now)
                    attempts = dict.fromkeys(pending, 1)
                    faults_at = {sid: ", ".join(f) for sid in pending if (f := faults.get(sid))}
                    dict.update(stats.consecutive_failures, dict.fromkeys(pending, 0))
                    pending = []
                    break
                for sid in pending:
                    attempts[sid] += 1
                    value = raw.get(sid)
                    if value is None:
                        stats.attempt_failures[sid] += 1
                        failed.append(sid)
                        continue
                    values[sid] = value
                    times[sid] = now
                    fault = faults.get(sid)
                    if fault:
                        faults_at[sid] = ", ".join(fault)
                    stats.consecutive_failures[sid] = 0
                pending = failed
            # replies to a failed try may still be on their way: the next transaction settles first
            self._unsettled = bool(pending) or any(n > 1 for n in attempts.values())
            errors = {}
            for sid in pending:
                self.stats.read_failures[sid] += 1
                self.stats.consecutive_failures[sid] += 1
                errors[sid] = reasons.get(sid, "no reply")
            return values, times, attempts, faults_at, errors

    def write_register(self, servo_id: int, name: str, value: int) -> None:
        """Write one control-table item on one servo, acknowledged, re-tried within the budget.
        Goal positions go through the safety guard. Raises ``BusTimeoutError`` or ``BusError``."""
        self._require_open()
        self._check_ids([servo_id])
        if name == "goal_position":
            self.check_goals({servo_id: value})
        failed = self._write_each(name, {servo_id: int(value)})
        if failed:
            raise BusTimeoutError(
                f"servo {servo_id}: write of {name}={value} failed: {failed[servo_id]}", servo_id=servo_id
            )

    # ------------------------------------------------------------------ faults
    def faults(self) -> dict[int, tuple[str, ...]]:
        """{servo_id: fault names} for the servos whose last status reported a hardware fault."""
        return {sid: f for sid, f in self._faults.items() if f}

    def last_status(self) -> dict[int, int]:
        """{servo_id: the raw error byte of its last status packet}."""
        return dict(self._last_status)

    def check_faults(self) -> None:
        """Raise ``ServoFaultError`` for the first servo whose last status reported a fault."""
        for sid, names in self.faults().items():
            raise ServoFaultError(f"servo {sid} reports {', '.join(names)}", servo_id=sid)

    def reset_stats(self) -> None:
        self.stats = BusStats()

    # ------------------------------------------------------------------ for backends
    def _record_status(self, servo_id: int, error_byte: int) -> None:
        """Backends call this for every status packet they receive (its ID and error byte)."""
        self._status_seen[servo_id] = error_byte

    def _record_failure(self, servo_id: int, reason: str) -> None:
        """Backends call this when a servo's answer is missing or unusable (why, in a few words)."""
        self._failure_seen[servo_id] = reason

    def _decode_status(self, model: ServoModel, error_byte: int) -> StatusDecode:
        """Default: every known bit of ``model.error_bits`` is a hardware fault; unknown bits ignored.
        Overrides must depend only on the model and the byte: the bus caches the result per pair."""
        names = tuple(name for bit, name in model.error_bits.items() if error_byte & bit)
        return StatusDecode(faults=names)

    # ------------------------------------------------------------------ internals
    def _require_open(self) -> None:
        if not self._is_open:
            raise BusError(f"bus on {self.port} is not open")

    def _check_ids(self, ids: Iterable[int] | None) -> list[int]:
        if ids is None:
            return list(self.servos)
        ids = list(dict.fromkeys(ids))
        unknown = [sid for sid in ids if sid not in self.servos]
        if unknown:
            raise BusError(
                f"servo {unknown[0]} is not on the bus on {self.port} (servos: {sorted(self.servos)})",
                servo_id=unknown[0],
            )
        return ids

    def _call(self, hook: Callable, *args):
        """Run one backend hook; a failing port becomes ``PortError``, and so does a line that
        returns what was sent (``_line_problem``)."""
        try:
            result = hook(*args)
        except BusError:
            raise
        except OSError as err:
            raise port_error(self.port, err) from err
        finally:
            self._after_io()
        problem = self._line_problem()
        if problem:
            err = PortError(f"port {self.port}: {problem}")
            err.port = self.port
            raise err
        return result

    def _line_problem(self) -> str | None:
        """Something wrong with the line itself, seen during the last hook (a serial backend reports
        its own packets coming back: an echo), or None."""
        return None

    def _after_io(self) -> None:
        """Called after every hook: a serial backend copies its byte counters into ``stats`` here."""
        return None

    def _retry_pause(self) -> None:
        """Between tries: drain the receive buffer so a late reply is not read as the next answer.
        (A late reply to an earlier try of the same transaction that answers a later try is harmless:
        same register, same moment.)"""
        self._call(self._drain)

    def _settle_line(self) -> None:
        """Before a transaction, when the last one needed a retry: replies to its tries may still be
        on their way, and must not be taken for this transaction's answers. ``_settle`` drops those
        that come within its quiet window; a later one of the same length still can be (on Feetech a
        2-byte position looks exactly like a 2-byte load: hence ``read_present``'s single block)."""
        if self._unsettled:
            self._call(self._settle)
            self._unsettled = False

    def _settle(self) -> None:
        """Drop what is waiting in the receive buffer. Serial backends override it to also wait until
        the line has been quiet for a reply timeout; the default just drains."""
        self._drain()

    def _absorb_statuses(self, *, detail_ok: bool = True) -> dict[int, StatusDecode]:
        """Decode the status bytes the last hook recorded; update faults; return them per servo."""
        seen, self._status_seen = self._status_seen, {}
        last, servos, cache = self._last_status, self.servos, self._status_cache
        if not any(seen.values()):  # every status clean (the usual read): the loop below, at once
            zero = self._zero_decodes()
            if zero is not None and seen.keys() <= zero.keys():
                last.update(seen)
                decoded = {sid: zero[sid] for sid in seen}
                self._faults.update({sid: dec.faults for sid, dec in decoded.items()})
                return decoded
        decoded = {}
        for sid, byte in seen.items():
            previous = last.get(sid)
            last[sid] = byte
            model = servos.get(sid)
            if model is None:
                continue
            dec = cache.get((model.name, byte))
            if dec is None:
                dec = cache[(model.name, byte)] = self._decode_status(model, byte)
            faults = dec.faults
            if not dec.detail:
                pass
            elif previous == byte and self._faults.get(sid):
                faults = self._faults[sid]  # same alert as last time: no need to ask again
            elif detail_ok and model.has("hardware_error_status"):
                faults = faults + self._hardware_detail(sid, model)
            elif not faults:
                faults = self._faults.get(sid) or ("hardware error",)
            self._faults[sid] = faults
            decoded[sid] = dec
        return decoded

    def _zero_decodes(self) -> dict[int, StatusDecode] | None:
        """{id: the decode of an error byte of 0} for every servo of the bus (from the status cache),
        or None where one of them says "ask for the detail" (then each status goes the long way)."""
        if self._zero is None:
            zero = {}
            for sid, model in self.servos.items():
                dec = self._status_cache.get((model.name, 0))
                if dec is None:
                    dec = self._status_cache[(model.name, 0)] = self._decode_status(model, 0)
                zero[sid] = dec
            self._zero = zero if not any(d.detail for d in zero.values()) else {}
        return self._zero or None

    def _hardware_detail(self, sid: int, model: ServoModel) -> tuple[str, ...]:
        reg = model.reg("hardware_error_status")
        self.stats.packets_sent += 1
        raw = self._call(self._read, sid, reg)
        self._absorb_statuses(detail_ok=False)
        self._failure_seen.pop(sid, None)
        if raw is None:
            return self._faults.get(sid) or ("hardware error (details unreadable)",)
        names = tuple(name for bit, name in model.hardware_error_bits.items() if raw & bit)
        return names or ("hardware error",)

    def _reg_of(self, sid: int, name: str) -> Register:
        """Servo ``sid``'s register called ``name``, or its present block for ``PRESENT_BLOCK`` (its
        health block for ``HEALTH_BLOCK``)."""
        model = self.servos[sid]
        if name == PRESENT_BLOCK:
            return present_block(model).register
        if name == HEALTH_BLOCK:
            block = health_block(model)
            if block is None:
                raise KeyError(f"{model.name} has no voltage and temperature registers side by side")
            return block.register
        return model.reg(name)

    def _groups(self, name: str, ids: Iterable[int]) -> dict[tuple[int, int], list[int]]:
        """Servos grouped by where the named item lives (address, size): one sync op per group."""
        groups: dict[tuple[int, int], list[int]] = {}
        for sid in ids:
            reg = self._reg_of(sid, name)
            groups.setdefault((reg.address, reg.size), []).append(sid)
        return groups

    def _plan(self, name: str, ids: Iterable[int]) -> tuple[_Group, ...]:
        """``_groups`` with each group's registers and its sync-read / single-read split, cached per
        (name, IDs in order). Raises the model's KeyError if a servo has no such item."""
        key = (name, tuple(ids))
        plan = self._plans.get(key)
        if plan is None:
            groups = []
            for group in self._groups(name, key[1]).values():
                sync = [s for s in group if self._sync_ok(s)]
                fast = bool(sync) and all(self._fast_ok(s) for s in sync)
                groups.append(
                    _Group(
                        self._reg_of(group[0], name),
                        tuple(group),
                        tuple(self._reg_of(s, name) for s in group),
                        sync,
                        [s for s in group if s not in sync],
                        fast,
                    )
                )
            plan = tuple(groups)
            if len(self._plans) >= _MAX_PLANS:
                self._plans.clear()
            self._plans[key] = plan
        return plan

    def _sync_ok(self, sid: int) -> bool:
        """Servo ``sid`` is read with a group read: the protocol, the model and the bus allow it."""
        return self.has_sync_read and self.servos[sid].sync_read and not self._no_sync

    def _fast_ok(self, sid: int) -> bool:
        """Servo ``sid``'s group read may be a FAST_SYNC_READ."""
        return self.has_fast_sync_read and self.servos[sid].fast_sync_read and not self._no_fast

    def read_scheme(self) -> str:
        """How this bus reads its servos' present blocks now: ``fast`` (one FAST_SYNC_READ), ``sync``
        (one SYNC_READ), ``single`` (one READ per servo), or ``mixed`` (a sync read for some, READs
        for the others; or several groups)."""
        plan = self._plan(PRESENT_BLOCK, list(self.servos)) if self.servos else ()
        kinds = set()
        for g in plan:
            if g.sync:
                kinds.add("fast" if g.fast else "sync")
            if g.single:
                kinds.add("single")
        return kinds.pop() if len(kinds) == 1 else ("mixed" if kinds else "single")

    def read_report(self) -> dict[str, object]:
        """For a log's sidecar: the ``sync_read`` setting, the scheme chosen, whether the ``auto``
        probe ran (it does at the first group read; a bus read servo by servo has nothing to probe),
        and its findings (e.g. "no servo ... answered FAST_SYNC_READ (0x8A): plain SYNC_READ")."""
        return {
            "sync_read": self.sync_read,
            "scheme": self.read_scheme(),
            "probed": self.sync_read == "auto" and not self._probe,
            "notes": list(self._read_notes),
        }

    def _probe_down(
        self, reg: Register, sync: list[int], fast: bool, got: dict[int, int | None]
    ) -> tuple[dict[int, int | None], list[int]]:
        """The ``auto`` probe, after a bus's first group read (``got``, of ``sync``; a FAST_SYNC_READ
        when ``fast``): while no servo answered it, this firmware does not answer that group read,
        so step down one scheme (fast -> sync -> single) for the rest of the bus's life and try the
        next. Returns (what the last group read got, the servos left to read one by one). What the
        unanswered read left behind (statuses, failures) is dropped with it."""
        while all(got.get(s) is None for s in sync):
            self._status_seen.clear()
            self._failure_seen.clear()
            self._plans.clear()
            ids = ", ".join(map(str, sync))
            if not fast:
                self._no_sync = True
                self._read_notes.append(f"no servo ({ids}) answered SYNC_READ (0x82): one READ per servo")
                return {}, sync
            self._no_fast, fast = True, False
            self._read_notes.append(f"no servo ({ids}) answered FAST_SYNC_READ (0x8A): plain SYNC_READ")
            self.stats.packets_sent += 1
            got = self._call(self._sync_read, reg, sync)
        return got, []

    def _read_once(
        self, plan: tuple[_Group, ...], ids: list[int], reasons: dict[int, str]
    ) -> dict[int, int | None]:
        """One try at reading ``plan``'s item from ``ids`` (those still pending): sync read per group
        where possible, else per servo. Returns {id: raw or None}; fills ``reasons`` for the failed."""
        out: dict[int, int | None] = {}
        pending = set(ids)
        for g in plan:
            if not pending.intersection(g.ids):
                continue
            sync = [s for s in g.sync if s in pending]
            single = [s for s in g.single if s in pending]
            if sync:
                self.stats.packets_sent += 1
                got = self._call(self._fast_sync_read if g.fast else self._sync_read, g.reg, sync)
                if self._probe:
                    self._probe = False
                    got, unanswered = self._probe_down(g.reg, sync, g.fast, got)
                    single = unanswered + single
                out.update(got)
            for sid in single:
                self.stats.packets_sent += 1
                out[sid] = self._call(self._read, sid, g.reg)
            for sid, dec in self._absorb_statuses().items():
                if dec.errors and sid in g.regs_by_id:
                    out[sid] = None
                    self._failure_seen[sid] = "servo refused the read: " + ", ".join(dec.errors)
        failure_seen = self._failure_seen
        for sid in ids:
            if out.get(sid) is None:
                out[sid] = None
                reasons[sid] = failure_seen.get(sid, "no reply")
        failure_seen.clear()
        return out

    def _sync_write_named(self, name: str, values: Mapping[int, int]) -> None:
        """Encode and send {id: value} of item ``name``: one sync-write packet per register group."""
        with self._lock:
            for g in self._plan(name, values):
                if g.uniform:
                    raw = dict(zip(g.ids, encode_all(g.reg, [values[sid] for sid in g.ids]), strict=True))
                else:
                    raw = {sid: encode_value(reg, values[sid]) for sid, reg in g.regs_by_id.items()}
                self.stats.packets_sent += 1
                self._call(self._sync_write, g.reg, raw)

    def _write_each(self, name: str, values: Mapping[int, int]) -> dict[int, str]:
        """Acknowledged single writes with retries; returns {id: why} for those that failed."""
        failed: dict[int, str] = {}
        with self._lock:
            self._settle_line()
            for sid, value in values.items():
                reg = self.servos[sid].reg(name)
                raw = encode_value(reg, value)
                for attempt in range(self.retries + 1):
                    if attempt:
                        self._retry_pause()
                        self.stats.retries += 1
                    self.stats.packets_sent += 1
                    acked = self._call(self._write, sid, reg, raw)
                    dec = self._absorb_statuses().get(sid)
                    why = self._failure_seen.pop(sid, "no reply")
                    if acked and dec is not None and dec.errors:
                        raise BusError(
                            f"servo {sid} refused {name}={value}: {', '.join(dec.errors)}", servo_id=sid
                        )
                    if acked:
                        break
                    self.stats.attempt_failures[sid] += 1
                    self._unsettled = True
                else:
                    failed[sid] = why
            self._failure_seen.clear()
        return failed

    # ------------------------------------------------------------------ backend hooks
    @abstractmethod
    def _open(self) -> None:
        """Open the port (raise ``PortError`` or ``OSError`` if it cannot be opened)."""

    @abstractmethod
    def _close(self) -> None:
        """Release the port; must work on a half-opened port."""

    @abstractmethod
    def _ping(self, servo_id: int) -> int | None:
        """Model number, or None if no answer."""

    @abstractmethod
    def _sync_write(self, reg: Register, raw: Mapping[int, int]) -> None:
        """One packet writing raw (unsigned, already encoded) values of ``reg`` to several servos."""

    @abstractmethod
    def _sync_read(self, reg: Register, ids: list[int]) -> dict[int, int | None]:
        """One request reading ``reg`` from ``ids``: {id: raw unsigned value, or None if it failed}."""

    def _fast_sync_read(self, reg: Register, ids: list[int]) -> dict[int, int | None]:
        """One FAST_SYNC_READ of ``reg`` from ``ids`` (one merged status): {id: raw or None}. Only
        called where ``has_fast_sync_read`` is True."""
        raise NotImplementedError(f"{type(self).__name__} has no FAST_SYNC_READ")

    @abstractmethod
    def _read(self, servo_id: int, reg: Register) -> int | None:
        """Read one raw value from one servo, or None."""

    @abstractmethod
    def _write(self, servo_id: int, reg: Register, raw: int) -> bool:
        """Write one raw value to one servo; True if the servo acknowledged it."""

    @abstractmethod
    def _drain(self) -> None:
        """Read and discard whatever is waiting in the receive buffer."""
