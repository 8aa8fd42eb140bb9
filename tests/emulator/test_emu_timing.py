"""Wire timing: the emulator takes at least the wire time at the client's baud plus the return delay.

Only lower bounds are asserted (a loaded machine makes things slower, never faster).
"""

from __future__ import annotations

import time

from dynamixel_sdk import COMM_SUCCESS, GroupSyncRead, PacketHandler

from bridge.emulator import EmulatedServoSpec
from bridge.emulator.timing import sleep_until
from bridge.wire import sizes


def _best_of(n, fn) -> float:
    best = float("inf")
    for _ in range(n):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def test_sleep_until_reaches_the_deadline():
    for dt in (0.0, 50e-6, 400e-6, 2e-3):
        deadline = time.monotonic() + dt
        sleep_until(deadline)
        assert time.monotonic() >= deadline


def test_ping_takes_the_wire_time_at_the_baud_the_client_set(emulator, dxl_port):
    # the servo set to 57600 (Baud Rate 1): one at another speed would not understand the client
    specs = [EmulatedServoSpec(1, "xl330-m288", registers={"return_delay_time": 0, "baud_rate": 1})]
    emu = emulator(specs, "dynamixel2", wire_timing=True)
    port, ph = dxl_port(emu.port, baud=57600), PacketHandler(2.0)
    assert emu.client_baud == 57600
    wire = (10 + 14) * 10 / 57600  # PING + its status
    assert _best_of(3, lambda: ph.ping(port, 1)) >= wire
    assert ph.ping(port, 1)[1] == COMM_SUCCESS


def test_return_delay_time_is_waited(emulator, dxl_port):
    specs = [EmulatedServoSpec(1, "xl330-m288")]  # Return Delay Time 250 = 500 µs
    emu = emulator(specs, "dynamixel2", wire_timing=True)
    port, ph = dxl_port(emu.port), PacketHandler(2.0)
    assert emu.servo(1).return_delay_s() == 500e-6
    assert _best_of(3, lambda: ph.ping(port, 1)) >= 500e-6 + 24 * 10e-6


def test_sync_read_chains_each_servos_return_delay(emulator, dxl_port):
    n = 10
    specs = [EmulatedServoSpec(i, "xl330-m288", registers={"return_delay_time": 50}) for i in range(1, n + 1)]
    emu = emulator(specs, "dynamixel2", wire_timing=True)
    port, ph = dxl_port(emu.port), PacketHandler(2.0)
    sr = GroupSyncRead(port, ph, 132, 4)
    for i in range(1, n + 1):
        sr.addParam(i)
    bound = sizes.sync_read_bytes("dynamixel2", n, 4) * 10e-6 + n * 100e-6
    assert _best_of(3, sr.txRxPacket) >= bound
    assert sr.txRxPacket() == COMM_SUCCESS
