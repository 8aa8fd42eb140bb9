"""What the two SDK backends share about the serial port.

Both vendor SDKs open ``serial.Serial(port=name)``, which accepts only device paths. ``UrlPort`` is
a mixin for their ``PortHandler`` classes that instead opens the name with
``serial.serial_for_url`` -- so a device path, a pty path, ``loop://`` or ``spy://...`` all work --
locks it exclusively (a second program gets "busy", not garbled packets), counts the bytes written
and read, lets the bus fix the reply timeout, and drains the receive buffer in ``clearPort`` (the
Feetech SDK's ``clearPort`` only flushes output). ``port_error`` turns an OS error into one
``PortError`` line with a hint.

pyserial is imported only when a port is opened.
"""

from __future__ import annotations

import errno
import os
import select
import time
from collections.abc import Callable

from bridge.errors import PortError

__all__ = ["UrlPort", "collect_replies", "port_error"]

_HINTS = {
    errno.ENOENT: "is the adapter plugged in? (ls /dev/ttyUSB* /dev/ttyACM*)",
    errno.ENODEV: "is the adapter plugged in?",
    errno.ENXIO: "is the adapter plugged in?",
    errno.EACCES: "add your user to the dialout group (sudo usermod -aG dialout $USER, then log in again)",
    errno.EPERM: "add your user to the dialout group",
    errno.EBUSY: "another program is using it (another graspbridge, a servo tool, ModemManager?)",
    errno.EAGAIN: "another program has it open and locked (another graspbridge or a servo tool?)",
    errno.EIO: "was the adapter unplugged?",
}


def port_error(port: str, err: BaseException) -> PortError:
    """One clear ``PortError`` for a port that could not be opened or used: port, reason, hint."""
    code = getattr(err, "errno", None)
    if code is None and "exclusively lock" in str(err):
        code = errno.EAGAIN
    reason = os.strerror(code) if isinstance(code, int) else str(err)
    hint = _HINTS.get(code)
    perr = PortError(f"cannot use port {port}: {reason}" + (f" -- {hint}" if hint else ""))
    perr.errno = code
    perr.port = port
    return perr


_READ_CHUNK = 4096
_WAIT_S = 0.002  # longest single wait for input inside the SDK's receive loop (it re-checks its timer)


