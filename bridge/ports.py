"""Serial ports: list them with their USB descriptions, find the one an adapter is on by unplugging it
(as LeRobot's ``lerobot-find-port`` does), and ping for servos at several bauds (``scan_bauds``).

Listing uses pyserial's ``serial.tools.list_ports.comports``; ``find_port`` takes the lister as an
argument, so its logic runs without hardware.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

from sim.infra.errors import ConfigError


@dataclass(frozen=True)
class PortInfo:
    """One serial port: its device path and what the USB descriptors say about it."""

    device: str
    description: str = ""
    hwid: str = ""  # e.g. "USB VID:PID=0403:6014 SER=FT1234 LOCATION=1-1:1.0"
    manufacturer: str = ""
    serial_number: str = ""

    def line(self) -> str:
        extra = " ".join(
            x for x in (self.description, f"[{self.hwid}]" if self.hwid else "") if x and x != "n/a"
        )
        return f"{self.device}  {extra}".rstrip()


def list_ports() -> list[PortInfo]:
    """The serial ports pyserial finds, sorted by device path."""
    from serial.tools import list_ports as lp

    out = [
        PortInfo(
            p.device,
            p.description or "",
            p.hwid or "",
            getattr(p, "manufacturer", None) or "",
            getattr(p, "serial_number", None) or "",
        )
        for p in lp.comports()
    ]
    return sorted(out, key=lambda p: p.device)


def find_port(
    lister: Callable[[], Sequence[PortInfo]],
    ask: Callable[[str], None],
    write: Callable[[str], None],
) -> PortInfo:
    """The port that goes away while the user unplugs the adapter. ``ask(prompt)`` blocks until the
    user has done it (Enter); ``write`` shows a line. ConfigError (exit 2) when no port, or more than
    one, disappeared."""
    before = {p.device: p for p in lister()}
    if not before:
        raise ConfigError("no serial ports found: plug the adapter in first", where="ports --find")
    write("Serial ports now: " + ", ".join(before))
    ask("Unplug the servo adapter's USB cable, then press Enter.")
    after = {p.device for p in lister()}
    gone = [p for d, p in before.items() if d not in after]
    if not gone:
        raise ConfigError(
            "no port went away: was the adapter unplugged? (plug it back in and try again)",
            where="ports --find",
        )
    if len(gone) > 1:
        raise ConfigError(
            f"{len(gone)} ports went away ({', '.join(p.device for p in gone)}): "
            "unplug only the servo adapter",
            where="ports --find",
        )
    write(f"The adapter is on {gone[0].line()}. Plug it back in.")
    return gone[0]


@dataclass(frozen=True)
class Found:
    """A servo that answered a ping: the baud it answered at, its ID and model number (and name)."""

    baud: int
    id: int
    model_number: int
    model: str | None


def scan_bauds(
    protocol: str,
    port: str,
    bauds: Iterable[int],
    ids: Sequence[int] | None,
    *,
    progress: Callable[[int, int], None] | None = None,
) -> list[Found]:
    """Ping ``ids`` at each baud (default: every ID, with one broadcast PING where the protocol has it);
    every servo that answers."""
    from .buses.registry import create_bus

    bauds = list(bauds)
    found: list[Found] = []
    from .servo_models import model_by_number

    for k, baud in enumerate(bauds, 1):
        bus = create_bus(protocol, port, baud, {})
        with bus:
            every = bus.broadcast_ping() if ids is None else None  # one wait for all IDs, where it can
            if every is not None:
                for sid, number in every.items():
                    model = model_by_number(protocol, number)
                    found.append(Found(baud, sid, number, model.name if model else None))
            else:
                tried = list(ids) if ids is not None else list(bus.id_range)
                for sid, number, name in bus.scan(tried):
                    found.append(Found(baud, sid, number, name))
        if progress is not None:
            progress(k, len(bauds))
    return found


__all__ = ["Found", "PortInfo", "find_port", "list_ports", "scan_bauds"]
