"""The bus base's read path (``bridge/buses/base.py``), pinned down where mutation testing
(tools/mutate.py) found it loose: the ``auto`` probe stepping down from FAST_SYNC_READ to SYNC_READ to
one READ per servo; what each reading carries (value, time, tries, fault) on the first try and after
a retry, in the array form the drive loop uses and in the per-servo form; the health block; the
status decoding's shortcuts (a clean status, a stray ID, an alert without details); buses of mixed
models; why a failed read or write says it failed."""

from __future__ import annotations

import dataclasses
from types import MappingProxyType

import numpy as np
import pytest

from bridge.buses.base import HEALTH_BLOCK, Bus, Reading, StatusDecode
from bridge.buses.mock import ManualClock, MockBus
from bridge.errors import BusError, BusTimeoutError, PortError
from bridge.servo_models import get_model

XL = "xl330-m288"  # Dynamixel 2.0: FAST_SYNC_READ, faults as an alert bit with details in register 70
AX = "ax-12a"  # Protocol 1.0: no group read, faults as bits of the status byte


def _mock(servos, cls=MockBus, **kw) -> MockBus:
    kw.setdefault("clock", ManualClock(2.5))
    return cls("mock", 1_000_000, servos, **kw).open()


def _ticks(bus, ids):
    return [bus.mock_servos[sid].ticks for sid in ids]


# ------------------------------------------------------------------ the auto probe
class _OldFirmware(MockBus):
    """A mock whose firmware keeps silent to the group reads its models list (``ignore``: "fast"
    for FAST_SYNC_READ, "sync" for SYNC_READ), as older firmware does; the backend records a failure
    for each servo, and ``stray`` a status byte too (what a garbled reply can leave). ``mute``: the
    servos whose single READ goes unanswered with nothing recorded. Every hook call is logged."""

    def __init__(self, *a, ignore=("fast",), stray=0, mute=(), **kw):
        self.ignore, self.stray, self.mute, self.calls = ignore, stray, mute, []
        super().__init__(*a, **kw)

    def _group(self, kind, reg, ids):
        self.calls.append((kind, tuple(ids)))
        if kind not in self.ignore:
            return getattr(super(), f"_{'fast_' if kind == 'fast' else ''}sync_read")(reg, ids)
        for sid in ids:
            self._record_failure(sid, f"no answer to the {kind} read")
            if self.stray:
                self._record_status(sid, self.stray)
        return dict.fromkeys(ids)

    def _fast_sync_read(self, reg, ids):
        return self._group("fast", reg, ids)

    def _sync_read(self, reg, ids):
        return self._group("sync", reg, ids)

    def _read(self, servo_id, reg):
        self.calls.append(("read", servo_id))
        return None if servo_id in self.mute else super()._read(servo_id, reg)


def test_a_new_bus_reports_its_setting_and_scheme_and_has_not_probed():
    assert _mock({1: XL, 2: XL}).read_report() == {
        "sync_read": "on",
        "scheme": "fast",
        "probed": False,
        "notes": [],
    }
    auto = _mock({1: XL}, sync_read="auto")
    assert auto.read_report() == {"sync_read": "auto", "scheme": "fast", "probed": False, "notes": []}
    auto.read_positions()
    assert auto.read_report()["probed"] is True


def test_auto_keeps_fast_sync_read_where_the_firmware_answers_it():
    bus = _mock({1: XL, 2: XL}, _OldFirmware, sync_read="auto", ignore=())
    readings = bus.read_positions()
    assert [r.value for r in readings.values()] == _ticks(bus, [1, 2])
    assert bus.calls == [("fast", (1, 2))]
    assert bus.read_report() == {"sync_read": "auto", "scheme": "fast", "probed": True, "notes": []}


