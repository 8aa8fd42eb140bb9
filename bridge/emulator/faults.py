"""Fault injection for the emulator: the ``--faults`` spec, parsed into data, and the seeded chooser.

Syntax: comma-separated items, whitespace ignored::

    drop=0.01          drop each reply with probability 0.01 (the SDK sees COMM_RX_TIMEOUT)
    corrupt=0.01       send each reply with a wrong CRC/checksum with that probability (COMM_RX_CORRUPT)
    late=0.01          send each reply late (after ``late_ms``, past the SDK's ~34 ms timeout)
    late_ms=60         how late a late reply is, in ms (default 60)
    seed=1             seed of the random draws (default 0), so a run is reproducible
    drop@N             drop the replies to the Nth instruction packet the emulator receives (1-based)
    corrupt@N, late@N  the same for corrupt and late
    dead=ID@N          servo ID stops answering (and obeying) from packet N on
    dead=ID@Ts         ... from T seconds after start (e.g. dead=3@2.5s)
    overload=ID@N      servo ID reports overload from packet N: P2 Hardware Error Status bit 5 and the
                       Alert bit, torque off if Shutdown has the bit; P1/Feetech status bit 0x20, torque off
    overheat=ID@N      the same with overheating (P2 bit 2, P1/Feetech 0x04; temperature reads 85 °C)
    voltage=ID@N       the same with input voltage (P2 bit 0, P1/Feetech 0x01)
    heat=ID@N          servo ID starts to heat up from packet N (or T s): its present temperature rises
                       by HEAT_RATE_C_S (°C/s, servo.py; hours of a stalled servo made seconds) until the
                       firmware's own limit, where it reports overheating as overheat= does
    vanish@N, vanish@Ts  the port goes away: the emulator closes the pty

Packets are counted over the whole bus, every instruction packet (sync writes included). Rates apply
to each status packet independently (one draw per reply, in order), so a seed reproduces a run
exactly when the traffic is the same. drop + corrupt + late must not exceed 1.
"""

from __future__ import annotations

import random
import re
from dataclasses import dataclass, field
from typing import Literal

from sim.infra.errors import ConfigError

from ..errors import BridgeError

RATE_KINDS = ("drop", "corrupt", "late")
SERVO_KINDS = ("dead", "overload", "overheat", "voltage", "heat")
Fate = Literal["ok", "drop", "corrupt", "late"]


class FaultSpecError(BridgeError, ConfigError):
    """A ``--faults`` spec is wrong; names the item and what is wrong with it."""

    def __init__(self, message: str, *, key: str | None = None, where: str | None = "--faults"):
        ConfigError.__init__(self, message, key=key, where=where)


@dataclass(frozen=True)
class FaultEvent:
    """One fault at a given packet (1-based) or time (s after start); ``servo_id`` for servo faults."""

    kind: str
    servo_id: int | None = None
    packet: int | None = None
    time_s: float | None = None

    def __str__(self) -> str:
        when = f"{self.packet}" if self.packet is not None else f"{self.time_s:g}s"
        head = f"{self.kind}={self.servo_id}" if self.servo_id is not None else self.kind
        return f"{head}@{when}"


@dataclass(frozen=True)
class FaultSpec:
    """Parsed fault spec. ``str(spec)`` gives the canonical text, which parses back to the same spec."""

    drop: float = 0.0
    corrupt: float = 0.0
    late: float = 0.0
    late_s: float = 0.060
    seed: int = 0
    events: tuple[FaultEvent, ...] = field(default=())

    def __str__(self) -> str:
        parts = [f"{k}={getattr(self, k):g}" for k in RATE_KINDS if getattr(self, k)]
        if self.late_s != 0.060:
            parts.append(f"late_ms={self.late_s * 1000:g}")
        if self.seed:
            parts.append(f"seed={self.seed}")
        parts += [str(e) for e in self.events]
        return ",".join(parts)

    @property
    def empty(self) -> bool:
        return not (self.drop or self.corrupt or self.late or self.events)


_WHEN = re.compile(r"^(?:(\d+)|(\d+(?:\.\d*)?|\.\d+)s)$")


def _when(text: str, item: str) -> tuple[int | None, float | None]:
    m = _WHEN.match(text)
    if not m:
        raise FaultSpecError(f"{text!r} is neither a packet number (500) nor seconds (2.5s)", key=item)
    if m.group(1) is not None:
        n = int(m.group(1))
        if n < 1:
            raise FaultSpecError("packets are counted from 1", key=item)
        return n, None
    return None, float(m.group(2))


def _number(text: str, item: str, kind: type = float) -> float:
    try:
        return kind(text)
    except ValueError:
        raise FaultSpecError(f"{text!r} is not a number", key=item) from None


