"""Motion: servos move toward the goal at their speed limit, only with torque on, stop at obstacles,
and every goal is checked against the safe limits. A fake clock makes the motion exact."""

from __future__ import annotations

import pytest
from dynamixel_sdk import COMM_SUCCESS, PacketHandler
from scservo_sdk import PacketHandler as ScsPacketHandler

from bridge.emulator import EmulatedServoSpec
from bridge.emulator.models import RPM_AX, RPM_X

TORQUE, PROFILE_V, GOAL, MOVING, CURRENT, VELOCITY, PRESENT = 64, 112, 116, 122, 126, 128, 132


def signed(value: int, bits: int) -> int:
    return value - (1 << bits) if value & (1 << (bits - 1)) else value


@pytest.fixture
def xl(emulator, dxl_port, clock):
    specs = [EmulatedServoSpec(1, "xl330-m288"), EmulatedServoSpec(2, "xl330-m288", limits=(1500, 2500))]
    emu = emulator(specs, "dynamixel2", clock=clock)
    return emu, dxl_port(emu.port), PacketHandler(2.0)


def present(ph, port, sid=1) -> int:
    value, result, error = ph.read4ByteTxRx(port, sid, PRESENT)
    assert (result, error) == (COMM_SUCCESS, 0)
    return signed(value, 32)


def test_torque_off_does_not_move_and_torque_on_moves_at_the_profile_velocity(xl, clock):
    _emu, port, ph = xl
    assert ph.write4ByteTxRx(port, 1, GOAL, 3000) == (COMM_SUCCESS, 0)
    clock.advance(10.0)
    assert present(ph, port) == 2048
    assert ph.write4ByteTxRx(port, 1, PROFILE_V, 100) == (COMM_SUCCESS, 0)
    assert ph.write1ByteTxRx(port, 1, TORQUE, 1) == (COMM_SUCCESS, 0)
    clock.advance(0.2)
    assert present(ph, port) == round(2048 + 100 * RPM_X * 0.2)
    assert ph.read1ByteTxRx(port, 1, MOVING)[0] == 1
    assert ph.read4ByteTxRx(port, 1, VELOCITY)[0] == 100
    clock.advance(10.0)
    assert present(ph, port) == 3000
    assert ph.read1ByteTxRx(port, 1, MOVING)[0] == 0
    assert ph.read4ByteTxRx(port, 1, VELOCITY)[0] == 0
    assert ph.write1ByteTxRx(port, 1, TORQUE, 0) == (COMM_SUCCESS, 0)
    assert ph.write4ByteTxRx(port, 1, GOAL, 1000) == (COMM_SUCCESS, 0)
    clock.advance(10.0)
    assert present(ph, port) == 3000  # torque off again: stays


def test_profile_velocity_zero_means_the_velocity_limit(xl, clock):
    emu, port, ph = xl
    assert ph.write1ByteTxRx(port, 1, TORQUE, 1) == (COMM_SUCCESS, 0)
    assert present(ph, port) == 2048  # torque on without a new goal: holds where it powered up
    assert ph.write4ByteTxRx(port, 1, GOAL, 0) == (COMM_SUCCESS, 0)
    clock.advance(0.1)
    assert present(ph, port) == round(2048 - 445 * RPM_X * 0.1)
    assert emu.servo(1).speed() == pytest.approx(445 * RPM_X)


def test_goal_outside_the_limit_registers_is_refused_and_does_not_move(emulator, dxl_port, clock):
    emu = emulator(
        [EmulatedServoSpec(1, "xm430-w350", register_limits=(1000, 3000))], "dynamixel2", clock=clock
    )
    port, ph = dxl_port(emu.port), PacketHandler(2.0)
    assert ph.write1ByteTxRx(port, 1, TORQUE, 1) == (COMM_SUCCESS, 0)
    assert ph.write4ByteTxRx(port, 1, GOAL, 3500) == (COMM_SUCCESS, 0x06)
    clock.advance(5.0)
    assert present(ph, port) == 2048  # where it powered up: the middle of the model range
    assert emu.servo(1).goal_writes[-1].accepted is False


