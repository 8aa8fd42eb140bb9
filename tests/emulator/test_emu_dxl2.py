"""Dynamixel Protocol 2.0 through the real dynamixel_sdk over the emulator's pty."""

from __future__ import annotations

import pytest
from dynamixel_sdk import (
    COMM_NOT_AVAILABLE,
    COMM_RX_TIMEOUT,
    COMM_SUCCESS,
    GroupBulkRead,
    GroupSyncRead,
    GroupSyncWrite,
    PacketHandler,
)

from bridge.emulator import EmulatedServoSpec, WriteResult

P2 = "dynamixel2"
TORQUE, GOAL, PRESENT, PROFILE_ACC = 64, 116, 132, 108


@pytest.fixture
def bus(emulator, dxl_port):
    emu = emulator((5, "xl330-m288"), P2)
    return emu, dxl_port(emu.port), PacketHandler(2.0)


def test_ping_reports_model_numbers(emulator, dxl_port):
    specs = [EmulatedServoSpec(1, "xl330-m288"), EmulatedServoSpec(7, "xm430-w350")]
    emu = emulator(specs, P2)
    port, ph = dxl_port(emu.port), PacketHandler(2.0)
    assert ph.ping(port, 1) == (1200, COMM_SUCCESS, 0)
    assert ph.ping(port, 7) == (1020, COMM_SUCCESS, 0)
    assert ph.ping(port, 2)[1] == COMM_RX_TIMEOUT
    assert emu.servo(1).counters["pings"] == 1


def test_read_and_write_one_two_and_four_bytes(bus):
    emu, port, ph = bus
    assert ph.write1ByteTxRx(port, 2, 65, 1) == (COMM_SUCCESS, 0)  # LED
    assert ph.read1ByteTxRx(port, 2, 65) == (1, COMM_SUCCESS, 0)
    assert ph.write2ByteTxRx(port, 2, 38, 1234) == (COMM_SUCCESS, 0)  # Current Limit (EEPROM, torque off)
    assert ph.read2ByteTxRx(port, 2, 38) == (1234, COMM_SUCCESS, 0)
    assert ph.write4ByteTxRx(port, 2, GOAL, 3000) == (COMM_SUCCESS, 0)
    assert ph.read4ByteTxRx(port, 2, GOAL) == (3000, COMM_SUCCESS, 0)
    assert ph.read2ByteTxRx(port, 2, 0) == (1200, COMM_SUCCESS, 0)
    servo = emu.servo(2)
    assert servo.reg("current_limit") == 1234 and servo.reg("led") == 1
    assert [(w.address, w.data) for w in servo.writes] == [
        (65, b"\x01"),
        (38, (1234).to_bytes(2, "little")),
        (GOAL, (3000).to_bytes(4, "little")),
    ]
    assert [g.value for g in servo.goal_writes] == [3000]


def test_sync_write_and_sync_read_five_servos_with_stuffing(bus):
    emu, port, ph = bus
    values = {1: 0x00FDFFFF, 2: 0xFDFFFF00, 3: 0x0A0D0311, 4: 0x7F13FFFF, 5: 0xFFFDFFFF}  # FF FF FD inside
    sw = GroupSyncWrite(port, ph, PROFILE_ACC, 4)
    for sid, v in values.items():
        assert sw.addParam(sid, list(v.to_bytes(4, "little")))
    assert sw.txPacket() == COMM_SUCCESS
    sr = GroupSyncRead(port, ph, PROFILE_ACC, 4)
    for sid in values:
        sr.addParam(sid)
    assert sr.txRxPacket() == COMM_SUCCESS
    assert {sid: sr.getData(sid, PROFILE_ACC, 4) for sid in values} == values
    assert emu.servo(5).memory[PROFILE_ACC : PROFILE_ACC + 4] == (0xFFFDFFFF).to_bytes(4, "little")

    goals = {1: 1000, 2: 1500, 3: 2000, 4: 2500, 5: 3000}
    sw = GroupSyncWrite(port, ph, GOAL, 4)
    for sid, g in goals.items():
        sw.addParam(sid, list(g.to_bytes(4, "little")))
    assert sw.txPacket() == COMM_SUCCESS
    sr = GroupSyncRead(port, ph, GOAL, 4)
    for sid in goals:
        sr.addParam(sid)
    assert sr.txRxPacket() == COMM_SUCCESS
    assert {sid: sr.getData(sid, GOAL, 4) for sid in goals} == goals
    sr = GroupSyncRead(port, ph, PRESENT, 4)
    for sid in goals:
        sr.addParam(sid)
    assert sr.txRxPacket() == COMM_SUCCESS
    assert all(sr.getData(sid, PRESENT, 4) == 2048 for sid in goals)  # torque off: nothing moved
    assert emu.counters["replies"] == 15 and emu.counters["bad_packets"] == 0
    assert all(w.instruction == "sync_write" for w in emu.servo(3).writes)


