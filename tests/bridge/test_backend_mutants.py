"""The serial backends' own code, against a stand-in for the SDK's packet handler (no port): what
mutation testing (tools/mutate.py bridge/buses/feetech.py, dynamixel.py) found untested: the pings the
start-up model check relies on (the model number's bytes and order, every failure recorded against
the servo with its reason, every status recorded, the extra READ counted) and the Dynamixel 2.0 fast
sync read (each part by its ID and CRC, bad packets skipped a bounded number of times, a refused
packet never decoded)."""

from __future__ import annotations

import dynamixel_sdk
import pytest
import scservo_sdk

from bridge.buses.dynamixel import Dynamixel1Bus, Dynamixel2Bus, _fast_parts
from bridge.buses.feetech import FeetechSCSBus, FeetechSTSBus
from bridge.errors import BusError
from bridge.servo_models import get_model
from bridge.wire.crc import crc16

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


# ---------------------------------------------------------------------- Dynamixel


XL = get_model("xl330-m288")
POS = XL.registers["present_position"]  # 4 bytes at 132
D_OK, D_TIMEOUT, D_CORRUPT = (
    dynamixel_sdk.COMM_SUCCESS,
    dynamixel_sdk.COMM_RX_TIMEOUT,
    dynamixel_sdk.COMM_RX_CORRUPT,
)


def _merged(parts, size=4, sid=0xFE):
    """A FAST_SYNC_READ merged status: header, then per servo ERR ID data CRC, each CRC over every
    byte before it (the e-manual's layout; the CRC is Protocol 2.0's)."""
    n = len(parts) * (size + 4) + 3
    raw = bytes([0xFF, 0xFF, 0xFD, 0x00, sid, n & 0xFF, n >> 8, 0x55])
    crc = crc16(raw)
    for err, pid, value in parts:
        chunk = bytes([err, pid]) + value.to_bytes(size, "little")
        crc = crc16(chunk, crc)
        tail = crc.to_bytes(2, "little")
        raw += chunk + tail
        crc = crc16(tail, crc)
    return list(raw)


class _Dxl2Handler:
    def __init__(self, sent=D_OK, replies=()):
        self.sent, self.replies, self.rx_args = sent, list(replies), []

    def syncReadTx(self, port, address, size, ids, n, fast):
        self.request = (address, size, list(ids), n, fast)
        return self.sent

    def rxPacket(self, port, skip_stuffing=False):
        self.rx_args.append(skip_stuffing)
        return self.replies.pop(0) if self.replies else ([], D_TIMEOUT)

    def ping(self, port, servo_id):
        return self.pinged

    def getTxRxResult(self, result):
        return f"result {result}"


def _dxl2(**kw):
    bus = Dynamixel2Bus("/dev/ttyNOPE", 1_000_000, {1: "xl330-m288", 2: "xl330-m288"})
    bus._ph, bus._port = _Dxl2Handler(**kw), object()
    return bus


def test_fast_sync_read_takes_each_servos_part_by_its_id():
    bus = _dxl2(replies=[(_merged([(0x00, 2, 2048), (0x80, 1, 70000)]), D_OK)])
    assert bus._fast_sync_read(POS, [1, 2]) == {1: 70000, 2: 2048}
    assert bus._ph.request == (132, 4, [1, 2], 2, True)
    assert bus._status_seen == {1: 0x80, 2: 0x00} and bus._failure_seen == {}


def test_fast_sync_read_request_not_sent_fails_every_servo():
    bus = _dxl2(sent=dynamixel_sdk.COMM_TX_FAIL)
    assert bus._fast_sync_read(POS, [1, 2]) == {1: None, 2: None}
    assert bus._failure_seen == dict.fromkeys([1, 2], "read request not sent: could not transmit")


def test_fast_sync_read_without_a_reply_has_no_part():
    bus = _dxl2()
    assert bus._fast_sync_read(POS, [1, 2]) == {1: None, 2: None}
    assert bus._failure_seen == dict.fromkeys([1, 2], "no part in the fast sync read reply")


def test_fast_sync_read_missing_part_costs_only_that_servo():
    bus = _dxl2(replies=[(_merged([(0, 1, 100)]), D_OK)])
    assert bus._fast_sync_read(POS, [1, 2]) == {1: 100, 2: None}
    assert bus._failure_seen == {2: "no part in the fast sync read reply"}


