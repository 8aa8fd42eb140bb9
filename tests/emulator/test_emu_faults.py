"""Fault injection: the spec syntax, and each fault as the real SDKs see it, reproducible by seed."""

from __future__ import annotations

import os
import time

import pytest
import serial
from dynamixel_sdk import COMM_RX_CORRUPT, COMM_RX_TIMEOUT, COMM_SUCCESS, GroupSyncRead, PacketHandler
from scservo_sdk import COMM_RX_CORRUPT as SCS_RX_CORRUPT
from scservo_sdk import COMM_SUCCESS as SCS_SUCCESS
from scservo_sdk import PacketHandler as ScsPacketHandler

from bridge.emulator import EmulatedServoSpec, Emulator, EmulatorConfigError, FaultSpecError, parse_faults
from bridge.emulator.faults import FaultEvent, FaultInjector, FaultSpec

# --- the spec ------------------------------------------------------------------------------------


def test_parse_full_spec_and_round_trip():
    spec = parse_faults(
        "drop=0.01, corrupt=0.02,late=0.005,late_ms=80,seed=7,dead=3@500,overload=2@1.5s,vanish@900"
    )
    assert (spec.drop, spec.corrupt, spec.late, spec.late_s, spec.seed) == (0.01, 0.02, 0.005, 0.08, 7)
    assert spec.events == (
        FaultEvent("dead", 3, 500, None),
        FaultEvent("overload", 2, None, 1.5),
        FaultEvent("vanish", None, 900, None),
    )
    assert parse_faults(str(spec)) == spec
    assert parse_faults("drop@4,corrupt@5,late@6").events == (
        FaultEvent("drop", None, 4),
        FaultEvent("corrupt", None, 5),
        FaultEvent("late", None, 6),
    )
    assert parse_faults(None) == parse_faults("  ") == FaultSpec()
    assert FaultSpec().empty and not spec.empty


@pytest.mark.parametrize(
    ("text", "item", "message"),
    [
        ("drop=1.5", "drop=1.5", "not within 0..1"),
        ("drop=x", "drop=x", "not a number"),
        ("jitter=0.1", "jitter=0.1", "unknown fault 'jitter'"),
        ("dead=3", "dead=3", "needs ID@WHEN"),
        ("dead@3", "dead@3", "write dead=ID@WHEN"),
        ("dead=300@5", "dead=300@5", "not 0..252"),
        ("overheat=2@soon", "overheat=2@soon", "neither a packet number"),
        ("vanish@0", "vanish@0", "counted from 1"),
        ("drop@2s", "drop@2s", "takes a packet number"),
        ("late_ms=0", "late_ms=0", "must be positive"),
        ("drop=0.6,corrupt=0.6", None, "exceeds 1"),
        ("drop=0.1,,seed=1", None, "empty item"),
        ("nonsense", "nonsense", "expected NAME=VALUE"),
    ],
)
def test_parse_errors_name_the_item(text, item, message):
    with pytest.raises(FaultSpecError, match=message) as info:
        parse_faults(text)
    assert str(info.value).startswith("--faults: ")
    if item is not None:
        assert info.value.key == item


def test_fault_events_must_name_servos_on_the_bus():
    with pytest.raises(EmulatorConfigError, match="no servo with ID 9"):
        Emulator([EmulatedServoSpec(1, "xl330-m288")], "dynamixel2", faults="dead=9@5")


def test_injector_is_reproducible_by_seed():
    def fates(seed):
        inj = FaultInjector(parse_faults(f"drop=0.1,corrupt=0.1,late=0.1,seed={seed}"))
        return [inj.reply_fate(n) for n in range(1, 2001)]

    a, b, c = fates(1), fates(1), fates(2)
    assert a == b != c
    for kind in ("drop", "corrupt", "late"):
        assert 120 < a.count(kind) < 280  # ~200 of each in 2000
    forced = FaultInjector(parse_faults("drop@3,corrupt@4"))
    assert [forced.reply_fate(n) for n in range(1, 6)] == ["ok", "ok", "drop", "corrupt", "ok"]


# --- as the SDK sees it --------------------------------------------------------------------------


@pytest.fixture
def p2(emulator, dxl_port):
    def make(faults, n=3, **kw):
        emu = emulator((n, "xl330-m288"), "dynamixel2", faults=faults, **kw)
        return emu, dxl_port(emu.port), PacketHandler(2.0)

    return make


def test_dropped_reply_is_a_timeout_and_corrupt_is_corrupt(p2):
    emu, port, ph = p2("drop@2,corrupt@3")
    results = [ph.ping(port, 1)[1] for _ in range(4)]
    assert results == [COMM_SUCCESS, COMM_RX_TIMEOUT, COMM_RX_CORRUPT, COMM_SUCCESS]
    assert (emu.counters["dropped"], emu.counters["corrupted"]) == (1, 1)
    assert (emu.servo(1).counters["dropped"], emu.servo(1).counters["corrupted"]) == (1, 1)


