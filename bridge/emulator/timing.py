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


# Linux ``struct termios2`` (asm-generic/termbits.h): four tcflag_t, c_line, c_cc[19], then c_ispeed and
# c_ospeed. pyserial sets a speed with no B constant (128000, 250000, ...) through TCSETS2 with the
# BOTHER flag in c_cflag, which tcgetattr cannot show; TCGETS2 reads it back.
_TCGETS2 = 0x802C542A
_BOTHER = 0o010000
_CBAUD = 0o010017


def _custom_speed(fd: int) -> int | None:
    """The speed pyserial set with TCSETS2/BOTHER on ``fd``, or None (not Linux, or a B constant)."""
    import fcntl
    import struct
    import sys

    if not sys.platform.startswith("linux"):
        return None
    try:
        raw = fcntl.ioctl(fd, _TCGETS2, bytes(44))
    except OSError:
        return None
    cflag = struct.unpack_from("I", raw, 8)[0]
    if cflag & _CBAUD != _BOTHER:
        return None
    return struct.unpack_from("I", raw, 36)[0] or None


def baud_of(fd: int, default: int) -> int:
    """The input speed set on the tty ``fd`` (e.g. by pyserial on the other end), or ``default``."""
    try:
        speed = termios.tcgetattr(fd)[4]
    except (termios.error, OSError):
        return default
    if speed in _SPEEDS:
        return _SPEEDS[speed]
    return _custom_speed(fd) or default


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
