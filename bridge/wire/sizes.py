"""Bytes on the wire per transaction, and the cycle rate the wire allows (docs/protocols.md §5).

A control cycle = one sync write of N goals (L_w bytes each) + one read of N present values (L_r
bytes each): a sync read where the protocol has it, else one READ per servo (Dynamixel 1.0). The
line is 8N1 (10 bits a byte). Every status packet waits its servo's return delay time (RDT). Byte
stuffing (Protocol 2.0) adds one byte per FF FF FD in the data and is not counted here.

Checks: Protocol 2.0, L = 4: ``cycle_bytes = 28 + 21 N``; Feetech, L = 2: ``16 + 12 N``.

The drive's cycle reads more than the position: each servo's present block, position through load
in one byte range (``bridge.buses.present``), so ``drive_cycle_bytes`` = the sync write of the goals
+ one read of ``PRESENT_BLOCK_LENGTH`` bytes per servo. Checks: Protocol 2.0 (L = 10):
``28 + 27 N``; Feetech (L = 6): ``16 + 16 N``; Dynamixel 1.0 (L = 6, one READ per servo):
``8 + 23 N``. (Before, position and load were two sync reads: ``42 + 35 N`` and ``24 + 21 N``.)

How the present blocks are read (``READ_SCHEMES``): ``"fast"`` -- one FAST_SYNC_READ (Dynamixel 2.0
firmware that has it): the request ``14 + N`` and one merged status of ``8 + N (L + 4)`` bytes, after
ONE return delay; ``"sync"`` -- one SYNC_READ and N statuses, N return delays; ``"single"`` -- one
READ per servo (Dynamixel 1.0, a model without SYNC_READ such as the SCS0009), N return delays.
Checks, 25 servos, L = 10 (X series), goals 14 + 5 N = 139 bytes: fast 139 + (14 + 25) + (8 + 25·14)
= 536 bytes, sync 139 + 39 + 25·21 = 703, single 139 + 25·35 = 1,014 (``drive_cycle_bytes``).
"""

from __future__ import annotations

PROTOCOLS = ("dynamixel1", "dynamixel2", "feetech-sts", "feetech-scs")
BITS_PER_BYTE = 10  # start + 8 data + stop
# Bytes of the present block (position through load) of each protocol's usual models (X series
# 126..135, AX 36..41, STS/SCS 56..61; XL-320, a Protocol 2.0 servo, has 37..42: 6 bytes). The block of
# any one model is ``bridge.buses.present.present_block(model).length``; tests check both.
PRESENT_BLOCK_LENGTH = {"dynamixel2": 10, "dynamixel1": 6, "feetech-sts": 6, "feetech-scs": 6}
READ_SCHEMES = ("fast", "sync", "single")  # how a cycle's N present blocks are read


def _p2(protocol: str) -> bool:
    if protocol not in PROTOCOLS:
        raise ValueError(f"unknown protocol {protocol!r}; known: {', '.join(PROTOCOLS)}")
    return protocol == "dynamixel2"


def has_sync_read(protocol: str) -> bool:
    """Dynamixel 2.0 and Feetech have SYNC_READ; Dynamixel 1.0 does not."""
    _p2(protocol)
    return protocol != "dynamixel1"


def status_bytes(protocol: str, length: int) -> int:
    """One status packet carrying ``length`` data bytes."""
    return (11 if _p2(protocol) else 6) + length


def read_bytes(protocol: str, length: int) -> int:
    """One READ request and its status."""
    return (14 if _p2(protocol) else 8) + status_bytes(protocol, length)


def write_bytes(protocol: str, length: int, status: bool = True) -> int:
    """One WRITE of ``length`` bytes, plus its status when the status return level asks for it."""
    request = (12 if _p2(protocol) else 7) + length
    return request + (status_bytes(protocol, 0) if status else 0)


def sync_write_bytes(protocol: str, n: int, length: int) -> int:
    """SYNC_WRITE of ``length`` bytes to ``n`` servos (no reply)."""
    return (14 if _p2(protocol) else 8) + n * (1 + length)


def sync_read_bytes(protocol: str, n: int, length: int) -> int:
    """SYNC_READ request for ``n`` servos plus their ``n`` status packets."""
    if not has_sync_read(protocol):
        raise ValueError(f"{protocol} has no SYNC_READ")
    return (14 if _p2(protocol) else 8) + n + n * status_bytes(protocol, length)