def test_fast_sync_read_skips_up_to_two_bad_packets_then_gives_up():
    good = (_merged([(0, 1, 100), (0, 2, 200)]), D_OK)
    stray = (_merged([(0, 9, 5)]), D_OK)  # another read's servos
    bus = _dxl2(replies=[([1, 2, 3], D_CORRUPT), stray, good])
    assert bus._fast_sync_read(POS, [1, 2]) == {1: 100, 2: 200}
    bus = _dxl2(replies=[([1, 2, 3], D_CORRUPT), stray, ([0], D_CORRUPT), good])
    assert bus._fast_sync_read(POS, [1, 2]) == {1: None, 2: None}  # three tries: the fourth is not read
    bad = "no valid reply (a corrupt or stray packet was seen)"
    assert bus._failure_seen == {1: bad, 2: bad}
    # a missing part after a bad packet says so
    bus = _dxl2(replies=[([1], D_CORRUPT), (_merged([(0, 1, 100)]), D_OK)])
    assert bus._fast_sync_read(POS, [1, 2]) == {1: 100, 2: None}
    assert bus._failure_seen == {2: bad}


def test_fast_sync_read_never_decodes_a_packet_the_receiver_refused():
    bus = _dxl2(replies=[(_merged([(0, 1, 100), (0, 2, 200)]), D_CORRUPT)])
    assert bus._fast_sync_read(POS, [1, 2]) == {1: None, 2: None}


def test_fast_parts_checks_the_id_every_crc_and_no_id_twice():
    assert _fast_parts(_merged([(0, 1, 100), (0, 2, 200)]), 4) == [
        (1, 0, (100).to_bytes(4, "little")),
        (2, 0, (200).to_bytes(4, "little")),
    ]
    assert _fast_parts(_merged([(0, 1, 100)], sid=0x01), 4) is None  # not the broadcast merged status
    assert _fast_parts(_merged([(0, 1, 100), (0, 1, 200)]), 4) is None  # one servo twice
    broken = _merged([(0, 1, 100), (0, 2, 200)])
    broken[10] ^= 0x01  # a data byte of the first part
    assert _fast_parts(broken, 4) is None
    assert _fast_parts(_merged([(0, 1, 100)])[:7], 4) is None  # shorter than a header
    assert _fast_parts(_merged([]), 4) is None  # no part at all


def test_dynamixel2_receives_with_unstuffing_and_reads_a_two_byte_length():
    bus = _dxl2(replies=[([0], D_OK)])
    bus._rx()
    assert bus._ph.rx_args == [False]  # plain packets are unstuffed (fast sync read passes True)
    assert bus._data_length([0xFF, 0xFF, 0xFD, 0x00, 1, 0x10, 0x01]) == 0x110 - 4


def test_dynamixel_ping_records_the_status_or_the_failure():
    bus = _dxl2()
    bus._ph.pinged = (1200, D_OK, 0x80)
    assert bus._ping(1) == 1200 and bus._status_seen == {1: 0x80}
    bus._ph.pinged = (0, D_TIMEOUT, 0)
    assert bus._ping(2) is None and bus._failure_seen == {2: "no reply (timeout)"}


def test_dynamixel1_counts_the_model_number_read_and_splits_faults_from_errors():
    bus = Dynamixel1Bus("/dev/ttyNOPE", 1_000_000, {1: "ax-12a"})
    bus._ph, bus._port = _Dxl2Handler(), object()
    bus._ph.pinged = (12, D_OK, 0)
    bus.stats.packets_sent = 5
    assert bus._ping(1) == 12 and bus.stats.packets_sent == 6  # the SDK's ping is PING + READ
    decoded = bus._decode_status(get_model("ax-12a"), 0x20 | 0x02)
    assert decoded.faults == ("overload",) and decoded.errors == ("angle limit",)


def test_dynamixel2_status_is_an_error_number_and_the_alert_bit():
    decode = _dxl2()._decode_status
    assert decode(XL, 0x00) == decode(XL, 0x00).__class__(errors=(), detail=False)
    d = decode(XL, 0x80 | 0x02)  # alert, and error 2
    assert d.errors == ("instruction error",) and d.detail is True and d.faults == ()
    d = decode(XL, 0x0A)  # an error number the e-manual does not list
    assert d.errors == ("error 10",) and d.detail is False
    assert decode(XL, 0x80).errors == ()  # the alert alone is no error


# ---------------------------------------------------------------------- the SDK buses' goal path


class _Writer(_Dxl2Handler):
    def __init__(self, result=D_OK, error=0):
        super().__init__()
        self.result, self.error, self.calls = result, error, []

    def syncWriteTxOnly(self, port, address, size, param, n):
        self.calls.append(("sync", address, size, list(param), n))
        return self.result

    def writeTxRx(self, port, servo_id, address, size, data):
        self.calls.append(("write", servo_id, address, size, list(data)))
        return self.result, self.error


GOAL = XL.registers["goal_position"]


def _writer_bus(**kw):
    bus = _dxl2()
    bus._ph = _Writer(**kw)
    return bus


def test_sync_write_sends_each_id_and_its_value_in_the_models_byte_order():
    bus = _writer_bus()
    bus._sync_write(GOAL, {1: 2048, 2: 0x01020304})
    assert bus._ph.calls == [("sync", GOAL.address, 4, [1, 0x00, 0x08, 0, 0, 2, 4, 3, 2, 1], 10)]


