"""The SDK buses' shared wire hooks (bridge.buses.sdkbus), against stand-ins for the SDK's packet
handler and for the line (no port, no sleeping): what mutation testing (tools/mutate.py
bridge/buses/sdkbus.py) found untested: the reply collection of a sync read or a single READ (each
reply by its ID, decoded in the model's byte order, an error status without data, a request that did
not go out), the line settling after a failed try (the quiet window, restarted by each byte that
arrives, and its cap), and the port opening (one port class per SDK, the refused baud's choices, the
reply timeout, the byte counters of a reopened port)."""

from __future__ import annotations

import dynamixel_sdk
import pytest
import scservo_sdk

from bridge.buses import sdkbus
from bridge.buses.dynamixel import Dynamixel1Bus, Dynamixel2Bus
from bridge.buses.feetech import FeetechSCSBus, FeetechSTSBus
from bridge.buses.registry import bus_class
from bridge.buses.sdkbus import SerialSdkBus
from bridge.buses.serialport import UrlPort
from bridge.errors import BusError, PortError
from bridge.servo_models import get_model

OK, TIMEOUT, CORRUPT = scservo_sdk.COMM_SUCCESS, scservo_sdk.COMM_RX_TIMEOUT, scservo_sdk.COMM_RX_CORRUPT
STS, SCS = get_model("sts3215"), get_model("scs0009")
POS = STS.registers["present_position"]  # 2 bytes at 56


# ---------------------------------------------------------------------- reply collection


def _status(sid, data, error=0):
    """A Feetech / Protocol 1.0 status packet: FF FF ID LEN ERR data CHK (LEN counts ERR, data, CHK)."""
    body = [sid, len(data) + 2, error, *data]
    return [0xFF, 0xFF, *body, ~sum(body) & 0xFF]


class _Handler:
    """The SDK packet handler's reading side: records the requests, hands out ``replies`` in turn
    (then timeouts)."""

    def __init__(self, sent=OK, replies=()):
        self.sent, self.replies, self.requests = sent, list(replies), []

    def syncReadTx(self, port, address, size, ids, n, *extra):
        self.requests.append(("sync", address, size, list(ids), n, extra))
        return self.sent

    def readTx(self, port, servo_id, address, size):
        self.requests.append(("read", servo_id, address, size))
        return self.sent

    def rxPacket(self, port, *extra):
        return self.replies.pop(0) if self.replies else ([], TIMEOUT)

    def getTxRxResult(self, result):
        return f"result {result}"


def _bus(cls=FeetechSTSBus, model="sts3215", ids=(1, 2, 3), **handler):
    bus = cls("/dev/ttyNOPE", 1_000_000, dict.fromkeys(ids, model))
    bus._ph, bus._port = _Handler(**handler), object()
    return bus


def test_a_sync_read_takes_each_reply_by_its_id_in_the_models_byte_order():
    replies = [(_status(2, [0x34, 0x12], 0x20), OK), (_status(1, [0x00, 0x08]), OK)]
    bus = _bus(replies=replies)
    assert bus._sync_read(POS, [1, 2, 3]) == {1: 0x0800, 2: 0x1234, 3: None}
    assert bus._ph.requests == [("sync", POS.address, 2, [1, 2, 3], 3, ())]
    assert bus._status_seen == {2: 0x20, 1: 0}  # each reply's status kept against its servo
    assert bus._failure_seen == {3: "no reply (timeout)"}  # the one that did not answer, and why


def test_a_big_endian_model_is_decoded_big_endian():
    bus = _bus(FeetechSCSBus, "scs0009", replies=[(_status(1, [0x01, 0x02]), OK)])
    assert bus._sync_read(SCS.registers["present_position"], [1]) == {1: 0x0102}


