"""The present block (``bridge.buses.present``): where each model's position and load lie in one read,
and their decoding from the bytes a status packet carries, with each model's byte order and sign
convention (byte strings written out by hand from the control tables cited in ``servo_models``)."""

from __future__ import annotations

import dataclasses
import gc
import weakref
from types import MappingProxyType

import pytest

from bridge.buses.mock import ManualClock, MockBus
from bridge.buses.present import MAX_SPAN, present_block
from bridge.servo_models import MODELS, Register, get_model
from bridge.wire.sizes import PRESENT_BLOCK_LENGTH


@pytest.mark.parametrize(
    ("model", "address", "length"),
    [
        ("xl330-m288", 126, 10),  # present current @126, velocity @128, position @132..135
        ("xm430-w350", 126, 10),
        ("ax-12a", 36, 6),  # present position @36, speed @38, load @40..41
        ("sts3215", 56, 6),  # present position @56, speed @58, load @60..61
        ("scs0009", 56, 6),
    ],
)
def test_each_model_reads_position_through_load_in_one_range(model, address, length):
    m = get_model(model)
    block = present_block(m)
    assert (block.address, block.length) == (address, length)
    assert block.register.access == "r"
    for reg in (m.reg("present_position"), m.reg(m.load_register)):
        assert address <= reg.address and reg.address + reg.size <= address + length
    assert PRESENT_BLOCK_LENGTH[m.protocol] == length


def test_every_model_has_a_block_with_its_load():
    for m in MODELS.values():
        assert present_block(m).load is not None, m.name


@pytest.mark.parametrize(
    ("model", "data", "position", "load"),
    [
        # X series, little-endian two's complement: current -5 (FB FF), velocity 0, position -3
        ("xl330-m288", "fb ff 00 00 00 00 fd ff ff ff", -3, -5),
        ("xm430-w350", "2c 01 07 00 00 00 ff 0f 00 00", 4095, 300),
        # AX-12A, little-endian; load bits 0-9 magnitude, bit 10 = CW (negative); position unsigned
        ("ax-12a", "ff 01 00 00 64 04", 511, -100),
        ("ax-12a", "00 00 00 00 64 00", 0, 100),
        # STS3215, little-endian sign-magnitude: position bit 15, load bit 10
        ("sts3215", "05 80 00 00 32 04", -5, -50),
        ("sts3215", "00 08 10 00 32 00", 2048, 50),
        # SCS0009, big-endian: position unsigned (bit 15 is data), load bit 10 = direction
        ("scs0009", "02 03 00 00 04 64", 515, -100),
        ("scs0009", "80 05 00 00 00 64", 0x8005, 100),
    ],
)
def test_the_block_decodes_to_position_and_load(model, data, position, load):
    m = get_model(model)
    raw = int.from_bytes(bytes.fromhex(data), m.byte_order)  # what a bus hook returns
    assert present_block(m).split(raw) == (position, load)


def test_a_model_without_a_load_register_reads_its_position_alone():
    m = dataclasses.replace(get_model("sts3215"), name="sts-noload", load_register=None)
    block = present_block(m)
    assert (block.address, block.length, block.load) == (56, 2, None)
    with MockBus(servos={1: m}, clock=ManualClock(), positions={1: 1234}) as bus:
        positions, loads = bus.read_present()
    assert positions[1].ok and positions[1].value == 1234
    assert not loads[1].ok and loads[1].error == "sts-noload has no load register"


def test_a_load_too_far_from_the_position_is_not_read_at_all():
    """Not one read: the block is the position alone and the load is never read apart (a read of
    its own would bring back the defect the block exists to prevent)."""
    base = get_model("sts3215")
    regs = dict(base.registers)
    regs["present_load"] = Register(56 + MAX_SPAN, 2, access="r", sign_bit=10, sign_magnitude=True)
    m = dataclasses.replace(base, name="sts-far", registers=MappingProxyType(regs))
    block = present_block(m)
    assert (block.address, block.length, block.load) == (56, 2, None)
    with MockBus(servos={1: m}, clock=ManualClock(), positions={1: 99}) as bus:
        positions, loads = bus.read_present()
    assert positions[1].value == 99
    assert not loads[1].ok and "too far" in loads[1].error


def test_splitting_many_blocks_at_once_is_splitting_each():
    import random

    rng = random.Random(15)
    noload = dataclasses.replace(get_model("sts3215"), name="sts-noload", load_register=None)
    for m in [*MODELS.values(), noload]:
        block = present_block(m)
        limit = 1 << (8 * block.length)
        edges = [0, 1, limit - 1, limit >> 1, (limit >> 1) - 1]
        raws = edges + [rng.randrange(limit) for _ in range(200)]
        positions, loads = block.split_all(raws)
        each = [block.split(r) for r in raws]
        assert positions == [p for p, _ in each], m.name
        assert loads == (None if block.load is None else [load for _, load in each]), m.name
        with pytest.raises(OverflowError):
            block.split_all([*raws, limit])