def test_feetech_corrupt_checksum(emulator, scs_port):
    emu = emulator((2, "sts3215"), "feetech-sts", faults="corrupt@1")
    port, ph = scs_port(emu.port), ScsPacketHandler(0)
    assert ph.read2ByteTxRx(port, 1, 56)[1] == SCS_RX_CORRUPT
    assert ph.read2ByteTxRx(port, 1, 56) == (2048, SCS_SUCCESS, 0)


def test_a_drop_inside_a_sync_read_fails_that_read(p2):
    emu, port, ph = p2("drop@1")  # the whole packet: all three replies
    sr = GroupSyncRead(port, ph, 132, 4)
    for sid in (1, 2, 3):
        sr.addParam(sid)
    assert sr.txRxPacket() == COMM_RX_TIMEOUT
    assert emu.counters["dropped"] == 3
    assert sr.txRxPacket() == COMM_SUCCESS


def test_rates_are_reproducible_through_the_sdk(p2):
    def run():
        emu, port, ph = p2("drop=0.15,corrupt=0.15,seed=5", n=1)
        return [ph.ping(port, 1)[1] for _ in range(16)], dict(emu.counters)

    (first, c1), (second, c2) = run(), run()
    assert first == second
    assert first.count(COMM_RX_TIMEOUT) == c1["dropped"] > 0
    assert first.count(COMM_RX_CORRUPT) == c1["corrupted"] > 0
    assert (c1["dropped"], c1["corrupted"]) == (c2["dropped"], c2["corrupted"])


def test_dead_servo_from_packet_n(p2):
    emu, port, ph = p2("dead=2@3")
    assert ph.ping(port, 2)[1] == COMM_SUCCESS
    assert ph.ping(port, 2)[1] == COMM_SUCCESS
    assert ph.ping(port, 2)[1] == COMM_RX_TIMEOUT  # packet 3
    assert ph.ping(port, 1)[1] == COMM_SUCCESS
    assert ph.write1ByteTxRx(port, 2, 65, 1)[0] == COMM_RX_TIMEOUT
    assert emu.servo(2).reg("led") == 0  # a dead servo does not obey either
    emu.kill(2, dead=False)
    assert ph.ping(port, 2)[1] == COMM_SUCCESS


def test_dead_servo_from_time_t(p2, clock):
    emu, port, ph = p2("dead=3@5s", clock=clock)
    assert ph.ping(port, 3)[1] == COMM_SUCCESS
    clock.advance(5.5)
    assert ph.ping(port, 3)[1] == COMM_RX_TIMEOUT
    assert emu.servo(3).dead


def test_p2_overload_sets_alert_and_hardware_error_and_turns_torque_off(p2):
    emu, port, ph = p2("overload=1@3")
    assert ph.write1ByteTxRx(port, 1, 64, 1) == (COMM_SUCCESS, 0)
    assert ph.read1ByteTxRx(port, 1, 64) == (1, COMM_SUCCESS, 0)
    assert ph.read1ByteTxRx(port, 1, 64) == (0, COMM_SUCCESS, 0x80)  # packet 3: Shutdown took torque off
    assert ph.read1ByteTxRx(port, 1, 70) == (0x20, COMM_SUCCESS, 0x80)  # Hardware Error Status: overload
    assert ph.ping(port, 1) == (1200, COMM_SUCCESS, 0x80)
    assert ph.write1ByteTxRx(port, 1, 64, 1) == (COMM_SUCCESS, 0x80)
    assert ph.read1ByteTxRx(port, 1, 64) == (0, COMM_SUCCESS, 0x80)  # stays off until a reboot
    assert ph.read1ByteTxRx(port, 2, 70) == (0, COMM_SUCCESS, 0)  # the others are fine
    assert ph.reboot(port, 1) == (COMM_SUCCESS, 0x80)  # the status goes out before the reboot
    assert ph.read1ByteTxRx(port, 1, 70) == (0, COMM_SUCCESS, 0)
    assert ph.write1ByteTxRx(port, 1, 64, 1) == (COMM_SUCCESS, 0)
    assert emu.servo(1).torque


def test_p2_overheat_not_in_shutdown_keeps_torque(emulator, dxl_port):
    spec = EmulatedServoSpec(1, "xl330-m288", registers={"shutdown": 0x20})  # overload only
    emu = emulator([spec], "dynamixel2")
    port, ph = dxl_port(emu.port), PacketHandler(2.0)
    assert ph.write1ByteTxRx(port, 1, 64, 1) == (COMM_SUCCESS, 0)
    emu.trigger(1, "overheat")
    assert ph.read1ByteTxRx(port, 1, 70) == (0x04, COMM_SUCCESS, 0x80)
    assert ph.read1ByteTxRx(port, 1, 146) == (85, COMM_SUCCESS, 0x80)
    assert ph.read1ByteTxRx(port, 1, 64) == (1, COMM_SUCCESS, 0x80)