def test_every_goal_is_checked_against_the_safe_limits(xl):
    emu, port, ph = xl
    assert ph.write4ByteTxRx(port, 2, GOAL, 2400) == (COMM_SUCCESS, 0)
    assert emu.violations == []
    assert ph.write4ByteTxRx(port, 2, GOAL, 2600) == (COMM_SUCCESS, 0)  # firmware takes it: 0..4095
    [(sid, goal)] = emu.violations
    assert (sid, goal.value, goal.accepted, goal.within_limits) == (2, 2600, True, False)
    assert emu.servo(2).violations == [goal]
    assert emu.servo(1).violations == []


def test_obstacle_stops_the_servo_and_it_reports_a_load(xl, clock):
    emu, port, ph = xl
    emu.block_at(1, 2500, load=600)
    assert ph.write1ByteTxRx(port, 1, TORQUE, 1) == (COMM_SUCCESS, 0)
    assert ph.write4ByteTxRx(port, 1, GOAL, 3000) == (COMM_SUCCESS, 0)
    clock.advance(0.01)
    assert ph.read2ByteTxRx(port, 1, CURRENT)[0] == 0  # still on its way
    clock.advance(5.0)
    assert present(ph, port) == 2500
    assert ph.read2ByteTxRx(port, 1, CURRENT)[0] == 600
    assert ph.write4ByteTxRx(port, 1, GOAL, 2200) == (COMM_SUCCESS, 0)  # backing off: free again
    clock.advance(5.0)
    assert present(ph, port) == 2200
    assert ph.read2ByteTxRx(port, 1, CURRENT)[0] == 0
    emu.clear_block(1)
    assert ph.write4ByteTxRx(port, 1, GOAL, 3000) == (COMM_SUCCESS, 0)
    clock.advance(5.0)
    assert present(ph, port) == 3000


def test_set_load_is_reported_signed(xl):
    emu, port, ph = xl
    emu.set_load(1, -50)
    value, result, _ = ph.read2ByteTxRx(port, 1, CURRENT)
    assert result == COMM_SUCCESS and signed(value, 16) == -50
    with pytest.raises(ValueError, match="does not fit"):
        emu.set_load(1, 70000)


def test_moved_by_hand_with_torque_off(xl, clock):
    emu, port, ph = xl
    for tick in (2100, 2300, 1900):
        emu.set_position(1, tick)
        clock.advance(0.1)
        assert present(ph, port) == tick


def test_ax12_moving_speed(emulator, dxl_port, clock):
    emu = emulator([EmulatedServoSpec(1, "ax-12a")], "dynamixel1", clock=clock)
    port, ph = dxl_port(emu.port), PacketHandler(1.0)
    assert ph.write2ByteTxRx(port, 1, 32, 200) == (COMM_SUCCESS, 0)
    assert ph.write1ByteTxRx(port, 1, 24, 1) == (COMM_SUCCESS, 0)
    assert ph.write2ByteTxRx(port, 1, 30, 1000) == (COMM_SUCCESS, 0)
    clock.advance(0.5)
    assert ph.read2ByteTxRx(port, 1, 36)[0] == round(512 + 200 * RPM_AX * 0.5)
    assert ph.read2ByteTxRx(port, 1, 38)[0] == 200  # present speed, CCW


def test_sts_goal_speed_in_ticks_per_second(emulator, scs_port, clock):
    emu = emulator([EmulatedServoSpec(1, "sts3215")], "feetech-sts", clock=clock)
    port, ph = scs_port(emu.port), ScsPacketHandler(0)
    assert ph.write2ByteTxRx(port, 1, 46, 1000) == (COMM_SUCCESS, 0)
    assert ph.write1ByteTxRx(port, 1, 40, 1) == (COMM_SUCCESS, 0)
    assert ph.write2ByteTxRx(port, 1, 42, 100) == (COMM_SUCCESS, 0)
    clock.advance(0.25)
    assert ph.read2ByteTxRx(port, 1, 56)[0] == 2048 - 250
    raw = ph.read2ByteTxRx(port, 1, 58)[0]
    assert raw == 1000 | 1 << 15  # present speed: negative, sign bit 15