def test_the_array_read_is_the_readings_read():
    # read_present_arrays and read_present: the same read, the same values, masks for failed reads
    clock = ManualClock()
    bus = MockBus(servos={1: "xl330-m288", 2: "sts3215", 3: "ax-12a", 4: "xl330-m288"}, clock=clock)
    with bus:
        bus.set_torque([1, 2, 3, 4], True)
        bus.write_goals({1: 2100, 2: 2000, 3: 600, 4: 1000})
        clock.advance(0.004)  # moving: positions off centre, loads reported
        bus.fail_reads(3, count=3)
        bus.set_fault(4, "overload")
        read = bus.read_present_arrays()
        assert read.ids == (1, 2, 3, 4) and read.ok.tolist() == [True, True, False, True]
        assert read.load_ok.tolist() == [True, True, False, True]
        assert read.positions[2] == 0 and read.loads[2] == 0  # a failed read is no value
        assert read.errors == {3: "no reply (timeout)"} and set(read.faults) == {4}
        bus.fail_reads(3, count=3)
        positions, loads = bus.read_present()
        for i, sid in enumerate(read.ids):
            p, load = positions[sid], loads[sid]
            assert (p.ok, load.ok) == (bool(read.ok[i]), bool(read.load_ok[i]))
            if p.ok:
                assert (p.value, load.value) == (read.positions[i], read.loads[i])
                assert p.fault == load.fault == read.faults.get(sid)
            else:
                assert p.value is None and p.error == read.errors[sid]


def test_encoding_and_decoding_many_values_is_each_one():
    import random

    from bridge.servo_models import decode_all, decode_value, encode_all, encode_value

    rng = random.Random(16)
    regs = [
        Register(0, 2),  # unsigned
        Register(0, 4, sign_bit=31),  # two's complement
        Register(0, 2, sign_bit=15),
        Register(0, 2, sign_bit=15, sign_magnitude=True),  # Feetech position
        Register(0, 2, sign_bit=10, sign_magnitude=True),  # Feetech / AX load
    ]
    for reg in regs:
        limit = 1 << (8 * reg.size)
        raws = [0, 1, limit - 1, limit >> 1] + [rng.randrange(limit) for _ in range(300)]
        if reg.sign_magnitude:
            raws = [r & ((1 << (reg.sign_bit + 1)) - 1) for r in raws]  # no bits above the sign
        values = decode_all(reg, raws)
        assert values == [decode_value(reg, r) for r in raws]
        assert encode_all(reg, values) == [encode_value(reg, v) for v in values]
        too_big = 1 << (8 * reg.size)
        for bad in ([*values, too_big], [-too_big, *values]):
            with pytest.raises(ValueError) as err:
                encode_all(reg, bad)
            with pytest.raises(ValueError) as one:
                [encode_value(reg, v) for v in bad]
            assert str(err.value) == str(one.value)
    assert encode_all(regs[0], []) == [] and decode_all(regs[0], []) == []


def test_a_raw_value_outside_the_block_is_refused_naming_it():
    block = present_block(get_model("sts3215"))  # 6 bytes
    limit = 1 << 48
    for bad in (limit, -1):
        with pytest.raises(OverflowError, match=rf"^{bad} does not fit the 6-byte present block$"):
            block.split(bad)
    # the first value that does not fit is named, past ones that do (0 among them)
    with pytest.raises(OverflowError, match=rf"^{limit} does not fit the 6-byte present block$"):
        block.split_all([0, 7, limit, -1])
    with pytest.raises(OverflowError, match=r"^-1 does not fit the 6-byte present block$"):
        block.split_all([0, -1, limit])


def test_a_load_exactly_max_span_from_the_block_start_is_still_read():
    base = get_model("sts3215")
    regs = dict(base.registers)
    regs["present_load"] = Register(56 + MAX_SPAN - 2, 2, access="r", sign_bit=10, sign_magnitude=True)
    m = dataclasses.replace(base, name="sts-wide", registers=MappingProxyType(regs))
    block = present_block(m)
    assert (block.address, block.length, block.load) == (56, MAX_SPAN, regs["present_load"])
    assert block.byte_order == base.byte_order == "little"


def test_a_block_is_worked_out_once_per_model_record_not_per_name():
    from bridge.servo_models import PerModel

    made = []
    per = PerModel(lambda m: made.append(m) or len(made))
    sts = get_model("sts3215")
    same_name = dataclasses.replace(sts)  # equal fields, another record
    assert [per(sts), per(sts), per(same_name), per(sts)] == [1, 1, 2, 1]
    assert made[0] is sts and made[1] is same_name and len(made) == 2
    per.clear()
    assert per(sts) == 3
    # the cache holds the record: its id cannot go to another model while its value is kept
    gone = dataclasses.replace(sts)
    alive = weakref.ref(gone)
    per(gone)
    del gone
    gc.collect()
    assert alive() is not None
    assert present_block(sts) is present_block(sts)  # the shipped blocks are kept the same way
