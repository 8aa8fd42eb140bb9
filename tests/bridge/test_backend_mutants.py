"""The serial backends' own code, against a stand-in for the SDK's packet handler (no port): what
mutation testing (tools/mutate.py bridge/buses/feetech.py) found untested in the Feetech ping, which
the start-up model check relies on -- the model number's bytes and order, every failure recorded
against the servo with its reason, every status recorded, the extra READ counted."""

from __future__ import annotations

import pytest
import scservo_sdk

from bridge.buses.feetech import FeetechSCSBus, FeetechSTSBus

OK, TIMEOUT, CORRUPT = scservo_sdk.COMM_SUCCESS, scservo_sdk.COMM_RX_TIMEOUT, scservo_sdk.COMM_RX_CORRUPT


class _Handler:
    """Answers the PING with ``ping`` (result, error byte) and the READ with ``read`` (data, result,
    error byte); records what was asked."""

    def __init__(self, ping=(OK, 0), read=([0x09, 0x03], OK, 0)):
        self.ping, self.read = ping, read
        self.sent, self.reads = [], []

    def txRxPacket(self, port, packet):
        self.sent.append(list(packet))
        return [], *self.ping

    def readTxRx(self, port, servo_id, address, length):
        self.reads.append((servo_id, address, length))
        return list(self.read[0]), self.read[1], self.read[2]

    def getTxRxResult(self, result):
        return f"result {result}"


def _bus(cls=FeetechSTSBus, **answers):
    model = "sts3215" if cls is FeetechSTSBus else "scs0009"
    bus = cls("/dev/ttyNOPE", 1_000_000, {3: model})
    bus._ph, bus._port = _Handler(**answers), object()
    bus.stats.packets_sent = 5
    return bus


@pytest.mark.parametrize(("cls", "number"), [(FeetechSTSBus, 0x0309), (FeetechSCSBus, 0x0903)])
def test_ping_reads_the_model_number_in_the_series_byte_order(cls, number):
    bus = _bus(cls, ping=(OK, 0x00), read=([0x09, 0x03], OK, 0x20))
    assert bus._ping(3) == number
    (packet,) = bus._ph.sent
    assert packet[2:5] == [3, 2, 0x01]  # ID 3, LEN 2, PING
    assert bus._ph.reads == [(3, 3, 2)]  # then READ 2 bytes at address 3
    assert bus._status_seen == {3: 0x20}  # both statuses recorded against servo 3, the last kept
    assert bus._failure_seen == {}
    assert bus.stats.packets_sent == 6  # the READ counted (the PING is counted by Bus.ping)


def test_a_ping_without_a_reply_is_recorded_with_its_reason():
    bus = _bus(ping=(TIMEOUT, 0))
    assert bus._ping(3) is None
    assert bus._failure_seen == {3: "no reply (timeout)"}
    assert bus._status_seen == {} and bus._ph.reads == [] and bus.stats.packets_sent == 5


def test_a_failed_model_number_read_is_recorded_after_the_pings_status():
    bus = _bus(ping=(OK, 0x24), read=([], CORRUPT, 0))
    assert bus._ping(3) is None
    assert bus._status_seen == {3: 0x24}
    assert bus._failure_seen == {3: "corrupt reply"}


def test_a_short_model_number_reply_is_not_a_number():
    bus = _bus(read=([0x09], OK, 0))  # one byte of the two asked for
    assert bus._ping(3) is None
    assert bus._failure_seen == {3: "result 0"}