def test_auto_steps_down_to_sync_read_where_fast_goes_unanswered_and_stays_there():
    bus = _mock({1: XL, 2: XL}, _OldFirmware, sync_read="auto", ignore=("fast",), stray=0x80)
    readings = bus.read_positions()
    # the first read already answers, from the plain SYNC_READ, on its first try
    assert [(r.ok, r.value, r.time, r.attempts) for r in readings.values()] == [
        (True, v, 2.5, 1) for v in _ticks(bus, [1, 2])
    ]
    assert bus.calls == [("fast", (1, 2)), ("sync", (1, 2))]
    assert (bus.stats.packets_sent, bus.stats.retries, sum(bus.stats.attempt_failures.values())) == (2, 0, 0)
    assert bus.faults() == {}  # the stray alert came with the unanswered read: dropped with it
    assert bus.read_report() == {
        "sync_read": "auto",
        "scheme": "sync",
        "probed": True,
        "notes": ["no servo (1, 2) answered FAST_SYNC_READ (0x8A): plain SYNC_READ"],
    }
    bus.read_positions()
    assert bus.calls[2:] == [("sync", (1, 2))]  # no second probe


def test_auto_steps_down_to_one_read_per_servo_where_no_group_read_is_answered():
    bus = _mock({1: XL, 2: XL, 3: XL}, _OldFirmware, sync_read="auto", ignore=("fast", "sync"), retries=0)
    bus.mute = (3,)
    readings = bus.read_positions()
    assert [(r.ok, r.value) for r in readings.values()][:2] == [(True, v) for v in _ticks(bus, [1, 2])]
    # servo 3's READ went unanswered with nothing said: "no reply", not the probe's words
    assert (readings[3].ok, readings[3].error) == (False, "no reply")
    assert bus.calls == [("fast", (1, 2, 3)), ("sync", (1, 2, 3)), ("read", 1), ("read", 2), ("read", 3)]
    assert bus.stats.packets_sent == 5
    assert bus.read_report()["scheme"] == "single"
    assert bus.read_report()["notes"] == [
        "no servo (1, 2, 3) answered FAST_SYNC_READ (0x8A): plain SYNC_READ",
        "no servo (1, 2, 3) answered SYNC_READ (0x82): one READ per servo",
    ]
    bus.mute = ()
    bus.read_positions()
    assert bus.calls[5:] == [("read", 1), ("read", 2), ("read", 3)]


def test_auto_steps_down_from_sync_read_straight_to_single_reads():
    bus = _mock({1: "sts3215", 2: "sts3215"}, _OldFirmware, sync_read="auto", ignore=("sync",))
    readings = bus.read_positions()
    assert [r.value for r in readings.values()] == _ticks(bus, [1, 2])
    assert bus.calls == [("sync", (1, 2)), ("read", 1), ("read", 2)]
    assert bus.read_report()["notes"] == ["no servo (1, 2) answered SYNC_READ (0x82): one READ per servo"]


def test_a_group_read_one_servo_answers_is_no_reason_to_step_down():
    class _HalfDeaf(_OldFirmware):
        def _fast_sync_read(self, reg, ids):
            got = super()._fast_sync_read(reg, ids)
            return {**got, 2: None}

    bus = _mock({1: XL, 2: XL}, _HalfDeaf, sync_read="auto", ignore=(), retries=1)
    readings = bus.read_positions()
    assert readings[1].ok and not readings[2].ok
    assert bus.read_report()["scheme"] == "fast" and bus.read_report()["notes"] == []
    assert bus.calls == [("fast", (1, 2)), ("fast", (2,))]  # the retry, still a fast read


# ------------------------------------------------------------------ what a reading carries
def test_the_array_read_carries_values_times_tries_and_masks_of_each_servo():
    bus = _mock({1: XL, 2: XL, 3: XL}, retries=1)
    bus.fail_reads(3, None)
    read = bus.read_present_arrays([3, 1])
    assert read.ids == (3, 1)
    assert read.positions.tolist() == [0, bus.mock_servos[1].ticks]
    assert read.ok.tolist() == [False, True] and read.load_ok.tolist() == [False, True]
    assert np.isnan(read.times[0]) and read.times[1] == 2.5
    assert read.attempts.tolist() == [2, 1]
    assert read.errors == {3: "no reply (timeout)"}
    clean = bus.read_present_arrays([1, 2])  # every servo fresh: the at-once path
    assert clean.ok.tolist() == [True, True] and clean.load_ok.tolist() == [True, True]
    assert clean.times.tolist() == [2.5, 2.5] and clean.attempts.tolist() == [1, 1]
    assert clean.positions.tolist() == _ticks(bus, [1, 2])
    assert clean.loads.tolist() == [bus.mock_servos[1].load, bus.mock_servos[2].load]