def fast_sync_read_bytes(n: int, length: int) -> int:
    """Protocol 2.0 FAST_SYNC_READ request plus its one merged status (8 + N·(L+4))."""
    return 14 + n + 8 + n * (length + 4)


def cycle_bytes(
    protocol: str, n: int, write_length: int | None = None, read_length: int | None = None
) -> int:
    """Bytes of one cycle: sync write + sync read (or per-servo READs on Dynamixel 1.0).

    Lengths default to the goal/present position width: 4 on Protocol 2.0, 2 otherwise.
    """
    default = 4 if _p2(protocol) else 2
    lw = default if write_length is None else write_length
    lr = default if read_length is None else read_length
    read = sync_read_bytes(protocol, n, lr) if has_sync_read(protocol) else n * read_bytes(protocol, lr)
    return sync_write_bytes(protocol, n, lw) + read


def default_scheme(protocol: str) -> str:
    """The read scheme a protocol gets without model facts: sync where it has SYNC_READ, else single."""
    return "sync" if has_sync_read(protocol) else "single"


def read_cycle_bytes(protocol: str, n: int, length: int, scheme: str) -> int:
    """Bytes of reading ``length`` bytes from ``n`` servos by ``scheme`` (``READ_SCHEMES``)."""
    if scheme == "fast":
        if not _p2(protocol):
            raise ValueError(f"{protocol} has no FAST_SYNC_READ (a Dynamixel 2.0 instruction)")
        return fast_sync_read_bytes(n, length)
    if scheme == "sync":
        return sync_read_bytes(protocol, n, length)
    if scheme == "single":
        return n * read_bytes(protocol, length)
    raise ValueError(f"unknown read scheme {scheme!r}; known: {', '.join(READ_SCHEMES)}")


def return_delays(n: int, scheme: str) -> int:
    """Return delays a read of ``n`` servos waits: one for a fast sync read (one merged status; the
    servos' parts follow each other without a further delay), else one per status packet."""
    return 1 if scheme == "fast" and n else n


def drive_cycle_bytes(
    protocol: str, n: int, scheme: str | None = None, block_length: int | None = None
) -> int:
    """Bytes of one drive cycle: the sync write of the goals + one read of each servo's present block
    (``block_length`` bytes, default the protocol's usual ``PRESENT_BLOCK_LENGTH``) by ``scheme``
    (default: sync where the protocol has it, else one READ per servo)."""
    _p2(protocol)
    length = PRESENT_BLOCK_LENGTH[protocol] if block_length is None else block_length
    write = 4 if _p2(protocol) else 2
    return sync_write_bytes(protocol, n, write) + read_cycle_bytes(
        protocol, n, length, scheme or default_scheme(protocol)
    )


def drive_cycle_time_s(
    protocol: str,
    n: int,
    baud: int,
    return_delay_s: float = 0.0,
    scheme: str | None = None,
    block_length: int | None = None,
) -> float:
    """Wire-limited seconds of one drive cycle: bytes × byte time + its return delays."""
    scheme = scheme or default_scheme(protocol)
    wire = drive_cycle_bytes(protocol, n, scheme, block_length) * byte_time_s(baud)
    return wire + return_delays(n, scheme) * return_delay_s


def payload_bytes(n: int, write_length: int, read_length: int) -> int:
    """The data itself: the theoretical minimum of a cycle."""
    return n * (write_length + read_length)


def byte_time_s(baud: int) -> float:
    """Seconds one byte takes on the wire at ``baud``."""
    if baud <= 0:
        raise ValueError(f"baud {baud} must be positive")
    return BITS_PER_BYTE / baud


def cycle_time_s(
    protocol: str,
    n: int,
    baud: int,
    return_delay_s: float = 0.0,
    write_length: int | None = None,
    read_length: int | None = None,
) -> float:
    """Wire-limited seconds per cycle: bytes × byte time + one return delay per status packet."""
    return cycle_bytes(protocol, n, write_length, read_length) * byte_time_s(baud) + n * return_delay_s


def max_cycle_rate_hz(
    protocol: str,
    n: int,
    baud: int,
    return_delay_s: float = 0.0,
    write_length: int | None = None,
    read_length: int | None = None,
) -> float:
    """The highest cycle rate the wire allows (e.g. Protocol 2.0, N = 25, 1 Mbaud, RDT 0: ~181 Hz)."""
    return 1.0 / cycle_time_s(protocol, n, baud, return_delay_s, write_length, read_length)
