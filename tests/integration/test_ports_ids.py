"""Ports and IDs: ``ports`` (pyserial's list, injected here), ``ports --find`` (unplug to find),
``scan --baud all`` and ``setup-servo`` against the emulator, whose servos answer only at the speed
their Baud Rate register says, move to a new ID or baud when it is written, and apply the Dynamixel
homing offset as the firmware does."""

from __future__ import annotations

import io
import json

import pytest

from bridge import ports
from bridge.buses.registry import create_bus
from bridge.cli import main
from bridge.emulator import EmulatedServoSpec, Emulator
from bridge.ports import PortInfo, find_port
from sim.infra.errors import ConfigError

ADAPTER = PortInfo("/dev/ttyUSB0", "USB <-> Serial Converter", "USB VID:PID=0403:6014 SER=FT1", "FTDI", "FT1")
OTHER = PortInfo("/dev/ttyS0", "n/a", "PNP0501")


def _lister(*answers):
    calls = iter(answers)
    return lambda: next(calls)


def test_find_port_names_the_one_that_went_away():
    lines = []
    asked = []
    got = find_port(_lister([OTHER, ADAPTER], [OTHER]), asked.append, lines.append)
    assert got == ADAPTER and len(asked) == 1 and "Unplug" in asked[0]
    assert lines[-1].startswith(
        "The adapter is on /dev/ttyUSB0  USB <-> Serial Converter [USB VID:PID=0403:6014"
    )


@pytest.mark.parametrize(
    ("before", "after", "fragment"),
    [
        ([OTHER, ADAPTER], [OTHER, ADAPTER], "no port went away"),
        ([OTHER, ADAPTER], [], "2 ports went away (/dev/ttyS0, /dev/ttyUSB0)"),
        ([], [], "no serial ports found"),
    ],
)
def test_find_port_refuses_when_it_cannot_tell(before, after, fragment):
    with pytest.raises(ConfigError, match=fragment.replace("(", r"\(").replace(")", r"\)")):
        find_port(_lister(before, after), lambda _: None, lambda _: None)


