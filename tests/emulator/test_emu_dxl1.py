"""Dynamixel Protocol 1.0 (AX-12A) through the real dynamixel_sdk over the emulator's pty."""

from __future__ import annotations

import pytest
from dynamixel_sdk import (
    COMM_NOT_AVAILABLE,
    COMM_RX_TIMEOUT,
    COMM_SUCCESS,
    GroupSyncRead,
    GroupSyncWrite,
    PacketHandler,
)

from bridge.emulator import EmulatedServoSpec

P1 = "dynamixel1"
TORQUE, GOAL, SPEED, PRESENT = 24, 30, 32, 36


@pytest.fixture
def bus(emulator, dxl_port):
    emu = emulator((3, "ax-12a"), P1)
    return emu, dxl_port(emu.port), PacketHandler(1.0)


def test_ping_sends_ping_then_read_of_the_model_number(bus):
    emu, port, ph = bus
    assert ph.ping(port, 2) == (12, COMM_SUCCESS, 0)
    assert emu.counters["packets"] == 2  # PING, then READ(0, 2)
    assert emu.servo(2).counters["pings"] == 1 and emu.servo(2).counters["reads"] == 1
    assert ph.ping(port, 9)[1] == COMM_RX_TIMEOUT


def test_write_and_read(bus):
    emu, port, ph = bus
    assert ph.write2ByteTxRx(port, 1, SPEED, 300) == (COMM_SUCCESS, 0)
    assert ph.read2ByteTxRx(port, 1, SPEED) == (300, COMM_SUCCESS, 0)
    assert ph.write1ByteTxRx(port, 1, 25, 1) == (COMM_SUCCESS, 0)  # LED
    assert ph.read1ByteTxRx(port, 1, 25) == (1, COMM_SUCCESS, 0)
    assert ph.read2ByteTxRx(port, 1, PRESENT) == (512, COMM_SUCCESS, 0)  # the middle of 0..1023
    assert ph.read1ByteTxRx(port, 1, 43) == (30, COMM_SUCCESS, 0)  # temperature
    assert emu.servo(1).reg("moving_speed") == 300


def test_sync_write_and_no_sync_read(bus):
    emu, port, ph = bus
    sw = GroupSyncWrite(port, ph, GOAL, 2)
    goals = {1: 512, 2: 1023, 3: 100}
    for sid, g in goals.items():
        sw.addParam(sid, list(g.to_bytes(2, "little")))
    assert sw.txPacket() == COMM_SUCCESS
    for sid, g in goals.items():
        assert ph.read2ByteTxRx(port, sid, GOAL) == (g, COMM_SUCCESS, 0)
    assert emu.servo(2).goal_writes[-1].value == 1023
    sr = GroupSyncRead(port, ph, PRESENT, 2)
    assert sr.addParam(1) is False  # the SDK refuses under P1
    assert sr.txRxPacket() == COMM_NOT_AVAILABLE


def test_refused_writes_set_the_p1_error_bits(bus):
    emu, port, ph = bus
    assert ph.write2ByteTxRx(port, 3, 8, 800) == (COMM_SUCCESS, 0)  # CCW angle limit
    assert ph.write2ByteTxRx(port, 3, GOAL, 900) == (COMM_SUCCESS, 0x02)  # Angle Limit error
    assert ph.read2ByteTxRx(port, 3, GOAL) == (512, COMM_SUCCESS, 0)
    assert ph.write2ByteTxRx(port, 3, PRESENT, 5) == (COMM_SUCCESS, 0x08)  # read-only: Range error
    assert ph.write1ByteTxRx(port, 3, TORQUE, 1) == (COMM_SUCCESS, 0)
    assert ph.write2ByteTxRx(port, 3, 6, 10) == (COMM_SUCCESS, 0)  # AX EEPROM is writable with torque on
    assert ph.write1ByteTxRx(port, 3, 47, 1) == (COMM_SUCCESS, 0)  # Lock
    assert ph.write2ByteTxRx(port, 3, 6, 20) == (COMM_SUCCESS, 0x08)  # ... until Lock is set
    assert emu.servo(3).reg("min_position_limit") == 10


def test_partial_write_of_a_two_byte_item_is_allowed_on_p1(emulator, dxl_port):
    emu = emulator([EmulatedServoSpec(1, "ax-12a", initial_position=0x0102)], P1)
    port, ph = dxl_port(emu.port), PacketHandler(1.0)
    assert ph.write1ByteTxRx(port, 1, GOAL, 0x05) == (COMM_SUCCESS, 0)
    assert ph.read2ByteTxRx(port, 1, GOAL) == (0x0105, COMM_SUCCESS, 0)
    assert emu.servo(1).goal_writes[-1].value == 0x0105


def test_unknown_instruction_sets_the_instruction_bit(bus):
    _emu, port, ph = bus
    _, result, error = ph.txRxPacket(port, [0xFF, 0xFF, 1, 2, 0x08, 0])  # AX-12A has no REBOOT (0x08)
    assert (result, error) == (COMM_SUCCESS, 0x40)