def parse_faults(text: str | None) -> FaultSpec:
    """Parse a fault spec (see the module docstring); ``None`` or "" gives no faults."""
    if not text or not text.strip():
        return FaultSpec()
    values: dict[str, float] = {}
    events: list[FaultEvent] = []
    for raw in text.split(","):
        item = raw.strip().replace(" ", "")
        if not item:
            raise FaultSpecError("empty item (two commas in a row?)", key=text.strip())
        if "=" in item and "@" not in item.split("=", 1)[0]:
            name, value = item.split("=", 1)
            if name in RATE_KINDS:
                rate = _number(value, item)
                if not 0.0 <= rate <= 1.0:
                    raise FaultSpecError(f"rate {rate:g} is not within 0..1", key=item)
                values[name] = rate
            elif name == "late_ms":
                ms = _number(value, item)
                if ms <= 0:
                    raise FaultSpecError(f"{ms:g} ms must be positive", key=item)
                values["late_s"] = ms / 1000.0
            elif name == "seed":
                values["seed"] = int(_number(value, item, int))
            elif name in SERVO_KINDS:
                sid, sep, when = value.partition("@")
                if not sep:
                    raise FaultSpecError(f"{name} needs ID@WHEN, e.g. {name}=3@500 or 3@2.5s", key=item)
                servo_id = int(_number(sid, item, int))
                if not 0 <= servo_id <= 252:
                    raise FaultSpecError(f"servo ID {servo_id} is not 0..252", key=item)
                packet, t = _when(when, item)
                events.append(FaultEvent(name, servo_id, packet, t))
            else:
                raise FaultSpecError(f"unknown fault {name!r}; known: {_known()}", key=item)
        elif "@" in item:
            name, _, when = item.partition("@")
            if name not in (*RATE_KINDS, "vanish"):
                hint = f" (write {name}=ID@WHEN)" if name in SERVO_KINDS else ""
                raise FaultSpecError(f"unknown fault {name!r}{hint}; known: {_known()}", key=item)
            packet, t = _when(when, item)
            if name != "vanish" and packet is None:
                raise FaultSpecError(f"{name}@ takes a packet number, not a time", key=item)
            events.append(FaultEvent(name, None, packet, t))
        else:
            raise FaultSpecError(f"expected NAME=VALUE or NAME@WHEN; known: {_known()}", key=item)
    spec = FaultSpec(
        drop=values.get("drop", 0.0),
        corrupt=values.get("corrupt", 0.0),
        late=values.get("late", 0.0),
        late_s=values.get("late_s", 0.060),
        seed=int(values.get("seed", 0)),
        events=tuple(events),
    )
    if spec.drop + spec.corrupt + spec.late > 1.0:
        raise FaultSpecError(f"drop + corrupt + late = {spec.drop + spec.corrupt + spec.late:g} exceeds 1")
    return spec


def _known() -> str:
    return (
        "drop, corrupt, late (=RATE or @N), late_ms, seed, "
        "dead/overload/overheat/voltage (=ID@WHEN), vanish@WHEN"
    )


class FaultInjector:
    """Runtime state of a FaultSpec: decides the fate of each reply with a seeded RNG."""

    def __init__(self, spec: FaultSpec):
        self.spec = spec
        self._rng = random.Random(spec.seed)
        self._packet_fates = {e.packet: e.kind for e in spec.events if e.kind in RATE_KINDS}
        self._pending = [e for e in spec.events if e.kind not in RATE_KINDS]
        self._threshold = (spec.drop, spec.drop + spec.corrupt, spec.drop + spec.corrupt + spec.late)

    def reply_fate(self, packet: int) -> Fate:
        """What happens to one reply to instruction packet number ``packet``."""
        forced = self._packet_fates.get(packet)
        if forced is not None:
            return forced  # type: ignore[return-value]
        if self._threshold[2] <= 0.0:
            return "ok"
        r = self._rng.random()
        if r < self._threshold[0]:
            return "drop"
        if r < self._threshold[1]:
            return "corrupt"
        if r < self._threshold[2]:
            return "late"
        return "ok"

    def due(self, packet: int, elapsed_s: float) -> list[FaultEvent]:
        """Servo and port events whose packet or time has come (each returned once)."""
        due = [e for e in self._pending if _is_due(e, packet, elapsed_s)]
        if due:
            self._pending = [e for e in self._pending if e not in due]
        return due

    def next_time(self) -> float | None:
        """The earliest time-based event still pending (s after start), or None."""
        times = [e.time_s for e in self._pending if e.time_s is not None]
        return min(times) if times else None


def _is_due(e: FaultEvent, packet: int, elapsed_s: float) -> bool:
    if e.packet is not None:
        return packet >= e.packet
    return e.time_s is not None and elapsed_s >= e.time_s