def test_a_failed_sync_write_names_the_servos_the_port_and_why():
    bus = _writer_bus(result=dynamixel_sdk.COMM_TX_FAIL)
    with pytest.raises(BusError) as err:
        bus._sync_write(GOAL, {2: 1, 1: 2})
    assert str(err.value) == "sync write to servos [1, 2] on /dev/ttyNOPE failed: could not transmit"
    with pytest.raises(BusError) as err:
        _writer_bus()._sync_write(GOAL, {})  # nothing to send: not a success either
    assert str(err.value) == (
        f"sync write to servos [] on /dev/ttyNOPE failed: result {dynamixel_sdk.COMM_NOT_AVAILABLE}"
    )


def test_a_single_write_records_the_status_or_the_failure():
    bus = _writer_bus(error=0x20)
    assert bus._write(2, GOAL, 2048) is True
    assert bus._ph.calls == [("write", 2, GOAL.address, 4, [0x00, 0x08, 0, 0])]
    assert bus._status_seen == {2: 0x20} and bus._failure_seen == {}
    bus = _writer_bus(result=D_TIMEOUT)
    assert bus._write(2, GOAL, 2048) is False
    assert bus._failure_seen == {2: "no reply (timeout)"} and bus._status_seen == {}


# ---------------------------------------------------------------------- Feetech broadcast ping


class _Port:
    """The port's side of a broadcast ping: the SDK's busy flag and the packet timeout set."""

    def __init__(self):
        self.is_using, self.timeouts = True, []

    def setPacketTimeout(self, ms):
        self.timeouts.append(ms)


class _Broadcast(_Handler):
    """The PING to 0xFE goes out (``tx``); then ``statuses`` come back in turn, then a timeout. Each
    servo found is then pinged on its own (``_Handler``); those in ``silent`` do not answer that."""

    def __init__(self, tx=OK, statuses=(), silent=()):
        super().__init__()
        self.tx, self.statuses, self.silent, self.packets = tx, list(statuses), set(silent), []
        self.waits = 0

    def txPacket(self, port, packet):
        self.packets.append((port, list(packet)))
        return self.tx

    def rxPacket(self, port):
        self.waits += 1
        return self.statuses.pop(0) if self.statuses else ([], TIMEOUT)

    def txRxPacket(self, port, packet):
        if packet[2] in self.silent:
            self.sent.append(list(packet))
            return [], TIMEOUT, 0
        return super().txRxPacket(port, packet)


def _ping_status(sid, data=()):
    body = [sid, len(data) + 2, 0, *data]
    return [0xFF, 0xFF, *body, ~sum(body) & 0xFF], OK


def test_a_feetech_broadcast_ping_finds_the_ids_that_answer_then_asks_each_its_model():
    statuses = [
        _ping_status(7),
        _ping_status(3),
        _ping_status(5, [1]),
        _ping_status(6, [1, 2]),
        _ping_status(9),
    ]
    bus = FeetechSTSBus("/dev/ttyNOPE", 1_000_000, {3: "sts3215"})
    bus._ph, bus._port = _Broadcast(statuses=statuses, silent={9}), _Port()
    assert bus._broadcast_ping() == {3: 0x0309, 7: 0x0309}  # 9 found, but silent on its own ping
    ((port, packet),) = bus._ph.packets
    assert port is bus._port and packet[2:5] == [0xFE, 2, 0x01]  # PING to the broadcast ID, on its port
    assert bus._ph.waits == len(statuses) + 1  # every status, then one timeout ends the wait
    assert bus._port.timeouts == [6 * 254]  # room for every ID's status
    assert not bus._port.is_using  # the SDK's busy flag cleared
    assert [p[2] for p in bus._ph.sent] == [3, 7, 9]  # each found ID pinged, in order
    assert bus.stats.packets_sent == 3 + 2  # the three PINGs, and the READs of the two that answered


def test_a_feetech_broadcast_ping_that_cannot_be_sent_finds_nothing_and_frees_the_port():
    bus = FeetechSTSBus("/dev/ttyNOPE", 1_000_000, {3: "sts3215"})
    bus._ph, bus._port = _Broadcast(tx=scservo_sdk.COMM_TX_FAIL, statuses=[_ping_status(3)]), _Port()
    assert bus._broadcast_ping() == {}
    assert not bus._port.is_using and bus._port.timeouts == [] and bus._ph.sent == []


def test_a_dynamixel_broadcast_ping_gives_each_ids_model_number():
    class Pinger:
        def __init__(self):
            self.ports = []

        def broadcastPing(self, port):
            self.ports.append(port)
            return {3: [1200, 52], 1: [1060, 40]}, D_OK  # {id: [model number, firmware]}

    bus = _dxl2()
    bus._ph = Pinger()
    assert bus._broadcast_ping() == {1: 1060, 3: 1200}
    assert bus._ph.ports == [bus._port]