@pytest.mark.parametrize(
    ("protocol", "model", "handler", "torque", "temperature"),
    [("dynamixel1", "ax-12a", lambda: PacketHandler(1.0), 24, 43), ("feetech-scs", "scs0009", None, 40, 63)],
)
def test_p1_and_feetech_error_bits(
    emulator, dxl_port, scs_port, protocol, model, handler, torque, temperature
):
    emu = emulator((2, model), protocol, faults="overheat=1@2,overload=2@2")
    if handler is None:
        port, ph = scs_port(emu.port), ScsPacketHandler(1)
    else:
        port, ph = dxl_port(emu.port), handler()
    assert ph.write1ByteTxRx(port, 1, torque, 1) == (COMM_SUCCESS, 0)
    assert ph.read1ByteTxRx(port, 1, torque) == (0, COMM_SUCCESS, 0x04)  # overheating, torque off
    assert ph.read1ByteTxRx(port, 1, temperature) == (85, COMM_SUCCESS, 0x04)
    assert ph.read1ByteTxRx(port, 2, torque) == (0, COMM_SUCCESS, 0x20)  # overload
    emu.clear_fault(2)
    assert ph.read1ByteTxRx(port, 2, torque) == (0, COMM_SUCCESS, 0)


def test_late_reply_arrives_after_the_sdk_gave_up(p2):
    emu, port, ph = p2("late@2,late_ms=50")
    assert ph.ping(port, 1)[1] == COMM_SUCCESS
    assert ph.ping(port, 1)[1] == COMM_RX_TIMEOUT
    assert emu.wait_until(lambda: emu.counters["replies"] == 2, timeout=2.0)
    time.sleep(0.02)
    assert emu.counters["late"] == 1
    assert ph.ping(port, 1)[1] == COMM_SUCCESS  # the DXL SDK discards the stale reply before sending


def test_vanish_closes_the_port(p2):
    emu, port, ph = p2("vanish@3")
    path = emu.port
    assert ph.ping(port, 1)[1] == COMM_SUCCESS
    assert ph.ping(port, 1)[1] == COMM_SUCCESS
    with pytest.raises(serial.SerialException):
        ph.ping(port, 1)
    emu.join(2.0)
    assert emu.vanished and not emu.running
    assert not os.path.exists(path)
    with pytest.raises(serial.SerialException):
        serial.Serial(path)


def test_vanish_on_demand(p2):
    emu, port, ph = p2(None)
    assert ph.ping(port, 1)[1] == COMM_SUCCESS
    emu.vanish()
    assert emu.vanished and not os.path.exists(emu.port)
    emu.stop()  # still safe


def test_a_heating_servo_warms_over_time_then_reports_overheating(emulator, clock, dxl_port):
    """heat=ID@WHEN: the present temperature rises by HEAT_RATE_C_S from where it was; at the
    overheat temperature the firmware sets its overheating bit (and Shutdown turns torque off)."""
    from bridge.emulator.servo import HEAT_RATE_C_S, OVERHEAT_TEMPERATURE

    assert str(parse_faults("heat=3@2.5s").events[0]) == "heat=3@2.5s"
    emu = emulator((1, "xl330-m288"), "dynamixel2", clock=clock, faults="heat=1@3")
    port, ph = dxl_port(emu.port), PacketHandler(2.0)
    emu.servo(1).set_reg("present_temperature", 40)
    assert ph.write1ByteTxRx(port, 1, 64, 1) == (COMM_SUCCESS, 0)  # packet 1
    assert ph.read1ByteTxRx(port, 1, 146) == (40, COMM_SUCCESS, 0)  # packet 2
    assert ph.read1ByteTxRx(port, 1, 146) == (40, COMM_SUCCESS, 0)  # packet 3: the heat-up starts
    clock.advance(1.0)
    assert ph.read1ByteTxRx(port, 1, 146) == (int(40 + HEAT_RATE_C_S), COMM_SUCCESS, 0)
    clock.advance((OVERHEAT_TEMPERATURE - 40) / HEAT_RATE_C_S)
    assert ph.read1ByteTxRx(port, 1, 146) == (OVERHEAT_TEMPERATURE, COMM_SUCCESS, 0x80)
    assert ph.read1ByteTxRx(port, 1, 70) == (0x04, COMM_SUCCESS, 0x80)  # overheating
    assert ph.read1ByteTxRx(port, 1, 64) == (0, COMM_SUCCESS, 0x80)  # XL330 Shutdown 53 has bit 2
