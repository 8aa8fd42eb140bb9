"""Bytes per transaction and wire-limited rates against the formulas of docs/protocols.md §5."""

from __future__ import annotations

import pytest

from bridge.wire import sizes


@pytest.mark.parametrize("n", [1, 5, 16, 25])
def test_cycle_bytes_formulas(n):
    assert sizes.cycle_bytes("dynamixel2", n) == 28 + 21 * n
    assert sizes.cycle_bytes("feetech-sts", n) == 16 + 12 * n
    assert sizes.cycle_bytes("feetech-scs", n) == 16 + 12 * n


@pytest.mark.parametrize(
    ("n", "dxl", "fast", "per_servo", "feetech", "feetech_per_servo", "ax"),
    [
        (5, 133, 106, 280, 76, 155, 103),
        (16, 364, 260, 896, 208, 496, 312),
        (25, 553, 386, 1400, 316, 775, 483),
    ],
)
def test_table_rows(n, dxl, fast, per_servo, feetech, feetech_per_servo, ax):
    assert sizes.cycle_bytes("dynamixel2", n) == dxl
    assert sizes.sync_write_bytes("dynamixel2", n, 4) + sizes.fast_sync_read_bytes(n, 4) == fast
    assert n * (sizes.write_bytes("dynamixel2", 4) + sizes.read_bytes("dynamixel2", 4)) == per_servo
    assert sizes.cycle_bytes("feetech-sts", n) == feetech
    assert n * (sizes.write_bytes("feetech-sts", 2) + sizes.read_bytes("feetech-sts", 2)) == feetech_per_servo
    assert sizes.cycle_bytes("dynamixel1", n) == ax


def test_split_and_status_level():
    assert [sizes.sync_write_bytes("dynamixel2", n, 4) for n in (5, 16, 25)] == [39, 94, 139]
    assert [sizes.sync_read_bytes("dynamixel2", n, 4) for n in (5, 16, 25)] == [94, 270, 414]
    per_servo_srl1 = [
        n * (sizes.write_bytes("dynamixel2", 4, status=False) + sizes.read_bytes("dynamixel2", 4))
        for n in (5, 16, 25)
    ]
    assert per_servo_srl1 == [225, 720, 1125]
    assert sizes.payload_bytes(25, 4, 4) == 200


def test_rates():
    rates = [round(sizes.max_cycle_rate_hz("dynamixel2", n, 1_000_000)) for n in (5, 16, 25)]
    assert rates == [752, 275, 181]
    with_rdt = [round(sizes.max_cycle_rate_hz("dynamixel2", n, 1_000_000, 500e-6)) for n in (5, 16, 25)]
    assert with_rdt == [261, 86, 55]
    feetech = [round(sizes.max_cycle_rate_hz("feetech-sts", n, 1_000_000)) for n in (5, 16, 25)]
    assert feetech == [1316, 481, 316]
    assert sizes.cycle_time_s("dynamixel2", 5, 1_000_000, 500e-6) == pytest.approx(3830e-6)


def test_errors():
    with pytest.raises(ValueError, match="no SYNC_READ"):
        sizes.sync_read_bytes("dynamixel1", 5, 2)
    with pytest.raises(ValueError, match="unknown protocol"):
        sizes.cycle_bytes("mock", 5)
    with pytest.raises(ValueError, match="positive"):
        sizes.byte_time_s(0)