def test_sync_read_answers_in_request_order(bus):
    _emu, port, ph = bus
    sr = GroupSyncRead(port, ph, 7, 1)  # the ID register
    for sid in (5, 2, 4, 1, 3):
        sr.addParam(sid)
    assert sr.txRxPacket() == COMM_SUCCESS
    assert [sr.getData(sid, 7, 1) for sid in (5, 2, 4, 1, 3)] == [5, 2, 4, 1, 3]


def test_fast_sync_read(bus):
    emu, port, ph = bus
    sr = GroupSyncRead(port, ph, PRESENT, 4)
    for sid in (1, 2, 3):
        sr.addParam(sid)
    emu.servo(2).set_position(1234)
    assert sr.fastSyncRead() == COMM_SUCCESS
    assert [sr.getData(sid, PRESENT, 4) for sid in (1, 2, 3)] == [2048, 1234, 2048]


def test_bulk_read(bus):
    _emu, port, ph = bus
    br = GroupBulkRead(port, ph)
    assert br.addParam(1, PRESENT, 4)
    assert br.addParam(2, 146, 1)  # temperature
    assert br.addParam(3, 144, 2)  # voltage
    assert br.txRxPacket() == COMM_SUCCESS
    assert br.getData(1, PRESENT, 4) == 2048
    assert br.getData(2, 146, 1) == 30
    assert br.getData(3, 144, 2) == 50


def test_broadcast_ping_lists_every_servo(bus):
    _emu, port, ph = bus
    found, result = ph.broadcastPing(port)
    assert result == COMM_SUCCESS
    assert found == {i: [1200, 46] for i in range(1, 6)}


def test_access_errors_as_the_firmware_does(bus):
    emu, port, ph = bus
    servo = emu.servo(1)
    assert ph.write4ByteTxRx(port, 1, PRESENT, 5) == (COMM_SUCCESS, 0x07)  # read-only
    assert ph.write1ByteTxRx(port, 1, 70, 0) == (COMM_SUCCESS, 0x07)  # Hardware Error Status: read-only
    assert ph.write1ByteTxRx(port, 1, 200, 0) == (COMM_SUCCESS, 0x07)  # undefined address
    assert ph.write2ByteTxRx(port, 1, GOAL, 100) == (COMM_SUCCESS, 0x05)  # half of a 4-byte item
    assert ph.write1ByteTxRx(port, 1, TORQUE, 2) == (COMM_SUCCESS, 0x04)  # Torque Enable is 0/1
    assert ph.write1ByteTxRx(port, 1, TORQUE, 1) == (COMM_SUCCESS, 0)
    assert ph.write4ByteTxRx(port, 1, 48, 3000) == (COMM_SUCCESS, 0x07)  # EEPROM while torque on
    assert ph.write1ByteTxRx(port, 1, TORQUE, 0) == (COMM_SUCCESS, 0)
    assert ph.write4ByteTxRx(port, 1, 48, 3000) == (COMM_SUCCESS, 0)  # Max Position Limit, torque off
    assert ph.write4ByteTxRx(port, 1, GOAL, 3001) == (COMM_SUCCESS, 0x06)  # Data Limit Error
    assert ph.read4ByteTxRx(port, 1, GOAL) == (2048, COMM_SUCCESS, 0)  # refused: unchanged
    assert servo.reg("max_position_limit") == 3000
    assert [w.result for w in servo.writes][-2:] == [WriteResult.OK, WriteResult.LIMIT]
    goal = servo.goal_writes[-1]
    assert (goal.value, goal.accepted, goal.within_limits) == (3001, False, True)
    _, result, err = ph.readTxRx(port, 1, 220, 20)  # past the end of the table: no data, Access Error
    assert (result, err) == (COMM_SUCCESS, 0x07)