def test_an_error_status_without_data_is_not_a_value_and_its_status_is_kept():
    bus = _bus(replies=[(_status(1, [], 0x08), OK), (_status(2, [0x10, 0x00]), OK)])
    assert bus._sync_read(POS, [1, 2]) == {1: None, 2: 0x0010}
    assert bus._status_seen == {1: 0x08, 2: 0}
    assert bus._failure_seen == {1: "reply carried no data"}


def test_a_reply_of_another_length_or_from_another_servo_is_skipped_and_said_so():
    late = _status(1, [0x00, 0x08, 0x00, 0x00])  # a 4-byte reply: some other request's
    stray = _status(9, [0x00, 0x08])  # not asked for
    bus = _bus(replies=[(late, OK), (stray, OK), (_status(2, [0x01, 0x00]), OK)])
    assert bus._sync_read(POS, [1, 2]) == {1: None, 2: 1}
    assert bus._failure_seen == {1: "no reply (a stray status packet was skipped)"}


def test_a_corrupt_reply_is_named():
    bus = _bus(replies=[([], CORRUPT), (_status(2, [0x01, 0x00]), OK)])
    assert bus._sync_read(POS, [1, 2]) == {1: None, 2: 1}
    assert bus._failure_seen == {1: "no valid reply (a corrupt packet was seen)"}


@pytest.mark.parametrize("how", ["sync", "read"])
def test_a_read_request_that_did_not_go_out_fails_every_servo_with_why(how):
    bus = _bus(sent=scservo_sdk.COMM_TX_FAIL, replies=[(_status(1, [0x00, 0x08]), OK)])
    if how == "sync":
        assert bus._sync_read(POS, [1, 2]) == {1: None, 2: None}
    else:
        assert bus._read(1, POS) is None
    why = "read request not sent: could not transmit"
    assert bus._failure_seen == ({1: why, 2: why} if how == "sync" else {1: why})
    assert bus._status_seen == {} and bus._ph.replies  # nothing was waited for


def test_a_single_read_asks_one_servo_and_takes_its_reply():
    bus = _bus(replies=[(_status(3, [0xFF, 0x0F], 0x01), OK)])
    assert bus._read(3, POS) == 0x0FFF
    assert bus._ph.requests == [("read", 3, POS.address, 2)]
    assert bus._status_seen == {3: 0x01} and bus._failure_seen == {}


def test_protocol_1_has_no_sync_read_so_nothing_is_sent():
    bus = _bus(Dynamixel1Bus, "ax-12a", ids=(1,), sent=OK, replies=[(_status(1, [0, 2]), OK)])
    reg = get_model("ax-12a").registers["present_position"]
    assert bus._sync_read(reg, [1]) == {1: None}
    assert bus._ph.requests == []
    assert bus._failure_seen == {1: f"read request not sent: result {dynamixel_sdk.COMM_NOT_AVAILABLE}"}


def test_protocol_2_sends_a_plain_sync_read_and_an_empty_one_sends_nothing():
    bus = _bus(Dynamixel2Bus, "xl330-m288", ids=(1,))
    reg = get_model("xl330-m288").registers["present_position"]
    bus._sync_read(reg, [1])
    assert bus._ph.requests == [("sync", reg.address, 4, [1], 1, (False,))]  # fast_option off
    bus._ph.requests.clear()
    assert bus._sync_read(reg, []) == {}
    assert bus._ph.requests == []


def test_a_result_with_no_name_of_ours_is_the_sdks_text_or_the_number_before_open():
    bus = _bus()
    assert bus._why(scservo_sdk.COMM_RX_CORRUPT) == "corrupt reply"
    assert bus._why(scservo_sdk.COMM_PORT_BUSY) == "port busy with another transaction"
    assert bus._why(scservo_sdk.COMM_RX_TIMEOUT) == "no reply (timeout)"
    assert bus._why(-9000) == "result -9000"  # the handler's own text
    bus._ph = None
    assert bus._why(-9000) == "-9000"


# ---------------------------------------------------------------------- settling the line