@pytest.mark.parametrize("n", [1, 5, 16, 25])
def test_drive_cycle_bytes(n):
    """The drive's cycle: sync write of the goals + one read of each servo's present block."""
    assert sizes.drive_cycle_bytes("dynamixel2", n) == 28 + 27 * n  # block 126..135: 10 bytes
    assert sizes.drive_cycle_bytes("feetech-sts", n) == 16 + 16 * n  # block 56..61: 6 bytes
    assert sizes.drive_cycle_bytes("feetech-scs", n) == 16 + 16 * n
    assert sizes.drive_cycle_bytes("dynamixel1", n) == 8 + 23 * n  # one READ of 36..41 per servo
    # what it replaced, position and load as two sync reads: 14 + 8 N (P2) and 8 + 5 N (Feetech) more
    two_reads = sizes.cycle_bytes("dynamixel2", n) + sizes.sync_read_bytes("dynamixel2", n, 2)
    assert two_reads - sizes.drive_cycle_bytes("dynamixel2", n) == 14 + 8 * n
    two_reads = sizes.cycle_bytes("feetech-sts", n) + sizes.sync_read_bytes("feetech-sts", n, 2)
    assert two_reads - sizes.drive_cycle_bytes("feetech-sts", n) == 8 + 5 * n


def test_present_block_lengths_are_the_models():
    from bridge.buses.present import present_block
    from bridge.emulator.models import DEFAULT_MODEL
    from bridge.servo_models import MODELS

    for protocol, name in DEFAULT_MODEL.items():
        assert sizes.PRESENT_BLOCK_LENGTH[protocol] == present_block(MODELS[name]).length, name
    # every other model: X series 126..135, XL-320 37..42, AX 36..41, Feetech 56..61 (the cited tables)
    expected = {"xl-320": 6}
    for m in MODELS.values():
        want = expected.get(m.name, sizes.PRESENT_BLOCK_LENGTH[m.protocol])
        assert present_block(m).length == want, m.name
    with pytest.raises(ValueError, match="unknown protocol"):
        sizes.drive_cycle_bytes("mock", 5)


@pytest.mark.parametrize("n", [1, 5, 25])
def test_read_schemes(n):
    """Fast sync read: request 14 + N, one merged status 8 + N (L + 4); sync: 14 + N + N (11 + L);
    one READ each: N (14 + 11 + L). Goals: 14 + 5 N either way (L = 10, the X-series block)."""
    block = 10
    assert sizes.drive_cycle_bytes("dynamixel2", n, "fast") == 14 + 5 * n + 14 + n + 8 + n * (block + 4)
    assert sizes.drive_cycle_bytes("dynamixel2", n, "sync") == 14 + 5 * n + 14 + n + n * (11 + block)
    assert sizes.drive_cycle_bytes("dynamixel2", n, "single") == 14 + 5 * n + n * (14 + 11 + block)
    assert sizes.drive_cycle_bytes("dynamixel2", n) == sizes.drive_cycle_bytes("dynamixel2", n, "sync")
    # SCS0009 (no SYNC_READ): sync write + one READ (8 + 6 + 6) per servo
    assert sizes.drive_cycle_bytes("feetech-scs", n, "single") == 8 + 3 * n + n * 20
    # XL-320's 6-byte block on Protocol 2.0
    assert sizes.drive_cycle_bytes("dynamixel2", n, "sync", block_length=6) == 28 + 23 * n
    assert sizes.return_delays(n, "fast") == 1 and sizes.return_delays(n, "sync") == n


def test_fast_sync_read_meets_the_25_servo_target_on_the_wire():
    """25 XL330 at 1 Mbaud with the factory 500 µs return delay: ≤ 8 ms by fast sync read; about
    19.5 ms by sync read (one return delay per servo)."""
    fast = sizes.drive_cycle_time_s("dynamixel2", 25, 1_000_000, 500e-6, "fast")
    sync = sizes.drive_cycle_time_s("dynamixel2", 25, 1_000_000, 500e-6, "sync")
    assert fast == pytest.approx(536 * 10e-6 + 500e-6)
    assert sync == pytest.approx(703 * 10e-6 + 25 * 500e-6)
    assert fast < 8e-3 < sync
    with pytest.raises(ValueError, match="no FAST_SYNC_READ"):
        sizes.drive_cycle_bytes("feetech-sts", 5, "fast")
    with pytest.raises(ValueError, match="unknown read scheme"):
        sizes.drive_cycle_bytes("dynamixel2", 5, "bulk")