def _dtypes(read):
    return [a.dtype for a in (read.positions, read.loads, read.ok, read.load_ok, read.times, read.attempts)]


def test_the_array_read_has_the_same_dtypes_on_every_path():
    """int64 ticks and tries, bool masks, float times (NaN where none), also where a servo failed
    or the block has no load, and with a clock that counts in whole numbers."""
    want = [np.int64, np.int64, np.bool_, np.bool_, np.float64, np.int64]
    bus = MockBus("mock", 1_000_000, {1: XL, 2: XL}, clock=lambda: 3, retries=0).open()
    assert _dtypes(bus.read_present_arrays()) == want
    bus.fail_reads(2, None)
    assert _dtypes(bus.read_present_arrays()) == want
    plain = dataclasses.replace(get_model(XL), name="no-load", load_register=None)
    assert _dtypes(_mock({1: plain}).read_present_arrays()) == want


def test_read_present_hands_back_both_kinds_in_the_order_asked():
    bus = _mock({1: XL, 2: XL, 3: XL})
    positions, loads = bus.read_present([3, 1])
    assert list(positions) == list(loads) == [3, 1]
    positions, loads = bus.read_present([3, 1], loads=[1])
    assert list(positions) == [3, 1] and list(loads) == [1]


def test_a_block_without_a_load_has_no_fresh_load_in_either_path():
    plain = dataclasses.replace(get_model(XL), name="no-load", load_register=None)
    bus = _mock({1: plain, 2: plain}, retries=0)
    assert bus.read_present_arrays().load_ok.tolist() == [False, False]
    bus.fail_reads(2, None)  # one servo failed: servo by servo
    read = bus.read_present_arrays()
    assert read.ok.tolist() == [True, False] and read.load_ok.tolist() == [False, False]


def test_a_mixed_bus_splits_each_servo_by_its_own_block_for_every_id_list():
    bus = _mock({1: XL, 2: "sts3215", 3: "sts3215"})
    for ids in ([1], [2], [1, 2, 3], [3, 2], [1]):
        read = bus.read_present_arrays(ids)
        assert read.positions.tolist() == _ticks(bus, ids), ids
        assert read.ok.all() and read.load_ok.all()


def test_a_reading_after_a_retry_carries_its_time_tries_and_every_fault():
    bus = _mock({1: AX, 2: AX}, retries=2)
    bus.set_fault(1, "overheating", "overload")
    clean = bus.read_positions()[1]
    bus.fail_reads(1, 1)
    again = bus.read_positions()[1]
    assert (clean.attempts, again.attempts) == (1, 2)
    assert clean.time == again.time == 2.5
    assert clean.fault == again.fault == "overheating, overload"


def test_read_register_hands_back_the_servos_named_decoded_with_time_tries_and_fault():
    bus = _mock({1: XL, 2: XL})
    bus.mock_servos[2].registers["homing_offset"] = -100
    bus.set_fault(2, "overload")
    got = bus.read_register("homing_offset", [2])
    assert list(got) == [2]
    assert got[2] == Reading(-100, True, 2.5, None, 1, "overload")
    bus.fail_reads(2, 1)
    assert bus.read_register("homing_offset", [2])[2].attempts == 2


def test_read_loads_touches_only_the_servos_named():
    bus = _mock({1: XL, 2: XL, 3: XL}, retries=1)
    bus.silence(3)
    assert list(bus.read_loads([2])) == [2]
    assert bus.stats.read_failures[3] == 0 and bus.stats.attempt_failures[3] == 0


