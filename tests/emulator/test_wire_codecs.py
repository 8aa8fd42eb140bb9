"""Wire codecs against byte strings from the ROBOTIS e-manual and the vendor SDKs (docs/protocols.md), plus
stream parsing."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from bridge.wire import codec_for, protocol1, protocol2
from bridge.wire.crc import CRC16_TABLE, checksum, crc16
from bridge.wire.packets import BadPacket, Inst, Instruction, PacketError, Status


def h(text: str) -> bytes:
    return bytes.fromhex(text)


# --- CRC ------------------------------------------------------------------------------------------


def test_crc16_check_value_and_table():
    assert crc16(b"123456789") == 0xFEE8
    # first entries of the table the SDK embeds (docs/protocols.md §1.3: table from poly 0x8005)
    assert CRC16_TABLE[:8] == (0x0000, 0x8005, 0x800F, 0x000A, 0x801B, 0x001E, 0x0014, 0x8011)
    assert CRC16_TABLE[255] == 0x0202


@given(st.binary(max_size=64), st.binary(max_size=64))
def test_crc16_continues_over_chunks(a, b):
    assert crc16(b, crc16(a)) == crc16(a + b)


def test_checksum():
    assert checksum(h("01 05 03 0c 64 aa")) == 0xDC


# --- Dynamixel 2.0 --------------------------------------------------------------------------------

P2_INSTRUCTIONS = {
    "ping id1": ("ff ff fd 00 01 03 00 01 19 4e", 1, Inst.PING, ""),
    "sync write 116x4 N=2": (
        "ff ff fd 00 fe 11 00 83 74 00 04 00 01 96 00 00 00 02 aa 00 00 00 82 87",
        0xFE,
        Inst.SYNC_WRITE,
        "74 00 04 00 01 96 00 00 00 02 aa 00 00 00",
    ),
    "sync read 132x4 N=2": (
        "ff ff fd 00 fe 09 00 82 84 00 04 00 01 02 ce fa",
        0xFE,
        Inst.SYNC_READ,
        "84 00 04 00 01 02",
    ),
    "bulk read": (
        "ff ff fd 00 fe 0d 00 92 01 90 00 02 00 02 92 00 01 00 1a 05",
        0xFE,
        Inst.BULK_READ,
        "01 90 00 02 00 02 92 00 01 00",
    ),
    "read 132 4B": ("ff ff fd 00 01 07 00 02 84 00 04 00 1d 15", 1, Inst.READ, "84 00 04 00"),
}


@pytest.mark.parametrize("name", sorted(P2_INSTRUCTIONS))
def test_p2_instruction_examples_round_trip(name):
    raw, pid, inst, params = P2_INSTRUCTIONS[name]
    assert protocol2.encode_instruction(pid, inst, h(params)) == h(raw)
    assert protocol2.decode_instruction(h(raw)) == Instruction(pid, inst, h(params))


def test_p2_param_builders_match_examples():
    sw = protocol2.sync_write_params(
        116, 4, [(1, (150).to_bytes(4, "little")), (2, (170).to_bytes(4, "little"))]
    )
    assert sw == h(P2_INSTRUCTIONS["sync write 116x4 N=2"][3])
    assert protocol2.parse_sync_write(sw) == (116, 4, [(1, h("96 00 00 00")), (2, h("aa 00 00 00"))])
    assert protocol2.sync_read_params(132, 4, [1, 2]) == h("84 00 04 00 01 02")
    assert protocol2.parse_sync_read(h("84 00 04 00 01 02")) == (132, 4, [1, 2])
    br = protocol2.bulk_read_params([(1, 144, 2), (2, 146, 1)])
    assert br == h(P2_INSTRUCTIONS["bulk read"][3])
    assert protocol2.parse_bulk_read(br) == [(1, 144, 2), (2, 146, 1)]
    assert protocol2.parse_read(protocol2.read_params(132, 4)) == (132, 4)
    assert protocol2.parse_write(protocol2.write_params(116, b"\x01\x02")) == (116, b"\x01\x02")
    bw = protocol2.bulk_write_params([(1, 116, b"\x01\x02\x03\x04"), (3, 64, b"\x01")])
    assert protocol2.parse_bulk_write(bw) == [(1, 116, b"\x01\x02\x03\x04"), (3, 64, b"\x01")]


@pytest.mark.parametrize(
    ("raw", "pid", "err", "params"),
    [
        ("ff ff fd 00 01 07 00 55 00 06 04 26 65 5d", 1, 0, "06 04 26"),  # ping status, model 0x0406
        ("ff ff fd 00 01 08 00 55 00 a6 00 00 00 8c c0", 1, 0, "a6 00 00 00"),  # sync read status, 166
    ],
)
def test_p2_status_examples_round_trip(raw, pid, err, params):
    assert protocol2.encode_status(pid, err, h(params)) == h(raw)
    assert protocol2.decode_status(h(raw)) == Status(pid, err, h(params))


def test_p2_stuffing_both_ways():
    value = (0x00FDFFFF).to_bytes(4, "little")  # FF FF FD 00
    pkt = protocol2.encode_instruction(1, Inst.WRITE, protocol2.write_params(116, value))
    # 74 00 FF FF FD FD 00: one FD inserted and LEN counts it (1 + 2 + 5 + 2 = 10)
    assert h("74 00 ff ff fd fd 00") in pkt
    assert pkt[5] == 10 and len(pkt) == 17
    assert protocol2.decode_instruction(pkt).params == protocol2.write_params(116, value)
    status = protocol2.encode_status(3, 0, value)
    assert h("ff ff fd fd 00") in status[7:]
    assert protocol2.decode_status(status).params == value


@given(st.binary(max_size=40))
def test_p2_stuffing_round_trips_any_body(body):
    stuffed = protocol2.stuff(body)
    assert protocol2.unstuff(stuffed) == body
    # after stuffing, no header (FF FF FD + non-FD) can appear inside the body
    for i in range(len(stuffed) - 3):
        if stuffed[i : i + 3] == b"\xff\xff\xfd":
            assert stuffed[i + 3] == 0xFD


@given(st.integers(0, 252), st.sampled_from(list(Inst)), st.binary(max_size=30))
def test_p2_any_instruction_round_trips(pid, inst, params):
    if inst == Inst.STATUS:
        return
    assert protocol2.decode_instruction(protocol2.encode_instruction(pid, inst, params)) == Instruction(
        pid, inst, params
    )


def test_p2_decode_rejects_bad_packets():
    good = h("ff ff fd 00 01 03 00 01 19 4e")
    with pytest.raises(PacketError, match="CRC"):
        protocol2.decode_instruction(good[:-1] + b"\x00")
    with pytest.raises(PacketError, match="LEN"):
        protocol2.decode_instruction(good + b"\x00")
    with pytest.raises(PacketError, match="header"):
        protocol2.decode_instruction(b"\xff\xfd" + good[2:])
    with pytest.raises(PacketError, match="status"):
        protocol2.decode_status(good)


def test_p2_stream_parser_resyncs_on_garbage_and_splits_chunks():
    ping = h("ff ff fd 00 01 03 00 01 19 4e")
    read = h("ff ff fd 00 01 07 00 02 84 00 04 00 1d 15")
    corrupt = ping[:-1] + b"\x00"
    stream = b"\x00\xff\x13" + ping + b"\xff\xff\xfd" + corrupt + read
    parser = protocol2.StreamParser("instruction")
    out = []
    for i in range(0, len(stream), 3):  # arrives in 3-byte chunks
        out += parser.feed(stream[i : i + 3])
    assert [type(p) for p in out] == [Instruction, BadPacket, Instruction]
    assert out[0] == Instruction(1, Inst.PING, b"")
    assert out[2] == Instruction(1, Inst.READ, h("84 00 04 00"))
    assert parser.bad == 1 and parser.pending == 0


def test_p2_stream_parser_skips_statuses_and_waits_for_the_rest():
    status = protocol2.encode_status(1, 0, b"\x01")
    ping = protocol2.encode_instruction(2, Inst.PING)
    parser = protocol2.StreamParser("instruction")
    assert parser.feed(status + ping[:5]) == []
    assert parser.pending == 5
    assert parser.feed(ping[5:]) == [Instruction(2, Inst.PING)]
    sp = protocol2.StreamParser("status")
    assert sp.feed(ping + status) == [Status(1, 0, b"\x01")]


def test_p2_fast_status_layout():
    blocks = [(1, 0, b"\x01\x02\x03\x04"), (2, 0x80, b"\x05\x06\x07\x08")]
    pkt = protocol2.encode_fast_status(blocks)
    assert len(pkt) == 8 + 2 * (4 + 4)
    assert pkt[:8] == h("ff ff fd 00 fe") + (len(pkt) - 7).to_bytes(2, "little") + b"\x55"
    assert crc16(pkt[:-2]) == int.from_bytes(pkt[-2:], "little")
    assert pkt[8:14] == h("00 01 01 02 03 04")
    assert crc16(pkt[:14]) == int.from_bytes(pkt[14:16], "little")
    status = protocol2.StreamParser("status").feed(pkt)[0]
    assert status.id == 0xFE and status.error == 0


# --- Dynamixel 1.0 and Feetech ------------------------------------------------------------------

P1_INSTRUCTIONS = {
    "p1 write": ("ff ff 01 05 03 0c 64 aa dc", 1, Inst.WRITE, "0c 64 aa"),
    "p1 ping": ("ff ff 01 02 01 fb", 1, Inst.PING, ""),
    "p1 sync write 30x2": (
        "ff ff fe 0a 83 1e 02 01 00 02 02 ff 03 4d",
        0xFE,
        Inst.SYNC_WRITE,
        "1e 02 01 00 02 02 ff 03",
    ),
    "feetech sync write 42x2": (
        "ff ff fe 0a 83 2a 02 01 00 08 02 ff 07 37",
        0xFE,
        Inst.SYNC_WRITE,
        "2a 02 01 00 08 02 ff 07",
    ),
    "feetech sync read 56x2": ("ff ff fe 06 82 38 02 01 02 3c", 0xFE, Inst.SYNC_READ, "38 02 01 02"),
    "feetech read 56 2B": ("ff ff 01 04 02 38 02 be", 1, Inst.READ, "38 02"),
}


@pytest.mark.parametrize("name", sorted(P1_INSTRUCTIONS))
def test_p1_instruction_examples_round_trip(name):
    raw, pid, inst, params = P1_INSTRUCTIONS[name]
    assert protocol1.encode_instruction(pid, inst, h(params)) == h(raw)
    assert protocol1.decode_instruction(h(raw)) == Instruction(pid, inst, h(params))


def test_p1_param_builders_match_examples():
    assert protocol1.sync_write_params(30, 2, [(1, h("00 02")), (2, h("ff 03"))]) == h(
        "1e 02 01 00 02 02 ff 03"
    )
    assert protocol1.parse_sync_write(h("2a 02 01 00 08 02 ff 07")) == (
        42,
        2,
        [(1, h("00 08")), (2, h("ff 07"))],
    )
    assert protocol1.sync_read_params(56, 2, [1, 2]) == h("38 02 01 02")
    assert protocol1.parse_sync_read(h("38 02 01 02")) == (56, 2, [1, 2])
    assert protocol1.parse_read(protocol1.read_params(56, 2)) == (56, 2)
    assert protocol1.parse_write(protocol1.write_params(40, b"\x01")) == (40, b"\x01")


@pytest.mark.parametrize(
    ("raw", "pid", "err", "params"),
    [
        ("ff ff 01 02 00 fc", 1, 0, ""),  # P1 ping status
        ("ff ff 01 04 00 18 05 dd", 1, 0, "18 05"),  # Feetech READ reply, position 0x0518
    ],
)
def test_p1_status_examples_round_trip(raw, pid, err, params):
    assert protocol1.encode_status(pid, err, h(params)) == h(raw)
    assert protocol1.decode_status(h(raw)) == Status(pid, err, h(params))


def test_p1_decode_and_encode_reject_bad_input():
    with pytest.raises(PacketError, match="checksum"):
        protocol1.decode_instruction(h("ff ff 01 02 01 fa"))
    with pytest.raises(PacketError, match="LEN"):
        protocol1.decode_status(h("ff ff 01 03 00 fc"))
    with pytest.raises(ValueError, match="0x7f"):
        protocol1.encode_status(1, 0x80)
    with pytest.raises(ValueError, match="not 2"):
        protocol1.sync_write_params(42, 2, [(1, b"\x00")])


def test_p1_stream_parser_resyncs():
    ping = h("ff ff 01 02 01 fb")
    read = h("ff ff 01 04 02 38 02 be")
    stream = b"\xff\xff\xff" + ping + b"\x12\xff" + h("ff ff 01 02 01 00") + read
    parser = protocol1.StreamParser("instruction")
    out = []
    for b in stream:  # one byte at a time
        out += parser.feed(bytes((b,)))
    assert [p for p in out if not isinstance(p, BadPacket)] == [
        Instruction(1, Inst.PING),
        Instruction(1, Inst.READ, h("38 02")),
    ]
    assert parser.bad == 1


@given(st.integers(0, 253), st.integers(0, 0x7F), st.binary(max_size=40), st.binary(max_size=10))
def test_p1_status_survives_leading_garbage(pid, err, params, garbage):
    pkt = protocol1.encode_status(pid, err, params)
    out = protocol1.StreamParser("status").feed(garbage + pkt)
    assert out[-1] == Status(pid, err, params)


def test_codec_for():
    assert codec_for("dynamixel2") is protocol2
    assert codec_for("feetech-scs") is protocol1
    with pytest.raises(ValueError, match="known"):
        codec_for("can")
