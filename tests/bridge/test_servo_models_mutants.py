"""The servo models' value encoding and record lookups, pinned down where mutation testing
(tools/mutate.py) found them loose: the exact range of each kind of register at both edges, in
``encode_value`` and in the array form ``encode_all`` (a wider bound there would put a goal on the
wire with its sign bit flipped), the errors' text, and the lookups' misses."""

from __future__ import annotations

import pytest

from bridge import servo_models
from bridge.servo_models import (
    MODELS,
    Register,
    decode_all,
    decode_value,
    encode_all,
    encode_value,
    get_model,
    value_range,
)

UNSIGNED = Register(0, 2)  # 0..65535
SIGN_MAG = Register(0, 2, sign_bit=15, sign_magnitude=True)  # ±32767, bit 15 the sign (STS position)
SIGN_MAG_10 = Register(0, 2, sign_bit=10, sign_magnitude=True)  # ±1023, bit 10 the sign (STS load)
TWOS = Register(0, 4, sign_bit=31)  # -2^31 .. 2^31 - 1 (X series)

EDGES = [
    # register, lo, hi, (value, raw) pairs at the edges, the errors just past them
    (UNSIGNED, 0, 65535, [(0, 0), (65535, 65535)],
     {-1: "-1 does not fit an unsigned 16-bit register (0..65535)",
      65536: "65536 does not fit an unsigned 16-bit register (0..65535)"}),
    (SIGN_MAG, -32767, 32767, [(32767, 0x7FFF), (-32767, 0xFFFF), (-1, 0x8001), (0, 0)],
     {32768: "32768 exceeds the sign-magnitude limit ±32767",
      -32768: "-32768 exceeds the sign-magnitude limit ±32767"}),
    (SIGN_MAG_10, -1023, 1023, [(1023, 0x3FF), (-1023, 0x7FF), (-5, 0x405)],
     {1024: "1024 exceeds the sign-magnitude limit ±1023",
      -1024: "-1024 exceeds the sign-magnitude limit ±1023"}),
    (TWOS, -(1 << 31), (1 << 31) - 1,
     [((1 << 31) - 1, 0x7FFFFFFF), (-(1 << 31), 0x80000000), (-1, 0xFFFFFFFF)],
     {1 << 31: "2147483648 does not fit a signed 32-bit register (-2147483648..2147483647)",
      -(1 << 31) - 1: "-2147483649 does not fit a signed 32-bit register (-2147483648..2147483647)"}),
]  # fmt: skip


@pytest.mark.parametrize(("reg", "lo", "hi", "pairs", "errors"), EDGES)
def test_each_kind_of_register_takes_exactly_its_range(reg, lo, hi, pairs, errors):
    assert value_range(reg) == (lo, hi)
    for value, raw in pairs:
        assert encode_value(reg, value) == raw
        assert decode_value(reg, raw) == value
    values = [v for v, _ in pairs]
    assert encode_all(reg, values) == [raw for _, raw in pairs]  # the array form, at once
    assert decode_all(reg, [raw for _, raw in pairs]) == values
    for value, text in errors.items():
        with pytest.raises(ValueError) as err:
            encode_value(reg, value)
        assert str(err.value) == text
        with pytest.raises(ValueError) as err:
            encode_all(reg, [*values, value])  # never the fast path past an edge
        assert str(err.value) == text
    assert encode_all(reg, []) == []


def test_a_register_allows_its_listed_values_and_its_range_inclusive():
    listed = Register(11, 1, values=(1, 3, 16))
    ranged = Register(11, 1, range=(5, 9))
    free = Register(11, 1)
    assert [listed.allows(v) for v in (1, 3, 16, 2, 0)] == [True, True, True, False, False]
    assert [ranged.allows(v) for v in (4, 5, 9, 10)] == [False, True, True, False]
    assert free.allows(255) and free.allows(-7)  # the encoding bounds it, not the table
    assert Register(11, 1, values=(3,), range=(0, 1)).allows(3) is False  # both apply
    assert (listed.allowed_text(), ranged.allowed_text(), free.allowed_text()) == ("1, 3, 16", "5..9", "any")


def test_the_lookups_name_what_they_miss():
    sts = get_model("STS3215")  # names are case-blind
    assert sts is MODELS["sts3215"]
    with pytest.raises(KeyError, match=r"servo model sts3215 has no register 'goal_current'"):
        sts.reg("goal_current")
    with pytest.raises(KeyError) as err:
        get_model("sts9999")
    assert err.value.args[0] == f"unknown servo model 'sts9999'; known: {', '.join(MODELS)}"
    assert sts.baud_code(1_000_000) == 0 and sts.baud_code(12345) is None


def test_the_shipped_models_and_families_load_from_the_data_files():
    models, families = servo_models._load_shipped()  # what MODELS and FAMILIES are read from, once
    assert dict(models) == dict(servo_models.MODELS) and dict(families) == dict(servo_models.FAMILIES)
    assert {"xl330-m288", "ax-12a", "sts3215", "scs0009"} <= set(models) and families
    with pytest.raises(AttributeError, match=r"^module 'bridge.servo_models' has no attribute 'MODLES'$"):
        servo_models.MODLES  # noqa: B018