def test_a_load_register_too_far_from_position_is_not_read_and_says_so():
    xl = get_model(XL)
    regs = dict(xl.registers)
    regs["present_current"] = dataclasses.replace(regs["present_current"], address=200)
    far = dataclasses.replace(xl, name="far-load", registers=MappingProxyType(regs))
    bus = _mock({1: far})
    assert bus.read_loads()[1] == Reading(
        None, False, None, error="far-load has its load too far from position"
    )
    assert bus.read_positions()[1].ok


# ------------------------------------------------------------------ the health block
def test_read_health_gives_the_temperature_reading_and_voltage_of_the_servos_named():
    bus = _mock({1: XL, 2: XL, 3: XL}, retries=0)
    bus.mock_servos[1].registers.update(present_temperature=45, present_input_voltage=118)
    bus.set_fault(1, "overheating")
    bus.silence(2)
    temperatures, volts = bus.read_health([1, 2])
    assert list(temperatures) == list(volts) == [1, 2]
    assert temperatures[1] == Reading(45, True, 2.5, None, 1, "overheating")
    assert volts[1] == pytest.approx(11.8)
    assert (temperatures[2].ok, temperatures[2].value, temperatures[2].error) == (
        False,
        None,
        "no reply (timeout)",
    )
    assert volts[2] is None
    assert bus.stats.read_failures[3] == 0  # not named: not read


def test_a_model_without_a_health_block_has_no_health_plan():
    xl = get_model(XL)
    regs = {k: v for k, v in xl.registers.items() if k != "present_temperature"}
    cold = dataclasses.replace(xl, name="no-thermometer", registers=MappingProxyType(regs))
    bus = _mock({1: cold, 2: XL})
    assert list(bus.read_health()[0]) == [2]
    with pytest.raises(
        KeyError, match="no-thermometer has no voltage and temperature registers side by side"
    ):
        bus._reg_of(1, HEALTH_BLOCK)


def test_a_health_block_is_read_only_and_found_whichever_register_comes_first():
    from bridge.buses.health import health_block
    from bridge.servo_models import Register

    xl = get_model(XL)
    block = health_block(xl)  # voltage @144 (2), temperature @146 (1)
    assert (block.register, block.byte_order) == (Register(144, 3, access="r"), "little")
    regs = dict(xl.registers)
    regs["present_temperature"] = Register(144, 1, access="r")
    regs["present_input_voltage"] = Register(145, 2, access="r")
    swapped = dataclasses.replace(xl, name="temperature-first", registers=MappingProxyType(regs))
    block = health_block(swapped)
    assert block.register == Register(144, 3, access="r")
    assert block.split(int.from_bytes(bytes([40, 120, 0]), "little")) == (pytest.approx(12.0), 40)


def test_a_model_without_a_voltage_register_has_no_health_block():
    from bridge.buses.health import VOLTAGE_REGISTERS, health_block

    xl = get_model(XL)
    regs = {k: v for k, v in xl.registers.items() if k not in VOLTAGE_REGISTERS}
    assert (
        health_block(dataclasses.replace(xl, name="no-voltmeter", registers=MappingProxyType(regs))) is None
    )


# ------------------------------------------------------------------ status decoding
class _Statuses(MockBus):
    """A mock whose replies carry the status bytes in ``bytes_of`` {id: byte} (others: the mock's),
    statuses from IDs not on the bus in ``strays`` (recorded first), and whose register-70 reads
    (the hardware error detail) go unanswered while ``no_detail``."""

    def __init__(self, *a, **kw):
        self.bytes_of, self.strays, self.no_detail = {}, {}, False
        super().__init__(*a, **kw)
        self._recount()

    def _recount(self) -> None:
        super()._recount()
        self._unwell = 1  # always the careful path, where each status is the mock's to choose

    def _group_read(self, reg, ids, support):
        for sid, byte in self.strays.items():
            self._record_status(sid, byte)
        return super()._group_read(reg, ids, support)

    def _status_byte(self, s):
        sid = next(k for k, v in self.mock_servos.items() if v is s)
        return self.bytes_of.get(sid, super()._status_byte(s))

    def _read(self, servo_id, reg):
        if self.no_detail and reg == self.servos[servo_id].reg("hardware_error_status"):
            return None
        return super()._read(servo_id, reg)


