"""A servo bus on a pseudo-terminal: a thread answers the real protocol as the emulated servos.

Usage (a library first)::

    specs = [EmulatedServoSpec(i, "xl330-m288") for i in range(1, 6)]
    with Emulator(specs, "dynamixel2") as emu:          # start() opens the pty
        port = emu.port                                  # e.g. /dev/pts/5: give it to the SDK
        ...
        emu.servo(1).goal_writes, emu.violations, emu.counters

The emulator keeps its own slave fd open (docs/protocols.md §4: when every slave fd closes, as during the
SDK's close-and-reopen in ``setBaudRate``, reads on the master fail with EIO) and makes the slave raw.
One emulator is one bus (one protocol). Each instruction packet is handled in arrival order and its
replies are written before the next packet is read, so replies go out in request order.

``wire_timing=True``: every packet takes ``bytes × 10 / baud`` seconds on a simulated half-duplex
line (the baud the client set, read with ``termios.tcgetattr(slave)[4]``), and every status packet
waits its servo's Return Delay Time (register × 2 µs) after the line is free. Each status packet is
written when its last byte would have arrived. Run the emulator in its own process
(``graspbridge emulate --wire-timing``) when measuring: in one process it shares the GIL with the
client.
"""

from __future__ import annotations

import os
import select
import termios
import threading
import time
import tty
from collections.abc import Callable, Sequence
from dataclasses import replace

from sim.infra.errors import ConfigError

from ..errors import BridgeError
from ..servo_models import MODELS
from ..wire import codec_for
from ..wire.packets import BadPacket, Instruction
from .faults import FaultEvent, FaultInjector, FaultSpec, parse_faults
from .firmware import FIRMWARE, Reply
from .models import RULES
from .servo import HISTORY, EmulatedServo, GoalWrite
from .spec import EmulatedServoSpec
from .timing import baud_of, sleep_until, speed_constant

SILENCE_S = 0.02  # a partial packet followed by this much silence is dropped, as a servo's parser does
COUNTERS = (
    "packets",  # instruction packets received
    "bad_packets",  # packets that failed their CRC/checksum
    "skipped_bytes",  # garbage dropped while looking for a header
    "bytes_in",
    "bytes_out",
    "replies",  # status packets sent (late and corrupted ones included)
    "dropped",
    "corrupted",
    "late",
    "overflow",  # reply bytes that could not be written (nobody reading the port)
)


class EmulatorConfigError(BridgeError, ConfigError):
    """The servos given to an emulator are wrong (unknown model, duplicate ID, model on the wrong bus...)."""

    def __init__(self, message: str, *, key: str | None = None, where: str | None = None):
        ConfigError.__init__(self, message, key=key, where=where)