class _Clock:
    """Stands in for the module's ``time``: monotonic() and sleep() on a manual clock."""

    def __init__(self):
        self.t = 0.0
        self.sleeps = []

    def monotonic(self):
        return self.t

    def sleep(self, s):
        self.sleeps.append(s)
        self.t += s


class _Line:
    """A port whose receive buffer gets a byte at each time in ``arrivals`` (or, ``chatter``, always
    has one); ``drain()`` empties it and takes ``DRAIN_S``."""

    DRAIN_S = 0.001

    def __init__(self, clock, arrivals=(), chatter=False, is_open=True):
        self.clock, self.arrivals, self.chatter, self.is_open = clock, sorted(arrivals), chatter, is_open
        self.drains = []
        self.ser = self

    @property
    def in_waiting(self):
        return 1 if self.chatter else sum(1 for a in self.arrivals if a <= self.clock.t)

    def drain(self):
        self.drains.append(self.clock.t)
        self.arrivals = [a for a in self.arrivals if a > self.clock.t]
        self.clock.t += self.DRAIN_S


def _settling(monkeypatch, timeout_s=0.01, **line):
    clock = _Clock()
    monkeypatch.setattr(sdkbus, "time", clock)
    bus = FeetechSTSBus("/dev/ttyNOPE", 1_000_000, {1: "sts3215"}, timeout_s=timeout_s)
    bus._port = _Line(clock, **line)
    return bus, clock


def test_settling_a_quiet_line_drains_once_and_waits_two_reply_timeouts_in_short_sleeps(monkeypatch):
    bus, clock = _settling(monkeypatch, timeout_s=0.01)
    bus._settle()
    assert bus._port.drains == [0.0]
    assert 0.021 <= clock.t < 0.021 + 0.001  # the drain, then 20 ms of quiet (and not a poll more)
    assert clock.sleeps and set(clock.sleeps) == {0.0005}


def test_settling_ends_as_soon_as_the_window_is_over(monkeypatch):
    monkeypatch.setattr(sdkbus, "_SETTLE_POLL_S", 0.25)
    monkeypatch.setattr(_Line, "DRAIN_S", 0.0)
    bus, clock = _settling(monkeypatch, timeout_s=0.5)  # a 1 s window, 4 polls: exact in binary
    bus._settle()
    assert clock.t == 1.0 and len(clock.sleeps) == 4


def test_without_a_timeout_of_its_own_the_window_is_two_sdk_timeouts(monkeypatch):
    bus, clock = _settling(monkeypatch, timeout_s=None)
    bus._settle()
    assert 0.069 <= clock.t < 0.069 + 0.001  # the drain, then 2 x 34 ms


def test_a_late_byte_is_drained_and_restarts_the_quiet_window(monkeypatch):
    bus, clock = _settling(monkeypatch, timeout_s=0.01, arrivals=[0.015])
    bus._settle()
    (first, second) = bus._port.drains
    assert first == 0.0 and 0.015 <= second < 0.016  # drained within a poll of its arrival
    assert second + 0.001 + 0.02 <= clock.t < second + 0.001 + 0.021  # then 20 ms of quiet again


def test_a_line_that_never_goes_quiet_is_given_up_after_ten_windows(monkeypatch):
    bus, clock = _settling(monkeypatch, timeout_s=0.01, chatter=True)
    bus._settle()
    assert 0.2 <= clock.t < 0.2 + 0.002  # 10 x the 20 ms window, not forever
    assert len(bus._port.drains) > 100 and clock.sleeps == []


@pytest.mark.parametrize("port", ["none", "closed"])
def test_settling_without_an_open_port_does_nothing(monkeypatch, port):
    bus, clock = _settling(monkeypatch, is_open=False, arrivals=[0.0])
    if port == "none":
        bus._port = None
    bus._settle()
    assert clock.t == 0.0 and clock.sleeps == []