def test_a_status_from_an_id_not_on_the_bus_is_kept_as_seen_and_does_not_hide_the_others():
    bus = _mock({1: AX, 2: AX}, _Statuses)
    bus.strays = {99: 0}
    bus.read_positions()
    assert bus.faults() == {} and bus.last_status()[99] == 0
    bus.strays = {99: 0x04}
    bus.set_fault(2, "overheating")
    bus.read_positions()
    assert bus.faults() == {2: ("overheating",)} and bus.last_status()[99] == 0x04


def test_an_alert_with_no_detail_register_is_a_hardware_error_or_the_fault_already_known():
    class _AlertingAX(_Statuses):
        def _decode_status(self, model, error_byte):
            if error_byte == 0x80:
                return StatusDecode(detail=True)
            return super()._decode_status(model, error_byte)

    bus = _mock({1: AX, 2: AX}, _AlertingAX)
    bus.bytes_of = {1: 0x80}
    bus.read_positions()
    assert bus.faults() == {1: ("hardware error",)}
    bus.bytes_of = {1: 0x04, 2: 0x04}
    bus.read_positions()
    bus.bytes_of = {1: 0x80, 2: 0x80}  # a new alert on a servo known to overheat: still that
    bus.read_positions()
    assert bus.faults() == {1: ("overheating",), 2: ("overheating",)}


def test_an_alert_whose_details_cannot_be_read_says_so_or_keeps_what_was_known():
    bus = _mock({1: XL, 2: XL}, _Statuses)
    bus.bytes_of = {1: 0x80}  # an alert with register 70 at 0: a fault with no name
    bus.read_positions()
    assert bus.faults() == {1: ("hardware error",)}
    bus.bytes_of = {}
    bus.read_positions()
    bus.no_detail = True
    bus.bytes_of = {2: 0x80}
    bus.read_positions()
    assert bus.faults() == {2: ("hardware error (details unreadable)",)}
    bus.no_detail = False
    bus.set_fault(1, "overheating")
    bus.bytes_of = {}
    bus.read_positions()
    assert bus.faults()[1] == ("overheating",)
    bus.no_detail, bus.bytes_of = True, {1: 0x81}  # another alert byte, details unreadable
    bus.read_positions()
    assert bus.faults()[1] == ("overheating",)


def test_a_clean_status_is_never_decoded_as_an_earlier_faulty_byte():
    bus = _mock({1: AX, 2: AX})
    bus.set_fault(1, "input voltage")  # status byte 1, decoded and kept before any clean one
    bus.read_positions()
    bus.set_fault(1)
    bus.read_positions()
    assert bus.faults() == {}


def test_a_faulty_byte_after_clean_ones_is_still_that_fault():
    bus = _mock({1: AX, 2: AX})
    bus.read_positions()  # clean statuses first: the decode of 0 made and kept
    bus.set_fault(2, "input voltage")
    bus.read_positions()
    assert bus.faults() == {2: ("input voltage",)}


def test_where_a_clean_status_asks_for_the_detail_every_status_is_asked_about():
    class _AskAlways(MockBus):
        def _decode_status(self, model, error_byte):
            return StatusDecode(detail=True)

    bus = _mock({1: XL, 2: XL}, _AskAlways)
    bus.read_positions()
    assert bus.stats.packets_sent == 3  # the read, and register 70 of each servo
    assert bus.faults() == {1: ("hardware error",), 2: ("hardware error",)}


# ------------------------------------------------------------------ schemes, writes, the line
def test_read_scheme_names_a_mixed_bus_and_an_empty_one():
    assert _mock({1: XL, 2: AX}).read_scheme() == "mixed"  # a fast group and single reads
    assert _mock({}).read_scheme() == "single"
    assert _mock({1: AX}).read_scheme() == "single"
    assert _mock({1: "sts3215"}).read_scheme() == "sync"


def test_goals_of_models_sharing_a_goal_register_address_are_each_encoded_by_its_own_model():
    bus = _mock({1: "sts3215", 2: "scs0009"})
    bus.write_goals({1: 3000, 2: 700})
    assert (bus.mock_servos[1].goal, bus.mock_servos[2].goal) == (3000, 700)