def test_status_return_level(bus):
    emu, port, ph = bus
    assert ph.write1ByteTxRx(port, 3, 68, 1) == (COMM_SUCCESS, 0)  # the reply to this write still goes out
    result, _ = ph.write1ByteTxRx(port, 3, 65, 1)  # level 1: no reply to writes
    assert result == COMM_RX_TIMEOUT
    assert emu.servo(3).reg("led") == 1  # but the write was applied
    assert ph.read1ByteTxRx(port, 3, 65) == (1, COMM_SUCCESS, 0)
    emu.servo(3).set_reg("status_return_level", 0)
    assert ph.read1ByteTxRx(port, 3, 65)[1] == COMM_RX_TIMEOUT
    assert ph.ping(port, 3) == (1200, COMM_SUCCESS, 0)  # ping is always answered


def test_broadcast_write_is_applied_without_reply(bus):
    emu, port, ph = bus
    assert ph.write1ByteTxRx(port, 0xFE, 65, 1) == (COMM_SUCCESS, 0)
    assert emu.wait_until(lambda: all(s.reg("led") == 1 for s in emu.servos))
    assert emu.counters["replies"] == 0


def test_reg_write_and_action(bus):
    emu, port, ph = bus
    assert ph.regWriteTxRx(port, 4, 65, 1, [1]) == (COMM_SUCCESS, 0)
    assert emu.servo(4).reg("led") == 0
    assert ph.action(port, 0xFE) == COMM_SUCCESS  # broadcast: no reply
    assert emu.wait_until(lambda: emu.servo(4).reg("led") == 1)
    assert ph.action(port, 4) == COMM_SUCCESS  # nothing registered: Instruction Error status (not awaited)


def test_unknown_instruction_gets_instruction_error(bus):
    _emu, port, ph = bus
    assert ph.clearMultiTurn(port, 1) == (COMM_SUCCESS, 0x02)


def test_group_sync_read_is_not_available_without_params(bus):
    _emu, port, ph = bus
    assert GroupSyncRead(port, ph, PRESENT, 4).txRxPacket() == COMM_NOT_AVAILABLE


def test_setbaudrate_reopen_keeps_the_pty_alive(bus):
    emu, port, ph = bus
    emu.servo(1).set_reg("baud_rate", 1)  # servo 1 at 57600 (Baud Rate 1), the others at 1 Mbaud
    assert port.setBaudRate(57600)  # closes and reopens the slave
    assert ph.ping(port, 1)[1] == COMM_SUCCESS
    assert ph.ping(port, 5)[1] != COMM_SUCCESS  # a servo at another speed does not understand
    assert port.setBaudRate(1_000_000)
    assert ph.ping(port, 5)[1] == COMM_SUCCESS
    assert ph.ping(port, 1)[1] != COMM_SUCCESS


def test_a_servo_answers_only_at_the_speed_its_baud_register_says(bus):
    emu, port, ph = bus
    for baud in (115_200, 2_000_000, 4_000_000):
        code = emu.servo(2).model.baud_code(baud)
        emu.servo(2).set_reg("baud_rate", code)
        assert ph.ping(port, 2)[1] != COMM_SUCCESS
        assert port.setBaudRate(baud)
        assert ph.ping(port, 2)[1] == COMM_SUCCESS
        assert port.setBaudRate(1_000_000)


def test_bulk_write_and_fast_bulk_read(bus):
    from dynamixel_sdk import GroupBulkWrite

    emu, port, ph = bus
    bw = GroupBulkWrite(port, ph)
    assert bw.addParam(1, 65, 1, [1])
    assert bw.addParam(2, PROFILE_ACC, 4, list((0x00FDFFFF).to_bytes(4, "little")))
    assert bw.txPacket() == COMM_SUCCESS
    assert emu.wait_until(lambda: emu.servo(2).reg("profile_acceleration") == 0x00FDFFFF)
    assert emu.servo(1).reg("led") == 1 and emu.counters["replies"] == 0
    emu.servo(3).set_position(777)
    br = GroupBulkRead(port, ph)
    assert br.addParam(1, 65, 1)
    assert br.addParam(3, PRESENT, 4)
    assert br.fastBulkRead() == COMM_SUCCESS
    assert (br.getData(1, 65, 1), br.getData(3, PRESENT, 4)) == (1, 777)