# ---------------------------------------------------------------------- opening the port


def test_one_port_class_per_sdk_is_made_once_and_shared(monkeypatch):
    # a fresh cache: an earlier test in this process may have made the classes already
    monkeypatch.setattr(SerialSdkBus, "_port_classes", {})
    a = bus_class("feetech-sts")("loop://", 1_000_000, {1: "sts3215"}).open()
    b = bus_class("feetech-scs")("loop://", 1_000_000, {1: "scs0009"}).open()
    c = bus_class("dynamixel2")("loop://", 1_000_000, {1: "xl330-m288"}).open()
    try:
        assert type(a._port) is type(b._port) is not type(c._port)
        assert isinstance(a._port, UrlPort) and isinstance(a._port, scservo_sdk.PortHandler)
        assert isinstance(c._port, UrlPort) and isinstance(c._port, dynamixel_sdk.PortHandler)
        assert type(a._port).__name__ == "Urlscservo_sdkPortHandler"
        assert a._port.is_open and a._port.baudrate == 1_000_000
    finally:
        for bus in (a, b, c):
            bus.close()


@pytest.mark.parametrize(
    ("protocol", "model", "choices"),
    [
        ("feetech-sts", "sts3215", "9600, 19200, 38400, 57600, 115200, 128000, 250000, 500000, 1000000"),
        (
            "dynamixel2",
            "xl330-m288",
            "9600, 19200, 38400, 57600, 115200, 500000, 1000000, 2000000, 3000000, 4000000",
        ),
    ],
)
def test_an_unsupported_baud_lists_exactly_the_sdks_choices(protocol, model, choices):
    bus = bus_class(protocol)("loop://", 128001, {1: model})
    with pytest.raises(BusError) as err:
        bus.open()
    assert str(err.value) == f"baud 128001 is not supported by the {protocol} SDK; use one of {choices}"


@pytest.mark.parametrize(("timeout_s", "ms"), [(0.004, 4.0), (None, None)])
def test_the_reply_timeout_reaches_the_port_in_ms(timeout_s, ms):
    bus = bus_class("feetech-sts")("loop://", 1_000_000, {1: "sts3215"}, timeout_s=timeout_s).open()
    try:
        assert bus._port.fixed_timeout_ms == ms
    finally:
        bus.close()


def test_a_reopened_port_counts_its_bytes_from_zero():
    bus = bus_class("feetech-sts")("loop://", 1_000_000, {1: "sts3215", 2: "sts3215"})
    for _ in range(2):
        with bus:
            bus._port.echo_seen = False
            bus._call(bus._sync_write, POS, {1: 1, 2: 2})  # one 14-byte SYNC_WRITE, no reply
            bus._port.echo_seen = False  # loop:// returns it; the echo check is not what is tested
    assert bus.stats.bytes_written == 2 * 14


def test_closing_closes_the_port():
    bus = bus_class("feetech-sts")("loop://", 1_000_000, {1: "sts3215"}).open()
    port = bus._port
    bus.close()
    assert not port.is_open and bus._port is None


def test_the_hooks_of_a_bus_never_opened_do_nothing():
    bus = bus_class("feetech-sts")("/dev/ttyNOPE", 1_000_000, {1: "sts3215"})
    bus._close()
    bus._drain()
    bus._settle()
    bus._after_io()
    assert bus._line_problem() is None
    assert (bus.stats.bytes_written, bus.stats.bytes_read) == (0, 0)


def test_an_echo_is_named_with_what_it_means():
    with bus_class("feetech-sts")("loop://", 1_000_000, {1: "sts3215"}, timeout_s=0.002) as bus:
        with pytest.raises(PortError) as err:
            bus.ping(1, retries=0)
    assert str(err.value) == (
        "port loop://: an echo came back: the port returns the packets sent to it (a loopback such as "
        "loop://, or a half-duplex adapter without echo suppression); no servo answer can be told apart"
    )