class UrlPort:
    """Mixin for an SDK ``PortHandler``: put it first in the bases (``class P(UrlPort, PortHandler)``).

    Attributes set by the bus: ``fixed_timeout_ms`` (None = the SDK's timeout) and the counters
    ``bytes_written`` / ``bytes_read``.
    """

    fixed_timeout_ms: float | None = None
    bytes_written: int = 0
    bytes_read: int = 0
    echo_seen: bool = False  # the bytes read after a packet began with that very packet
    _rx: bytes = b""  # received, not yet handed to the SDK
    _tx: bytes = b""  # the last packet written, until the bytes after it have been compared with it
    _probe: bytes = b""

    def setupPort(self, cflag_baud):  # noqa: N802 - SDK method name
        import serial

        if self.is_open:
            self.closePort()
        self.ser = serial.serial_for_url(
            self.port_name,
            baudrate=self.baudrate,
            bytesize=serial.EIGHTBITS,
            timeout=0,
            exclusive=True,
        )
        self.is_open = True
        self._rx = b""
        self.ser.reset_input_buffer()
        self.tx_time_per_byte = (1000.0 / self.baudrate) * 10.0
        return True

    def closePort(self):  # noqa: N802
        if self.ser is not None:
            self.ser.close()
        self.is_open = False

    def clearPort(self):  # noqa: N802 - called before every transmit: drop stale input
        self._rx = b""
        if self._waiting():  # with nothing waiting the flush would do nothing (and costs ~10-40 µs)
            self._flush_input()

    def _waiting(self) -> int:
        try:
            return self.ser.in_waiting
        except OSError:
            raise
        except Exception as err:  # termios.error / SerialException on a vanished tty
            code = err.args[0] if err.args and isinstance(err.args[0], int) else errno.EIO
            raise OSError(code, os.strerror(code)) from err

    def _flush_input(self) -> None:
        try:
            self.ser.reset_input_buffer()
        except OSError:
            raise
        except Exception as err:  # termios.error on a vanished tty is not an OSError
            code = err.args[0] if err.args and isinstance(err.args[0], int) else errno.EIO
            raise OSError(code, os.strerror(code)) from err

    def drain(self) -> int:
        """Discard everything waiting in the receive buffer; returns how many bytes were read."""
        if self.ser is None:
            return 0
        junk = len(self._rx)
        self._rx = b""
        self._flush_input()
        waiting = self.ser.in_waiting
        junk += len(self.ser.read(waiting)) if waiting else 0
        self.is_using = False
        return junk

    def writePort(self, packet):  # noqa: N802
        data = bytes(packet)
        n = self.ser.write(data)
        self.bytes_written += n or 0
        self._tx, self._probe = data, b""
        return n

    def _compare_echo(self, chunk: bytes) -> None:
        """A servo's status packet never equals the instruction packet it answers (its instruction
        or error byte and checksum differ): received bytes that begin with the packet just sent are
        that packet coming back."""
        self._probe += chunk
        tx = self._tx
        if len(self._probe) >= len(tx):
            self.echo_seen = self.echo_seen or self._probe.startswith(tx)
            self._tx = self._probe = b""
        elif not tx.startswith(self._probe):
            self._tx = self._probe = b""

    def readPort(self, length):  # noqa: N802
        # The SDKs ask for a few bytes at a time (header, then the rest) and poll; reading whatever
        # has arrived into a small buffer saves most of those system calls. The SDK still gets at
        # most ``length`` bytes per call, so its framing is unchanged.
        if len(self._rx) < length:
            chunk = self._read_available(length)
            if not chunk and self._await_input():
                chunk = self._read_available(length)
            self._rx += chunk
        data, self._rx = self._rx[:length], self._rx[length:]
        return data

    def _read_available(self, length: int) -> bytes:
        chunk = self.ser.read(max(length - len(self._rx), _READ_CHUNK))
        self.bytes_read += len(chunk)
        if self._tx and chunk:
            self._compare_echo(chunk)
        return chunk

    def _await_input(self) -> bool:
        """Block until a byte arrives, for at most ``_WAIT_S`` and never past the reply timer.

        The SDKs' receive loops spin on ``readPort`` until the reply timer runs out. Spinning keeps
        a core busy for every reply and holds Python's GIL, so any other thread of the program (a
        simulation, a logger, an emulator in the same process) gets it back only at the interpreter's
        forced switches, 5 ms apart -- each reply then waits in 5 ms steps for the thread that
        writes or serves it. Waiting in ``select`` releases the GIL and returns the moment a byte is
        readable, so no reply comes later than it would with the spin. Returns whether it waited (a
        port without a file descriptor, such as ``loop://``, is polled as the SDK does)."""
        left_s = (self.packet_timeout - self.getTimeSinceStart()) / 1000.0
        if left_s <= 0.0:
            return False
        try:
            fd = self.ser.fileno()
        except (AttributeError, NotImplementedError, OSError, ValueError):
            time.sleep(0)  # at least let another thread run
            return False
        try:
            readable, _, _ = select.select([fd], [], [], min(left_s, _WAIT_S))
        except (OSError, ValueError):
            return False  # a closed or vanished port: the read that follows reports it
        return bool(readable)

    def setPacketTimeout(self, packet_length):  # noqa: N802
        if self.fixed_timeout_ms is not None:
            return self.setPacketTimeoutMillis(self.fixed_timeout_ms)
        return super().setPacketTimeout(packet_length)


def collect_replies(
    rx: Callable[[], tuple[list[int], int]],
    ids: list[int],
    *,
    success: int,
    timeout: int,
    id_at: int,
    error_at: int,
    data_at: int,
    size: int,
    data_length: Callable[[list[int]], int],
) -> tuple[dict[int, tuple[int, bytes]], dict[int, str]]:
    """Read the status packets a sync read asked for, by the ID each one carries.

    ``rx()`` is the SDK's packet receiver: (packet bytes, result code); ``data_length(packet)`` is
    how many data bytes a status packet carries (from its LEN field). Unlike the SDKs' group
    readers, a missing or corrupt reply does not throw away the replies after it: every packet that
    arrives is kept for its ID until all answered or the reply timer ran out. A status whose data is
    not ``size`` bytes long answers some other request (a late reply) and is skipped.
    Returns ({id: (error byte, data)}, {id: why it is missing}).
    """
    got: dict[int, tuple[int, bytes]] = {}
    wanted = set(ids)
    corrupt = stray = 0
    for _ in range(2 * len(ids) + 2):  # every call ends with one packet, one corrupt chunk, or timeout
        if wanted <= got.keys():
            break
        packet, result = rx()
        if result == success:
            sid = packet[id_at]
            if sid not in wanted or sid in got or data_length(packet) not in (0, size):
                stray += 1  # 0 data bytes: an error status, which the bus decodes
                continue
            got[sid] = (packet[error_at], bytes(packet[data_at : data_at + size]))
        elif result == timeout:
            break
        else:
            corrupt += 1
    if corrupt:
        why = "no valid reply (a corrupt packet was seen)"
    elif stray:
        why = "no reply (a stray status packet was skipped)"
    else:
        why = "no reply (timeout)"
    return got, {sid: why for sid in ids if sid not in got}