def _validate(servos: Sequence[EmulatedServoSpec], protocol: str, faults: FaultSpec, baud: int) -> None:
    problems: list[str] = []
    if protocol not in RULES:
        raise EmulatorConfigError(f"unknown protocol {protocol!r}; the emulator speaks: {', '.join(RULES)}")
    seen: set[int] = set()
    for i, s in enumerate(servos):
        where = f"servo {s.id}" if isinstance(s.id, int) else f"servos[{i}]"
        if not isinstance(s.id, int) or not 0 <= s.id <= 252:
            problems.append(f"{where}: id {s.id!r} is not 0..252")
        elif s.id in seen:
            problems.append(f"{where}: duplicate id {s.id}")
        seen.add(s.id)
        model = s.model or MODELS.get(str(s.model_name).lower())
        if model is None:
            problems.append(f"{where}: unknown model {s.model_name!r}; known: {', '.join(MODELS)}")
            continue
        if model.protocol != protocol:
            problems.append(f"{where}: model {model.name} speaks {model.protocol}, not {protocol}")
        if model.model_number is None and "model_number" not in s.registers:
            problems.append(
                f"{where}: no public source gives the model number of a {model.name}; "
                "give the one to emulate as registers={'model_number': N}"
            )
        lo, hi = model.tick_range
        for name, pair in (("limits", s.limits), ("register_limits", s.register_limits)):
            if pair is not None and not (len(pair) == 2 and lo <= pair[0] <= pair[1] <= hi):
                problems.append(f"{where}: {name} {pair!r} are not an increasing pair within {lo}..{hi}")
        if s.initial_position is not None and not lo <= s.initial_position <= hi:
            problems.append(f"{where}: initial_position {s.initial_position} is outside {lo}..{hi}")
        for name in s.registers:
            if not model.has(name):
                problems.append(f"{where}: model {model.name} has no register {name!r}")
        if s.speed is not None and not s.speed > 0:
            problems.append(f"{where}: speed {s.speed} must be positive (ticks/s)")
        if model.baud_rates and baud not in model.baud_rates.values() and "baud_rate" not in s.registers:
            rates = ", ".join(str(b) for b in sorted(model.baud_rates.values()))
            problems.append(f"{where}: a {model.name} cannot run at {baud} baud; its firmware takes: {rates}")
    for e in faults.events:
        if e.servo_id is not None and e.servo_id not in seen:
            problems.append(f"--faults: {e}: no servo with ID {e.servo_id} on this bus")
    if not servos:
        problems.append("no servos to emulate")
    if problems:
        raise EmulatorConfigError("\n".join(problems))


def _at_baud(spec: EmulatedServoSpec, baud: int) -> EmulatedServoSpec:
    """The spec with its Baud Rate register set to the emulator's line speed (unless it gives one): the
    servos of an emulated bus have been set to that bus's baud, as a real hand's have."""
    model = spec.model or MODELS[str(spec.model_name).lower()]
    code = model.baud_code(baud)
    if code is None or "baud_rate" in spec.registers or not model.has("baud_rate"):
        return spec
    return replace(spec, registers={**spec.registers, "baud_rate": code})