def test_a_write_unanswered_without_a_reason_says_no_reply():
    class _Mute(MockBus):
        def _write(self, servo_id, reg, raw):
            return False

    bus = _mock({1: XL}, _Mute, retries=1)
    with pytest.raises(BusTimeoutError, match=r"^servo 1: write of torque_enable=1 failed: no reply$"):
        bus.write_register(1, "torque_enable", 1)


def test_a_refusal_names_every_error_of_the_status():
    class _Refusing(MockBus):
        def _status_byte(self, s):
            return 0x40

        def _decode_status(self, model, error_byte):
            return StatusDecode(errors=("data limit", "access")) if error_byte == 0x40 else StatusDecode()

    bus = _mock({1: AX}, _Refusing)
    with pytest.raises(BusError, match=r"^servo 1 refused torque_enable=1: data limit, access$"):
        bus.write_register(1, "torque_enable", 1)
    assert bus.read_positions()[1].error == "servo refused the read: data limit, access"


def test_a_line_problem_is_a_port_error_naming_the_port():
    class _Echo(MockBus):
        def _line_problem(self):
            return "it hears its own packets"

    bus = _mock({1: XL}, _Echo)
    with pytest.raises(PortError, match=r"^port mock: it hears its own packets$") as err:
        bus.read_positions()
    assert err.value.port == "mock"


def test_is_open_is_false_before_open_and_after_close():
    bus = MockBus("mock", 1_000_000, {1: XL}, clock=ManualClock())
    assert bus.is_open is False
    bus.open()
    assert bus.is_open is True
    bus.close()
    assert bus.is_open is False


def test_an_unknown_sync_read_setting_is_refused_with_the_choices():
    with pytest.raises(BusError, match=r"^sync_read must be one of auto, on, off, got 'sometimes'$"):
        MockBus("mock", 1_000_000, {1: XL}, sync_read="sometimes")


class _Pinging(MockBus):
    """A mock whose backend PINGs the broadcast ID: servos 3 and 1 answer, in that order, and the
    replies leave a status behind (as a backend's parse of them may)."""

    has_broadcast_ping = True

    def _broadcast_ping(self):
        self._record_status(3, 0x04)
        return {3: 1200, 1: 1190}


def test_a_broadcast_ping_is_one_packet_whose_answers_come_in_id_order_and_leave_no_status():
    bus = _mock({1: AX}, _Pinging)
    bus.read_positions()
    found = bus.broadcast_ping()
    assert list(found.items()) == [(1, 1190), (3, 1200)]
    assert bus.stats.packets_sent == 2  # the read's, and the ping's one
    bus.read_positions()
    assert bus.faults() == {} and 3 not in bus.last_status()


def test_a_bus_without_a_broadcast_ping_says_so_and_sends_nothing():
    bus = _mock({1: XL})
    assert bus.broadcast_ping() is None and bus.stats.packets_sent == 0
    with pytest.raises(NotImplementedError, match=r"^MockBus has no broadcast ping$"):
        Bus._broadcast_ping(bus)
    with pytest.raises(NotImplementedError, match=r"^MockBus has no FAST_SYNC_READ$"):
        Bus._fast_sync_read(bus, get_model(XL).reg("present_position"), [1])


class _Bare(Bus):
    """The least a backend implements: nothing answers."""

    protocol = "mock"
    id_range = range(0, 254)

    def _open(self):
        pass

    def _close(self):
        pass

    def _ping(self, servo_id):
        return None

    def _sync_write(self, reg, raw):
        pass

    def _sync_read(self, reg, ids):
        return dict.fromkeys(ids)

    def _read(self, servo_id, reg):
        return None

    def _write(self, servo_id, reg, raw):
        return False

    def _drain(self):
        pass


def test_a_backend_that_does_not_say_gets_two_retries_and_no_timeout_of_its_own():
    bus = _Bare("bare", 57_600, {1: XL}).open()
    assert (bus.retries, bus.timeout_s, bus.sync_read) == (2, None, "on")
    assert bus.read_positions()[1].attempts == 3