def test_ports_lists_and_finds_on_the_command_line(monkeypatch, capsys):
    monkeypatch.setattr(ports, "list_ports", lambda: [OTHER, ADAPTER])
    assert main(["ports"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out == [
        "/dev/ttyS0  [PNP0501]",
        "/dev/ttyUSB0  USB <-> Serial Converter [USB VID:PID=0403:6014 SER=FT1]",
    ]
    assert main(["ports", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)[1]["manufacturer"] == "FTDI"
    monkeypatch.setattr(ports, "list_ports", _lister([OTHER, ADAPTER], [OTHER]))
    monkeypatch.setattr("sys.stdin", io.StringIO("\n"))
    assert main(["ports", "--find"]) == 0
    assert "The adapter is on /dev/ttyUSB0" in capsys.readouterr().out


def test_ports_lists_real_ports_through_pyserial():
    listed = ports.list_ports()  # whatever this machine has (often nothing): real PortInfo records
    assert all(isinstance(p, PortInfo) and p.device for p in listed)


def _scan(capsys, protocol, port, ids):
    assert (
        main(["scan", "--port", port, "--protocol", protocol, "--baud", "all", "--ids", ids, "--json"]) == 0
    )
    return [(r["baud"], r["id"], r["model"]) for r in json.loads(capsys.readouterr().out)]


def test_scan_baud_all_finds_servos_at_every_speed(capsys):
    specs = [
        EmulatedServoSpec(1, "xl330-m288", registers={"baud_rate": 1}),  # 57600, the factory default
        EmulatedServoSpec(2, "xl330-m288"),  # the emulator's 1 Mbaud
        EmulatedServoSpec(3, "xc330-m288", registers={"baud_rate": 6}),  # 4 Mbaud (LEAP)
    ]
    with Emulator(specs, "dynamixel2") as emu:
        assert _scan(capsys, "dynamixel2", emu.port, "1-3") == [
            (57600, 1, "xl330-m288"),
            (1000000, 2, "xl330-m288"),
            (4000000, 3, "xc330-m288"),
        ]


def test_scan_baud_all_on_feetech_includes_speeds_without_a_termios_constant(capsys):
    specs = [EmulatedServoSpec(1, "sts3215"), EmulatedServoSpec(2, "sts3215", registers={"baud_rate": 3})]
    with Emulator(specs, "feetech-sts") as emu:
        assert _scan(capsys, "feetech-sts", emu.port, "1-2") == [
            (128000, 2, "sts3215"),
            (1000000, 1, "sts3215"),
        ]


def test_setup_servo_readdresses_the_lone_servo_and_checks_it(capsys):
    specs = [EmulatedServoSpec(1, "xl330-m288", registers={"baud_rate": 1})]  # out of the box
    with Emulator(specs, "dynamixel2") as emu:
        args = ["setup-servo", "--port", emu.port, "--protocol", "dynamixel2", "--id", "7"]
        assert main([*args, "--baud", "1000000", "--return-delay", "0", "--ids", "1"]) == 0
        out = capsys.readouterr().out
        assert "servo 1 (xl330-m288) at 57600 baud is now ID 7 at 1000000 baud" in out
        assert emu.ids == [7]
        servo = emu.servo(7)
        assert (servo.reg("id"), servo.reg("baud_rate"), servo.reg("return_delay_time")) == (7, 3, 0)
        with create_bus("dynamixel2", emu.port, 1_000_000, {}) as bus:
            assert [sid for sid, _, _ in bus.scan([1, 7])] == [7]


def test_setup_servo_on_feetech_unlocks_and_locks_the_eeprom(capsys):
    with Emulator([EmulatedServoSpec(1, "sts3215")], "feetech-sts") as emu:
        args = [
            "setup-servo",
            "--port",
            emu.port,
            "--protocol",
            "feetech-sts",
            "--id",
            "5",
            "--baud",
            "500000",
        ]
        assert main([*args, "--search-baud", "1000000", "--ids", "1"]) == 0
        assert emu.ids == [5]
        servo = emu.servo(5)
        assert (servo.reg("baud_rate"), servo.reg("lock")) == (1, 1)
        order = [(w.address, w.data) for w in servo.writes if w.address in (5, 6, 55)]
        assert order == [(55, b"\x00"), (5, b"\x05"), (6, b"\x01"), (55, b"\x01")]
    capsys.readouterr()


def test_setup_servo_refuses_when_more_than_one_answers(capsys):
    specs = [
        EmulatedServoSpec(1, "xl330-m288"),
        EmulatedServoSpec(2, "xl330-m288", registers={"baud_rate": 1}),
    ]
    with Emulator(specs, "dynamixel2") as emu:
        args = ["setup-servo", "--port", emu.port, "--protocol", "dynamixel2", "--id", "9", "--ids", "1-2"]
        assert main(args) == 2
        err = capsys.readouterr().err
        assert "2 servos answer (ID 2 at 57600 baud, ID 1 at 1000000 baud)" in err
        assert "nothing was written" in err
        assert all(not s.writes for s in emu.servos) and emu.ids == [1, 2]
        assert (
            main(["setup-servo", "--port", emu.port, "--protocol", "dynamixel2", "--id", "9", "--ids", "5"])
            == 1
        )


def test_the_dynamixel_homing_offset_moves_the_reading_as_the_firmware_does():
    with Emulator([EmulatedServoSpec(1, "xl330-m288", initial_position=1000)], "dynamixel2") as emu:
        with create_bus("dynamixel2", emu.port, 1_000_000, {1: "xl330-m288"}) as bus:
            assert bus.read_positions()[1].value == 1000
            bus.write_register(1, "homing_offset", 300)
            assert bus.read_positions()[1].value == 1300  # Present Position = Actual + Homing Offset
            emu.set_position(1, 4000)  # the shaft turned by hand: the reading is not wrapped
            assert bus.read_positions()[1].value == 4300
            bus.write_register(1, "homing_offset", -200)
            assert bus.read_positions()[1].value == 3800


def test_every_id_is_found_with_one_broadcast_ping_per_baud():
    from bridge.ports import scan_bauds

    specs = [EmulatedServoSpec(i, "xl330-m288") for i in (3, 17, 200)]
    with Emulator(specs, "dynamixel2") as emu:
        before = emu.counters["packets"]
        found = scan_bauds("dynamixel2", emu.port, [1_000_000], None)
        assert [(f.id, f.model) for f in found] == [
            (3, "xl330-m288"),
            (17, "xl330-m288"),
            (200, "xl330-m288"),
        ]
        assert emu.counters["packets"] - before == 1  # one PING to 0xFE, not 253
        # and setup-servo finds a lone servo the same way, whatever its ID
        emu.kill(3)
        emu.kill(17)
        assert main(["setup-servo", "--port", emu.port, "--protocol", "dynamixel2", "--id", "4",
                     "--search-baud", "1000000"]) == 0  # fmt: skip
        assert 4 in emu.ids and 200 not in emu.ids


def test_feetech_finds_every_id_with_one_broadcast_ping_then_asks_each_its_model():
    from bridge.ports import scan_bauds

    specs = [EmulatedServoSpec(i, "scs0009") for i in (2, 11, 18)]
    with Emulator(specs, "feetech-scs") as emu:
        found = scan_bauds("feetech-scs", emu.port, [1_000_000], None)
        assert [(f.id, f.model) for f in found] == [(2, "scs0009"), (11, "scs0009"), (18, "scs0009")]
        assert sum(s.counters["pings"] for s in emu.servos) == 6  # the broadcast, then one each
