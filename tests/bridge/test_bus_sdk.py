"""The SDK buses without an emulator: the exact bytes they put on a pty (checked against the captures
in docs/protocols.md), the Feetech byte-order global, ports as URLs, and missing/busy ports."""

from __future__ import annotations

import os
import pty
import select
import time
import tty

import pytest

from bridge.buses.registry import bus_class, create_bus
from bridge.errors import BusError, PortError

serial = pytest.importorskip("serial")


@pytest.fixture
def wire():
    """A pty: yields (slave path, read_master) where read_master() returns what the bus sent."""
    master, slave = pty.openpty()
    tty.setraw(slave)
    path = os.ttyname(slave)

    def read_master(timeout: float = 1.0) -> bytes:
        out = b""
        while select.select([master], [], [], timeout if not out else 0.05)[0]:
            out += os.read(master, 4096)
        return out

    yield path, read_master
    os.close(master)
    os.close(slave)


def _checksum(body: bytes) -> int:
    return ~sum(body) & 0xFF


def test_dynamixel2_sync_write_bytes_match_the_sdk_capture(wire):
    path, sent = wire
    with create_bus("dynamixel2", path, 1_000_000, {1: "xl330-m288", 2: "xl330-m288"}) as bus:
        bus.write_goals({1: 150, 2: 170})
        assert sent() == bytes.fromhex(
            "ff ff fd 00 fe 11 00 83 74 00 04 00 01 96 00 00 00 02 aa 00 00 00 82 87"
        )
        assert bus.stats.bytes_written == 24 and bus.stats.packets_sent == 1


def test_dynamixel1_sync_write_bytes_match_the_sdk_capture(wire):
    path, sent = wire
    with create_bus("dynamixel1", path, 1_000_000, {1: "ax-12a", 2: "ax-12a"}) as bus:
        bus.write_goals({1: 0x200, 2: 0x3FF})
        assert sent() == bytes.fromhex("ff ff fe 0a 83 1e 02 01 00 02 02 ff 03 4d")


def test_feetech_sts_sync_write_bytes_match_the_sdk_capture(wire):
    path, sent = wire
    with create_bus("feetech-sts", path, 1_000_000, {1: "sts3215", 2: "sts3215"}) as bus:
        bus.write_goals({1: 0x0800, 2: 0x07FF})
        assert sent() == bytes.fromhex("ff ff fe 0a 83 2a 02 01 00 08 02 ff 07 37")


def _scs_sync_write(goals: dict[int, int]) -> bytes:
    params = bytes([0x2A, 2]) + b"".join(bytes([sid]) + v.to_bytes(2, "big") for sid, v in goals.items())
    body = bytes([0xFE, len(params) + 2, 0x83]) + params
    return b"\xff\xff" + body + bytes([_checksum(body)])


def test_sts_and_scs_buses_in_one_process_keep_their_own_byte_order(wire):
    """The SDK's byte order is a module global; these buses must not depend on it."""
    import scservo_sdk.scservo_def as scs_def

    sts_path, sts_sent = wire
    master, slave = pty.openpty()
    tty.setraw(slave)
    try:
        sts = create_bus("feetech-sts", sts_path, 1_000_000, {1: "sts3215"}).open()
        scs = create_bus("feetech-scs", os.ttyname(slave), 1_000_000, {1: "scs0009"}).open()
        for end in (0, 1, 0):
            scs_def.SCS_SETEND(end)  # whatever another library did to the global
            sts.write_goals({1: 0x0102})
            scs.write_goals({1: 0x0102})
            assert sts_sent()[8:10] == b"\x02\x01"  # little-endian
            assert os.read(master, 64) == _scs_sync_write({1: 0x0102})  # big-endian
        sts.close()
        scs.close()
    finally:
        scs_def.SCS_SETEND(0)
        os.close(master)
        os.close(slave)


def test_ports_may_be_pyserial_urls():
    bus = create_bus("dynamixel2", "loop://", 1_000_000, {1: "xl330-m288"}, timeout_s=0.002)
    with bus:
        bus.write_goals({1: 2048})  # a sync write expects no answer: nothing comes back to compare
        assert bus.stats.bytes_written == 14 + 5


@pytest.mark.parametrize(
    ("protocol", "model"),
    [
        ("dynamixel2", "xl330-m288"),
        ("dynamixel1", "ax-12a"),
        ("feetech-sts", "sts3215"),
        ("feetech-scs", "scs0009"),
    ],
)
def test_an_echo_is_named_as_an_echo(protocol, model):
    """``loop://`` (or a half-duplex adapter without echo suppression) returns every packet sent: a
    ping or a read hears its own request. That is said, not taken for a servo (model number 515)."""
    with create_bus(protocol, "loop://", 1_000_000, {1: model}, timeout_s=0.002) as bus:
        with pytest.raises(PortError, match=r"^port loop://: an echo came back: .*half-duplex adapter"):
            bus.ping(1, retries=0)
    with create_bus(protocol, "loop://", 1_000_000, {1: model}, timeout_s=0.002) as bus:
        with pytest.raises(PortError, match="an echo came back"):
            bus.read_positions()


