"""Time on a simulated wire: precise sleeps and the baud rate a client set on a pty."""

from __future__ import annotations

import termios
import time

SPIN_S = 150e-6  # the last part of a sleep is a yielding busy-wait (time.sleep overshoots ~50-100 µs)

# termios speed constant (B1000000 ...) -> bits per second
_SPEEDS: dict[int, int] = {
    getattr(termios, name): int(name[1:])
    for name in dir(termios)
    if name.startswith("B") and name[1:].isdigit() and int(name[1:]) > 0
}


def baud_of(fd: int, default: int) -> int:
    """The input speed set on the tty ``fd`` (e.g. by pyserial on the other end), or ``default``."""
    try:
        speed = termios.tcgetattr(fd)[4]
    except (termios.error, OSError):
        return default
    return _SPEEDS.get(speed, default)


def speed_constant(baud: int) -> int | None:
    """The termios constant for ``baud``, or None when the platform has none."""
    return getattr(termios, f"B{baud}", None)


def sleep_until(deadline: float, clock=time.monotonic) -> None:
    """Sleep until ``clock() >= deadline``: a normal sleep, then a short busy-wait that yields."""
    while True:
        remaining = deadline - clock()
        if remaining <= 0:
            return
        if remaining > SPIN_S:
            time.sleep(remaining - SPIN_S)
        else:
            time.sleep(0)  # lets other threads run without giving up the CPU slice for long
