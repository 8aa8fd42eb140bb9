"""Servo setup from the hand file, over the real SDK buses and the emulator's firmware rules: written
at start with torque off, verified by reading back, equal values not rewritten, Feetech's EEPROM lock
cleared and set again, ``--no-setup`` skipping it, and every refusal naming the servo ID, its joint,
the register and the value."""

from __future__ import annotations

import pytest
from test_faults_drive import DT, DXL5, sweep

from bridge.buses.mock import ManualClock
from bridge.buses.registry import create_bus
from bridge.drive import DriveConfig, DriveFaultError, Driver, bus_for
from bridge.emulator import EmulatedServoSpec, Emulator
from bridge.errors import BusError, HandFileError
from bridge.handfile import load_hand, parse_hand
from bridge.sources import ReplaySource

LEAP_LIKE = DXL5.replace(
    "buses:",
    "setup: {operating_mode: 5, goal_current: 350, position_p_gain: 600, position_d_gain: 200,\n"
    "        return_delay_time: 0}\nbuses:",
).replace(
    "name: index_mcp, joints: {index_proximal_x: 1.0},",
    "name: index_mcp, joints: {index_proximal_x: 1.0}, setup: {position_p_gain: 450},",
)


def _drive(hand, emu, cycles=10, **config):
    hand = hand.with_port(emu.port)
    buses = {name: bus_for(hand, name) for name in hand.buses}
    driver = Driver(
        hand, buses, ReplaySource(sweep(hand, cycles), DT), config=DriveConfig(realtime=False, **config)
    )
    return driver


def _writes_at(servo, address):
    return [w for w in servo.writes if w.address == address]


def test_setup_is_written_with_torque_off_verified_and_not_rewritten_when_equal():
    hand = parse_hand(LEAP_LIKE, "leap-like.yaml")
    assert dict(hand.servo(1).setup)["position_p_gain"] == 450  # the servo's own over the file's
    assert dict(hand.servo(2).setup)["position_p_gain"] == 600
    with Emulator.from_hand(hand, clock=ManualClock(5.0)) as emu:
        first = _drive(hand, emu).run()
        for s in emu.servos:
            assert s.reg("operating_mode") == 5 and s.reg("goal_current") == 350
            assert s.reg("position_d_gain") == 200 and s.reg("return_delay_time") == 0
            assert s.reg("position_p_gain") == (450 if s.id == 1 else 600)
            # the EEPROM item went in while torque was off (the firmware refuses it otherwise)
            (mode_write,) = _writes_at(s, 11)
            assert mode_write.result.value == "ok"
        assert first.setup_writes == [
            "operating_mode 3 -> 5: servos 1-5",
            "goal_current 0 -> 350: servos 1-5",
            "position_p_gain 400 -> 450: servo 1",
            "position_p_gain 400 -> 600: servos 2-5",
            "position_d_gain 0 -> 200: servos 1-5",
            "return_delay_time 250 -> 0: servos 1-5",
        ]
        # a second start finds every value equal: nothing is written again (EEPROM wears)
        second = _drive(hand, emu).run()
        assert second.setup_writes == [] and second.stopped_by == "end"
        assert all(len(_writes_at(s, 11)) == 1 and len(_writes_at(s, 9)) == 1 for s in emu.servos)


def test_no_setup_writes_nothing():
    hand = parse_hand(LEAP_LIKE, "leap-like.yaml")
    with Emulator.from_hand(hand, clock=ManualClock(5.0)) as emu:
        result = _drive(hand, emu, setup=False).run()
        assert result.setup_writes == [] and result.stopped_by == "end"
        assert all(s.reg("operating_mode") == 3 and not _writes_at(s, 11) for s in emu.servos)


def test_the_emulated_firmware_refuses_eeprom_writes_while_torque_is_on():
    with Emulator([EmulatedServoSpec(1, "xc330-m288")], "dynamixel2") as emu:
        with create_bus("dynamixel2", emu.port, 1_000_000, {1: "xc330-m288"}) as bus:
            bus.set_torque([1], True)
            with pytest.raises(BusError, match="refused operating_mode=5"):
                bus.write_register(1, "operating_mode", 5)
            assert emu.servo(1).reg("operating_mode") == 3
            bus.write_register(1, "goal_current", 200)  # RAM: fine with torque on
            bus.set_torque([1], False)
            bus.write_register(1, "operating_mode", 5)
            assert emu.servo(1).reg("operating_mode") == 5