class Emulator:
    """Emulated servos answering on a pty. See the module docstring.

    - ``servos``: one :class:`EmulatedServoSpec` each; every model must speak ``protocol``.
    - ``protocol``: ``dynamixel1``, ``dynamixel2``, ``feetech-sts`` or ``feetech-scs``.
    - ``faults``: a :class:`FaultSpec` or its text (``faults.py``); None for none.
    - ``wire_timing``: take each packet's wire time and each servo's return delay (real clock).
    - ``baud``: the pty's initial speed, and the speed assumed when the client's cannot be read.
    - ``clock``: the monotonic clock that moves the servos and times ``dead=ID@Ts`` faults (tests
      pass a fake one for exact motion).
    - ``history``: writes and goals each servo remembers (violations are all kept).

    Raises :class:`EmulatorConfigError` listing every problem with the servos or the fault events.
    """

    def __init__(
        self,
        servos: Sequence[EmulatedServoSpec],
        protocol: str,
        *,
        faults: FaultSpec | str | None = None,
        wire_timing: bool = False,
        baud: int = 1_000_000,
        clock: Callable[[], float] = time.monotonic,
        history: int = HISTORY,
    ):
        spec = faults if isinstance(faults, FaultSpec) else parse_faults(faults)
        _validate(servos, protocol, spec, int(baud))
        self.protocol = protocol
        self.rules = RULES[protocol]
        self.wire_timing = wire_timing
        self.baud = int(baud)
        self.faults = spec
        self._clock = clock
        self._lock = threading.RLock()
        self._servos: dict[int, EmulatedServo] = {
            s.id: EmulatedServo(_at_baud(s, self.baud), self.rules, self._lock, clock, history)
            for s in sorted(servos, key=lambda s: s.id)
        }
        self._moves: list[tuple[EmulatedServo, int, int]] = []
        for servo in self._servos.values():
            servo.moved = self._readdress
        self._firmware = FIRMWARE[protocol](self.rules, self._servos)
        self._codec = codec_for(protocol)
        self._injector = FaultInjector(spec)
        self.counters: dict[str, int] = dict.fromkeys(COUNTERS, 0)
        self.error: BaseException | None = None  # what stopped the thread, if it was not stop()
        self.vanished = False
        self._processed = threading.Condition(self._lock)
        self._master = self._slave = -1
        self._wake_r = self._wake_w = -1
        self._thread: threading.Thread | None = None
        self._stopping = False
        self._vanish_requested = False
        self._t0 = clock()
        self._bus_free = 0.0
        self.port: str | None = None

    @classmethod
    def from_hand(cls, hand, bus: str | None = None, **kwargs) -> Emulator:
        """The emulator of one bus of a ``bridge.handfile.Hand`` (``bus`` may be omitted when the hand
        has one). Safe limits come from each servo's calibration range; ``baud`` from the bus unless
        given. Other keyword arguments go to the constructor."""
        from .hand import bus_protocol, specs_for_bus

        bus = hand.bus_name(bus)  # HandFileError for an unknown or ambiguous bus
        kwargs.setdefault("baud", hand.buses[bus].baud)
        return cls(specs_for_bus(hand, bus), bus_protocol(hand, bus), **kwargs)

    # --- lifecycle ---------------------------------------------------------------------------------

    def start(self) -> str:
        """Open the pty and start answering; returns the slave's path (e.g. ``/dev/pts/5``)."""
        if self._thread is not None:
            raise RuntimeError("emulator already started")
        master, slave = os.openpty()
        try:
            tty.setraw(slave)
            speed = speed_constant(self.baud)
            if speed is not None:
                attrs = termios.tcgetattr(slave)
                attrs[4] = attrs[5] = speed
                termios.tcsetattr(slave, termios.TCSANOW, attrs)
            os.set_blocking(master, False)
            path = os.ttyname(slave)
            self._wake_r, self._wake_w = os.pipe()
        except BaseException:
            os.close(master)
            os.close(slave)
            raise
        self._master, self._slave = master, slave
        self.port = path
        self._t0 = self._clock()
        self._thread = threading.Thread(target=self._run, name=f"servo emulator {path}", daemon=True)
        self._thread.start()
        return path

    def stop(self) -> None:
        """Stop answering and close the pty. Safe to call twice, and after the port vanished."""
        thread = self._thread
        if thread is not None and thread.is_alive():
            self._stopping = True
            self._wake()
            thread.join(timeout=5.0)
        self._close_fds("_master", "_slave", "_wake_r", "_wake_w")

    def __enter__(self) -> Emulator:
        if self._thread is None:
            self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def join(self, timeout: float | None = None) -> None:
        """Wait for the thread to end (after a vanish fault, or stop())."""
        if self._thread is not None:
            self._thread.join(timeout)

    def _wake(self) -> None:
        if self._wake_w >= 0:
            try:
                os.write(self._wake_w, b"x")
            except OSError:
                pass

    # --- inspection and test hooks ------------------------------------------------------------------

    @property
    def client_baud(self) -> int:
        """The baud the client set on the pty (``self.baud`` before anyone set one or after a vanish)."""
        return baud_of(self._slave, self.baud) if self._slave >= 0 else self.baud

    @property
    def ids(self) -> list[int]:
        return list(self._servos)

    def servo(self, servo_id: int) -> EmulatedServo:
        """The emulated servo with that ID (KeyError lists the IDs on this bus)."""
        try:
            return self._servos[servo_id]
        except KeyError:
            raise KeyError(f"no servo {servo_id} on this emulated bus; IDs: {self.ids}") from None

    @property
    def servos(self) -> list[EmulatedServo]:
        return list(self._servos.values())

    @property
    def violations(self) -> list[tuple[int, GoalWrite]]:
        """(servo ID, goal) for every goal received outside that servo's safe limits."""
        return [(s.id, g) for s in self._servos.values() for g in s.violations]

    def set_load(self, servo_id: int, value: int) -> None:
        self.servo(servo_id).set_load(value)

    def block_at(
        self, servo_id: int, tick: int, load: int | None = None, direction: int | None = None
    ) -> None:
        """An obstacle: the servo stops at ``tick`` and reports ``load`` while pushing (see EmulatedServo)."""
        self.servo(servo_id).block_at(tick, load, direction)

    def clear_block(self, servo_id: int) -> None:
        self.servo(servo_id).clear_block()

    def set_position(self, servo_id: int, ticks: float) -> None:
        self.servo(servo_id).set_position(ticks)

    def trigger(self, servo_id: int, kind: str) -> None:
        """A hardware fault now: ``overload``, ``overheat`` or ``voltage``."""
        self.servo(servo_id).trigger(kind)

    def clear_fault(self, servo_id: int) -> None:
        self.servo(servo_id).clear_fault()

    def kill(self, servo_id: int, dead: bool = True) -> None:
        """The servo stops answering (and obeying); ``dead=False`` brings it back."""
        with self._lock:
            self.servo(servo_id).dead = dead

    def vanish(self) -> None:
        """The port goes away: the emulator closes the pty and its thread ends."""
        self._vanish_requested = True
        self._wake()
        self.join(5.0)

    def wait_until(self, predicate: Callable[[], bool], timeout: float = 2.0) -> bool:
        """Wait (up to ``timeout`` s) until ``predicate()`` holds, re-checking after each packet handled.

        Useful after a sync write, which gets no reply:
        ``emu.wait_until(lambda: emu.counters["packets"] >= n)``.
        """
        deadline = time.monotonic() + timeout
        with self._processed:
            while not predicate():
                left = deadline - time.monotonic()
                if left <= 0 or not self.running:
                    return bool(predicate())
                self._processed.wait(min(left, 0.05))
        return True

    # --- the thread ---------------------------------------------------------------------------------

    def _run(self) -> None:
        parser = self._codec.StreamParser("instruction")
        try:
            while not self._stopping:
                timeout = SILENCE_S if parser.pending else 0.5
                next_t = self._injector.next_time()
                if next_t is not None:
                    timeout = max(0.0, min(timeout, self._t0 + next_t - self._clock()))
                readable, _, _ = select.select([self._master, self._wake_r], [], [], timeout)
                if self._wake_r in readable:
                    os.read(self._wake_r, 64)
                if self._stopping:
                    break
                if self._vanish_requested:
                    self._do_vanish()
                    break
                now = self._clock()
                real = time.monotonic()  # wire timing runs on the real clock, whatever moves the servos
                self._apply(self._injector.due(self.counters["packets"], now - self._t0))
                if self.vanished:
                    break
                if self._master not in readable:
                    if parser.pending:
                        parser.clear()
                    continue
                try:
                    data = os.read(self._master, 65536)
                except BlockingIOError:
                    continue
                except OSError:  # EIO: no slave open; cannot happen while we hold ours
                    time.sleep(0.01)
                    continue
                self.counters["bytes_in"] += len(data)
                for packet in parser.feed(data):
                    if isinstance(packet, BadPacket):
                        self.counters["bad_packets"] += 1
                        continue
                    self._serve(packet, now, real)
                    if self.vanished:
                        break
                self.counters["skipped_bytes"] = parser.skipped
                with self._processed:
                    self._processed.notify_all()
                if self.vanished:
                    break
        except BaseException as err:  # pragma: no cover - a bug; keep it for the test to see
            self.error = err
        finally:
            with self._processed:
                self._processed.notify_all()

    def _readdress(self, servo: EmulatedServo, old: int, new: int) -> None:
        """A write changed a servo's ID register (called by the servo, under the lock): it answers at
        ``new`` once the replies to this packet are out (``_serve``)."""
        self._moves.append((servo, old, new))

    def _apply_moves(self) -> None:
        """Re-address the servos whose ID register was written, as firmware does. Two servos on one ID
        (which a real bus allows, and which garbles every reply to it) are not modelled: the servo
        moving onto a taken ID keeps answering at its old one."""
        moves, self._moves = self._moves, []
        for servo, old, new in moves:
            if self._servos.get(old) is servo and new not in self._servos:
                servo.id = new
                del self._servos[old]
                self._servos[new] = servo
        if moves:
            ordered = dict(sorted(self._servos.items()))
            self._servos.clear()
            self._servos.update(ordered)  # the same dict: the firmware holds it

    def _apply(self, events: list[FaultEvent]) -> None:
        for e in events:
            if e.kind == "vanish":
                self._do_vanish()
                return
            with self._lock:
                servo = self._servos[e.servo_id]  # validated at construction
                if e.kind == "dead":
                    servo.dead = True
                elif e.kind == "heat":
                    servo.heat()
                else:
                    servo.trigger(e.kind)

    def _do_vanish(self) -> None:
        self._close_fds("_master", "_slave")
        self.vanished = True

    def _close_fds(self, *names: str) -> None:
        """Close the file descriptors held in these attributes (once: each is set to -1)."""
        for name in names:
            fd = getattr(self, name)
            if fd >= 0:
                try:
                    os.close(fd)
                except OSError:
                    pass
                setattr(self, name, -1)

    def _serve(self, packet: Instruction, arrival: float, real_arrival: float) -> None:
        self.counters["packets"] += 1
        number = self.counters["packets"]
        self._apply(self._injector.due(number, arrival - self._t0))
        if self.vanished:
            return
        byte_s = 0.0
        now = arrival
        if self.wire_timing:
            byte_s = 10.0 / baud_of(self._slave, self.baud)
            end = max(real_arrival, self._bus_free) + self._codec.instruction_size(packet) * byte_s
            self._bus_free = end
            if self._clock is time.monotonic:
                now = end  # the servo acts when the last byte is in
        with self._lock:
            self._firmware.line_baud = baud_of(self._slave, self.baud)
            replies = self._firmware.handle(packet, now)
            if self._moves:
                self._apply_moves()
        if replies:
            self._send(replies, number, byte_s)

    def _send(self, replies: list[Reply], number: int, byte_s: float) -> None:
        batch: list[bytes] = []
        for reply in replies:
            fate = self._injector.reply_fate(number)
            counters = reply.servo.counters
            if fate == "drop":
                self.counters["dropped"] += 1
                counters["dropped"] += 1
                continue
            pkt = reply.packet
            if fate == "corrupt":
                pkt = pkt[:-1] + bytes((pkt[-1] ^ 0xFF,))
                self.counters["corrupted"] += 1
                counters["corrupted"] += 1
            if fate == "late":
                self._write(b"".join(batch))
                batch.clear()
                self.counters["late"] += 1
                counters["late"] += 1
                time.sleep(self.faults.late_s)
                self._bus_free = max(self._bus_free, time.monotonic())
            self.counters["replies"] += 1
            counters["replies"] += 1
            if self.wire_timing:
                with self._lock:
                    delay = reply.servo.return_delay_s()
                end = self._bus_free + delay + len(pkt) * byte_s
                sleep_until(end)
                self._bus_free = end
                self._write(pkt)
            else:
                batch.append(pkt)
        if batch:
            self._write(b"".join(batch))

    def _write(self, data: bytes) -> None:
        view = memoryview(data)
        while view:
            try:
                n = os.write(self._master, view)
            except BlockingIOError:
                _, writable, _ = select.select([], [self._master], [], 1.0)
                if not writable:
                    self.counters["overflow"] += len(view)
                    return
                continue
            except OSError:
                self.counters["overflow"] += len(view)
                return
            self.counters["bytes_out"] += n
            view = view[n:]
