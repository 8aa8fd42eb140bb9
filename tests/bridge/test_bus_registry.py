"""The bus registry, the Bus constructor's checks, and the error types buses raise."""

from __future__ import annotations

import errno
import subprocess
import sys

import pytest

from bridge.buses.base import Bus, Reading, fresh_values
from bridge.buses.mock import MockBus
from bridge.buses.registry import BUSES, PROTOCOL_CHOICES, bus_class, create_bus, open_bus
from bridge.buses.serialport import port_error
from bridge.errors import BridgeError, BusError, BusTimeoutError, PortError, SafetyError
from bridge.servo_models import PROTOCOLS


def test_every_protocol_has_a_backend_and_the_choices_match():
    assert set(BUSES) == set(PROTOCOLS)
    assert PROTOCOL_CHOICES == tuple(BUSES)
    for name in BUSES:
        cls = bus_class(name)
        assert issubclass(cls, Bus) and cls.protocol == name


def test_unknown_protocol_lists_the_valid_ones():
    with pytest.raises(BusError) as info:
        bus_class("canbus")
    for name in BUSES:
        assert name in str(info.value)


def test_importing_bridge_and_the_registry_imports_no_sdk():
    code = (
        "import sys, bridge, bridge.buses.registry, bridge.buses.mock\n"
        "bad = [m for m in ('dynamixel_sdk', 'scservo_sdk', 'serial') if m in sys.modules]\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_create_bus_is_closed_and_open_bus_is_open():
    servos = {1: "xl330-m288"}
    bus = create_bus("mock", "mock", 1_000_000, servos)
    assert isinstance(bus, MockBus) and not bus.is_open
    with open_bus("mock", "mock", 1_000_000, servos, retries=5) as bus:
        assert bus.is_open and bus.retries == 5
    assert not bus.is_open


def test_constructor_refuses_models_of_another_protocol_and_bad_ids():
    dxl2 = bus_class("dynamixel2")
    with pytest.raises(BusError, match="servo 3 is a sts3215, which speaks feetech-sts"):
        dxl2("/dev/null", 1_000_000, {3: "sts3215"})
    with pytest.raises(BusError, match=r"outside dynamixel2's IDs 0\.\.252"):
        dxl2("/dev/null", 1_000_000, {253: "xl330-m288"})
    with pytest.raises(KeyError, match="unknown servo model"):
        MockBus("mock", 1_000_000, {1: "xl999"})


def test_constructor_checks_the_budget_and_safe_ranges():
    with pytest.raises(BusError, match="retries"):
        MockBus("mock", 1, {1: "ax-12a"}, retries=-1)
    with pytest.raises(BusError, match="timeout_s"):
        MockBus("mock", 1, {1: "ax-12a"}, timeout_s=0)
    with pytest.raises(SafetyError, match=r"servo 1: safe range 0\.\.2000"):
        MockBus("mock", 1, {1: "ax-12a"}, safe_ranges={1: (0, 2000)})  # AX-12A stops at 1023
    with pytest.raises(SafetyError, match=r"600\.\.500"):
        MockBus("mock", 1, {1: "ax-12a"}, safe_ranges={1: (600, 500)})
    with pytest.raises(BusError, match="not on this bus"):
        MockBus("mock", 1, {1: "ax-12a"}, safe_ranges={2: (0, 10)})


def test_default_budget_is_not_zero():
    assert MockBus("mock", 1, {}).retries == 2


def test_error_types_subclass_the_stdlib_ones():
    assert issubclass(PortError, BusError) and issubclass(PortError, OSError)
    assert issubclass(BusTimeoutError, TimeoutError) and issubclass(BusError, BridgeError)
    err = BusTimeoutError("servo 3 silent", servo_id=3)
    err.joint = "index_mcp"  # the drive loop names the joint later
    assert (err.servo_id, err.joint) == (3, "index_mcp")


@pytest.mark.parametrize(
    "code, words",
    [
        (errno.ENOENT, "plugged in"),
        (errno.EACCES, "dialout"),
        (errno.EBUSY, "another program"),
        (errno.EAGAIN, "another program"),
    ],
)
def test_port_error_gives_port_reason_and_hint(code, words):
    err = port_error("/dev/ttyUSB0", OSError(code, "x"))
    assert isinstance(err, PortError) and err.errno == code
    text = str(err)
    assert text.startswith("cannot use port /dev/ttyUSB0: ") and words in text and "\n" not in text


def test_port_error_recognises_pyserials_lock_message():
    class SerialLikeError(OSError):
        pass

    err = port_error("/dev/pts/3", SerialLikeError("Could not exclusively lock port /dev/pts/3: [Errno 11]"))
    assert "another program" in str(err)


def test_fresh_values_drops_failed_reads():
    readings = {1: Reading(5, True, 1.0), 2: Reading(None, False, None, error="no reply")}
    assert fresh_values(readings) == {1: 5}
