"""Emulators built from the shipped hand files."""

from __future__ import annotations

import pytest
from scservo_sdk import COMM_SUCCESS, PacketHandler

from bridge.emulator import Emulator
from bridge.errors import HandFileError
from bridge.handfile import load_hand


@pytest.mark.parametrize(
    ("name", "protocol", "n"),
    [
        ("sim25", "dynamixel2", 25),
        ("mock25", "dynamixel2", 25),
        ("differential8", "feetech-scs", 8),
        ("tendon5", "feetech-sts", 5),
    ],
)
def test_from_hand(name, protocol, n):
    hand = load_hand(name)
    emu = Emulator.from_hand(hand)
    assert emu.protocol == protocol and len(emu.ids) == n
    bus = next(iter(hand.buses.values()))
    assert emu.baud == bus.baud
    for s in hand.servos:
        servo = emu.servo(s.id)
        cal = s.calibration
        assert servo.limits == (min(cal.min, cal.max), max(cal.min, cal.max))
        assert servo.limits[0] <= servo.position <= servo.limits[1]
        assert servo.model is s.model and servo.spec.joint == s.label


def test_from_hand_answers_over_the_sdk(scs_port):
    with Emulator.from_hand(load_hand("differential8")) as emu:
        port, ph = scs_port(emu.port), PacketHandler(1)
        assert ph.ping(port, 8) == (1284, COMM_SUCCESS, 0)


def test_from_hand_unknown_bus():
    # the hand file's own check: the same error (and message) as `drive --bus nope`
    with pytest.raises(HandFileError, match="no bus 'nope'"):
        Emulator.from_hand(load_hand("sim25"), "nope")