def test_a_refused_setup_write_names_the_servo_joint_register_and_value():
    """Servo 2's Current Limit was lowered to 300 mA: its firmware refuses a Goal Current of 350 (a
    Data Limit error), and the start stops before torque goes on, naming all four."""
    hand = parse_hand(LEAP_LIKE, "leap-like.yaml")
    specs = [
        EmulatedServoSpec(s.id, "xl330-m288", registers={"current_limit": 300} if s.id == 2 else {})
        for s in hand.servos
    ]
    with Emulator(specs, "dynamixel2", clock=ManualClock(5.0)) as emu:
        with pytest.raises(DriveFaultError) as err:
            _drive(hand, emu).run()
        assert not any(s.torque for s in emu.servos)
        assert all(len(s.goal_writes) == 0 for s in emu.servos)  # nothing moved
        assert emu.servo(2).reg("goal_current") == 0
    message = str(err.value)
    assert message.startswith("servo 2 (index_intermediate_x): setup goal_current = 350 refused")
    assert "data limit" in message.lower()
    assert err.value.servo_id == 2 and err.value.joint == "index_intermediate_x"


def test_the_emulated_firmware_refuses_values_outside_an_items_table():
    with Emulator([EmulatedServoSpec(1, "xc330-m288")], "dynamixel2") as emu:
        with create_bus("dynamixel2", emu.port, 1_000_000, {1: "xc330-m288"}) as bus:
            with pytest.raises(BusError, match=r"refused operating_mode=2: .*range"):
                bus.write_register(1, "operating_mode", 2)  # no mode 2 on X series
            with pytest.raises(BusError, match=r"refused goal_current=2400: .*limit"):
                bus.write_register(1, "goal_current", 2400)  # above its Current Limit, 2352 mA
            bus.write_register(1, "goal_current", -2352)
            assert emu.servo(1).reg("goal_current") == -2352 and emu.servo(1).reg("operating_mode") == 3


def test_feetech_setup_unlocks_the_eeprom_and_locks_it_again():
    hand = load_hand("tendon5")
    text = hand.text.replace("servos:", "setup: {p_coefficient: 16, return_delay_time: 0}\nservos:", 1)
    hand = parse_hand(text, "tendon5.yaml")
    with Emulator.from_hand(hand, clock=ManualClock(5.0)) as emu:
        result = _drive(hand, emu).run()
        assert result.stopped_by == "end"
        for s in emu.servos:
            assert s.reg("p_coefficient") == 16 and s.reg("lock") == 1
            seq = [(w.address, w.data) for w in s.writes if w.address in (21, 55, 7)]
            # lock 0, P coefficient 16, lock 1; return delay already 0 on STS: not rewritten
            assert seq == [(55, b"\x00"), (21, b"\x10"), (55, b"\x01")]
        assert result.setup_writes == ["p_coefficient 32 -> 16: servos 1-5"]


@pytest.mark.parametrize(
    ("setup", "field", "fragment"),
    [
        ("{speed: 3}", "setup.speed", "not a setup register; setup takes: operating_mode"),
        (
            "{goal_current: 100}",
            "setup.goal_current",
            "servo 1 (index_mcp: index_proximal_x): xl430-w250 has no register goal_current "
            "(cannot set it to 100)",
        ),
        (
            "{operating_mode: 300}",
            "setup.operating_mode",
            "servo 1 (index_mcp: index_proximal_x): operating_mode = 300 does not fit",
        ),
        ("{operating_mode: fast}", "setup.operating_mode", "must be an integer"),
        (
            "{operating_mode: 0}",
            "setup.operating_mode",
            "operating_mode = 0 is not a value the xl430-w250 takes (1, 3, 4, 16)",
        ),
    ],
)
def test_bad_setup_values_are_named_with_their_line(setup, field, fragment):
    text = DXL5.replace("buses:", f"setup: {setup}\nbuses:").replace("xl330-m288", "xl430-w250")
    with pytest.raises(HandFileError) as info:
        parse_hand(text, "hand.yaml")
    lines = str(info.value).splitlines()
    assert any(
        line.startswith("hand.yaml:3: ") and f" {field}: " in line and fragment in line for line in lines
    ), lines


def test_a_reboot_keeps_the_eeprom_setup_and_resets_the_ram():
    import time

    with Emulator([EmulatedServoSpec(1, "xc330-m288", initial_position=1500)], "dynamixel2") as emu:
        with create_bus("dynamixel2", emu.port, 1_000_000, {1: "xc330-m288"}) as bus:
            bus.write_register(1, "operating_mode", 5)  # EEPROM
            bus.write_register(1, "homing_offset", 100)  # EEPROM
            bus.write_register(1, "goal_current", 300)  # RAM
            assert bus.read_positions()[1].value == 1600
        servo = emu.servo(1)
        servo.reboot(time.monotonic())
        assert (servo.reg("operating_mode"), servo.reg("homing_offset"), servo.reg("goal_current")) == (
            5,
            100,
            0,
        )
        assert servo.reg("present_position") == 1600  # the shaft did not move, the offset still applies