def test_reads_without_an_answer_are_not_fresh(wire):
    """On a line where nothing answers: no valid status, nothing fresh, and no echo reported."""
    path, read_master = wire
    with create_bus("dynamixel2", path, 1_000_000, {1: "xl330-m288"}, timeout_s=0.002, retries=1) as bus:
        r = bus.read_positions()[1]
        assert not r.ok and r.value is None and r.attempts == 2 and "reply" in r.error
        assert bus.stats.retries == 1 and bus.stats.read_failures[1] == 1
    assert read_master()  # the requests did go out


@pytest.mark.parametrize("protocol", ["dynamixel2", "feetech-sts"])
def test_waiting_for_a_reply_sleeps_instead_of_spinning(wire, protocol):
    """The SDKs' receive loops poll the port until their timer runs out; ours waits in select, so a
    reply wait costs no CPU and leaves Python's GIL to the program's other threads (a spinning
    reader hands it over only every 5 ms, which made replies from a thread in the same process --
    the emulator in the tests -- miss their timeout)."""
    path, _ = wire
    model = "xl330-m288" if protocol == "dynamixel2" else "sts3215"
    with create_bus(protocol, path, 1_000_000, {1: model}, timeout_s=0.06, retries=0) as bus:
        wall, cpu = time.perf_counter(), time.thread_time()
        assert not bus.read_positions()[1].ok
        wall, cpu = time.perf_counter() - wall, time.thread_time() - cpu
    assert wall >= 0.06
    assert cpu < 0.25 * wall, f"{cpu * 1e3:.1f} ms of CPU in a {wall * 1e3:.1f} ms wait"


@pytest.mark.parametrize("protocol", ["dynamixel2", "dynamixel1", "feetech-sts", "feetech-scs"])
def test_a_missing_port_is_one_port_error(protocol):
    model = {"dynamixel2": "xl330-m288", "dynamixel1": "ax-12a"}.get(protocol, "sts3215")
    if protocol == "feetech-scs":
        model = "scs0009"
    bus = create_bus(protocol, "/dev/graspbridge-no-such-port", 1_000_000, {1: model})
    with pytest.raises(PortError) as info:
        bus.open()
    text = str(info.value)
    assert "/dev/graspbridge-no-such-port" in text and "plugged in" in text and "\n" not in text
    assert not bus.is_open
    bus.close()


@pytest.mark.parametrize("protocol", ["dynamixel2", "feetech-sts"])
def test_a_busy_port_is_one_port_error_and_nothing_is_sent(wire, protocol):
    path, sent = wire
    holder = serial.serial_for_url(path, exclusive=True)  # another program has the port
    try:
        model = "xl330-m288" if protocol == "dynamixel2" else "sts3215"
        bus = create_bus(protocol, path, 1_000_000, {1: model})
        with pytest.raises(PortError, match="another program"):
            bus.open()
        assert not bus.is_open and sent(timeout=0.05) == b""
        bus.close()
    finally:
        holder.close()


def test_an_unsupported_baud_is_refused_with_the_choices():
    bus = bus_class("feetech-sts")("loop://", 2_000_000, {1: "sts3215"})
    with pytest.raises(BusError, match=r"baud 2000000 is not supported .* 1000000"):
        bus.open()
    assert not bus.is_open


def test_close_twice_and_after_the_port_vanished(wire):
    path, _ = wire
    bus = create_bus("dynamixel2", path, 1_000_000, {1: "xl330-m288"}).open()
    bus._port.ser.close()  # the port went away underneath
    bus.close()
    bus.close()
    assert not bus.is_open


def test_dynamixel2_packet_handler_crc_equals_the_sdks_own():
    import random

    import dynamixel_sdk

    from bridge.buses.dynamixel import _Protocol2Handler

    sdk, ours = dynamixel_sdk.PacketHandler(2.0), _Protocol2Handler()
    rng = random.Random(7)
    for n in (0, 1, 9, 14, 40, 300):
        data = [rng.randrange(256) for _ in range(n + 3)]
        for start in (0, 0x1234, 0xFFFF):
            assert ours.updateCRC(start, data, n) == sdk.updateCRC(start, data, n)
    assert ours.updateCRC(0, list(b"123456789"), 9) == 0xFEE8
