"""The bus base (``bridge/buses/base.py``), pinned down where mutation testing (tools/mutate.py) found its
tests loose: every goal of a write is checked, not only the first good ones; what a refusal names;
the broadcast torque-off; retry budgets of ping and scan; freshness helpers; which servos an
operation touches."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from bridge.buses.base import BusStats, Reading, StatusDecode, fresh_values
from bridge.buses.mock import ManualClock, MockBus
from bridge.buses.registry import create_bus
from bridge.errors import BusError, BusTimeoutError, SafetyError, ServoFaultError
from bridge.servo_models import get_model

XL = "xl330-m288"


def _bus(n=2, **kw) -> MockBus:
    kw.setdefault("safe_ranges", {sid: (1000, 3000) for sid in range(1, n + 1)})
    return MockBus("mock", 1_000_000, dict.fromkeys(range(1, n + 1), XL), clock=ManualClock(), **kw).open()


@pytest.mark.parametrize(
    "goals",
    [
        {1: 2000, 2: 3001},  # a good int goal first: the rest is still checked
        {1: np.int64(2000), 2: 3001},  # a good numpy goal first
        {1: np.int64(3000), 2: np.int64(999)},
        {1: 2000, 2: 2000.0},
    ],
)
def test_every_goal_of_a_write_is_checked(goals):
    bus = _bus()
    with pytest.raises(SafetyError) as err:
        bus.write_goals(goals)
    assert err.value.servo_id == 2 and bus.writes == []


@pytest.mark.parametrize("edge", [1000, 3000])
def test_numpy_goals_on_the_safe_range_ends_are_sent(edge):
    bus = _bus()
    bus.write_goals({1: np.int64(edge), 2: np.int32(edge)})
    assert bus.writes[-1].values == {1: edge, 2: edge}


def test_a_refusal_names_the_first_bad_servo_its_value_and_limit():
    bus = _bus()
    with pytest.raises(SafetyError) as err:
        bus.write_goals({99: 5, 1: 5000})
    e = err.value
    assert (e.servo_id, e.value, e.limit, e.joint) == (99, 5, None, None)
    assert str(e) == (
        "refused, nothing sent: servo 99 is not on this bus (servos: [1, 2]); "
        "servo 1: goal 5000 ticks is outside its safe range 1000..3000"
    )
    with pytest.raises(SafetyError) as err:
        bus.write_goals({1: 2000, 2: 3500})
    assert (err.value.servo_id, err.value.value, err.value.limit) == (2, 3500, (1000, 3000))


def test_fresh_values_keep_only_fresh_readings_with_a_value():
    readings = {
        1: Reading(10, True, 1.0),
        2: Reading(20, False, None, "no reply"),  # a stale value kept by a caller: not fresh
        3: Reading(None, True, 1.0),
    }
    assert fresh_values(readings) == {1: 10}


def test_stats_copy_is_equal_and_independent():
    stats = BusStats(3, 2, bytes_written=7, bytes_read=9)
    stats.attempt_failures[1] = 4
    stats.read_failures[1] = 2
    stats.consecutive_failures[1] = 1
    copy = stats.copy()
    assert copy == stats
    copy.attempt_failures[1] += 1
    copy.read_failures[1] += 1
    copy.consecutive_failures[1] += 1
    assert (stats.attempt_failures[1], stats.read_failures[1], stats.consecutive_failures[1]) == (4, 2, 1)


def test_repr_says_port_baud_servos_and_state():
    bus = _bus()
    assert repr(bus) == "MockBus('mock', 1000000, servos=[1, 2], open)"
    bus.close()
    assert repr(bus) == "MockBus('mock', 1000000, servos=[1, 2], closed)"


def test_ping_spends_the_budget_it_is_given():
    bus = _bus(retries=2)
    bus.silence(1)
    assert bus.ping(1) is None
    assert (bus.stats.packets_sent, bus.stats.retries) == (3, 2)
    bus.reset_stats()
    assert bus.ping(1, retries=0) is None
    assert (bus.stats.packets_sent, bus.stats.retries) == (1, 0)
    bus.reset_stats()
    assert bus.ping(2, retries=5) == get_model(XL).model_number
    assert (bus.stats.packets_sent, bus.stats.retries) == (1, 0)


def test_scan_pings_each_id_once_by_default_and_every_id_without_a_list():
    bus = _bus()
    bus.silence(2)
    found = bus.scan([1, 2, 3])
    assert found == [(1, get_model(XL).model_number, XL)]
    assert bus.stats.packets_sent == 3  # no retries by default
    bus.reset_stats()
    assert [sid for sid, _, _ in bus.scan()] == [1]
    assert bus.stats.packets_sent == len(MockBus.id_range)


def test_torque_off_all_broadcasts_first_then_confirms_each_servo():
    bus = _bus(n=3)
    bus.set_torque([1, 2, 3], True)
    drained = []
    bus._drain = lambda: drained.append(1)  # count the drain before the exit writes
    bus.writes.clear()
    assert bus.torque_off_all() == []
    first = bus.writes[0]
    assert (first.kind, first.register, first.values) == ("sync", "torque_enable", {1: 0, 2: 0, 3: 0})
    singles = [(w.kind, w.values) for w in bus.writes[1:]]
    assert singles == [("single", {1: 0}), ("single", {2: 0}), ("single", {3: 0})]
    assert drained and not any(s.torque for s in bus.mock_servos.values())


def test_torque_off_all_on_a_closed_bus_says_so_per_servo():
    bus = _bus()
    bus.close()
    failures = bus.torque_off_all()
    assert [(f.servo_id, str(f)) for f in failures] == [
        (1, "servo 1: torque not turned off: bus on mock is not open"),
        (2, "servo 2: torque not turned off: bus on mock is not open"),
    ]


def test_set_torque_touches_only_the_servos_named_and_names_the_silent_ones():
    bus = _bus(n=3)
    bus.set_torque([1], True)
    assert [s.torque for s in bus.mock_servos.values()] == [True, False, False]
    bus.silence(2)
    with pytest.raises(BusTimeoutError) as err:
        bus.set_torque([2, 3], True)
    assert err.value.servo_id == 2
    assert str(err.value) == "torque on not acknowledged by servo(s) 2 (no reply (timeout))"
    with pytest.raises(BusTimeoutError, match=r"^torque off not acknowledged by servo\(s\) 2 "):
        bus.set_torque([2], False)


def test_read_loads_reads_only_the_servos_named():
    bus = _bus(n=3)
    loads = bus.read_loads([2])
    assert list(loads) == [2] and loads[2].ok
    assert bus.stats.packets_sent == 1


def test_a_model_without_a_load_register_reads_as_not_fresh_with_why():
    plain = dataclasses.replace(get_model(XL), name="no-load", load_register=None)
    bus = MockBus("mock", 1_000_000, {1: plain, 2: XL}, clock=ManualClock()).open()
    loads = bus.read_loads()
    assert loads[1] == Reading(None, False, None, error="no-load has no load register")
    assert loads[2].ok and list(loads) == [1, 2]


def test_write_register_names_an_unknown_servo_and_a_silent_one():
    bus = _bus()
    with pytest.raises(BusError) as err:
        bus.write_register(99, "torque_enable", 1)
    assert err.value.servo_id == 99 and bus.writes == []
    bus.silence(1)
    with pytest.raises(BusTimeoutError) as err:
        bus.write_register(1, "torque_enable", 1)
    assert err.value.servo_id == 1
    assert str(err.value).startswith("servo 1: write of torque_enable=1 failed: ")


def test_check_faults_names_the_servo_and_every_fault():
    bus = MockBus("mock", 1_000_000, {1: "ax-12a"}, clock=ManualClock()).open()
    bus.set_fault(1, "overload", "overheating")
    bus.read_positions()
    with pytest.raises(ServoFaultError) as err:
        bus.check_faults()
    assert err.value.servo_id == 1
    assert str(err.value) in (
        "servo 1 reports overload, overheating",
        "servo 1 reports overheating, overload",
    )


class _CountingBus(MockBus):
    """A mock that counts how often the base asks it to settle the line."""

    settles = 0

    def _settle(self) -> None:
        self.settles += 1
        super()._settle()


def test_an_unacknowledged_write_spends_the_budget_counts_it_and_settles_the_next_transaction():
    bus = _CountingBus("mock", 1_000_000, dict.fromkeys((1, 2), XL), clock=ManualClock(), retries=2).open()
    bus.silence(2)
    with pytest.raises(BusTimeoutError) as err:
        bus.set_torque([2], True)
    assert str(err.value) == "torque on not acknowledged by servo(s) 2 (no reply (timeout))"
    assert (bus.stats.packets_sent, bus.stats.retries, bus.stats.attempt_failures[2]) == (3, 2, 3)
    assert bus.settles == 0
    bus.read_positions([1])  # the line may still carry late replies to the failed tries
    assert bus.settles == 1
    bus.read_positions([1])  # a clean transaction: nothing to settle any more
    assert bus.settles == 1


def test_a_read_that_needed_a_retry_settles_the_next_transaction_and_a_clean_one_does_not():
    bus = _CountingBus("mock", 1_000_000, dict.fromkeys((1, 2), XL), clock=ManualClock(), retries=2).open()
    bus.read_positions()
    bus.read_positions()
    assert bus.settles == 0
    bus.fail_reads(1, 1)  # one failed try, then an answer
    r = bus.read_positions()
    assert r[1].ok and r[1].attempts == 2 and bus.settles == 0
    bus.read_positions()
    assert bus.settles == 1
    bus.read_positions()
    assert bus.settles == 1


def test_reads_touch_only_the_servos_named_and_name_an_unknown_one():
    bus = _bus(n=3)
    assert list(bus.read_positions([3, 1])) == [3, 1]
    assert bus.stats.packets_sent == 1
    with pytest.raises(BusError) as err:
        bus.read_positions([1, 99])
    assert err.value.servo_id == 99
    assert str(err.value) == "servo 99 is not on the bus on mock (servos: [1, 2, 3])"


def test_a_failed_read_says_why():
    bus = _bus()
    bus.fail_reads(1, None, reason="checksum mismatch")
    r = bus.read_positions()[1]
    assert (r.ok, r.error, r.attempts) == (False, "checksum mismatch", 3)


def test_construction_keeps_the_budget_and_timeout_and_names_bad_servos():
    bus = MockBus("mock", 1_000_000, {1: XL}, timeout_s=0.02)
    assert bus.retries == 2 and bus.timeout_s == 0.02  # the default budget is 2 (README)
    assert MockBus("mock", 1_000_000, {1: XL}, safe_ranges={1: (2000, 2000)}).safe_ranges == {1: (2000, 2000)}
    with pytest.raises(BusError) as err:
        MockBus("mock", 1_000_000, {300: XL})
    assert err.value.servo_id == 300
    with pytest.raises(BusError) as err:
        MockBus("mock", 1_000_000, {"one": XL})
    assert err.value.servo_id is None
    with pytest.raises(BusError) as err:
        MockBus("mock", 1_000_000, {1: XL}, safe_ranges={1: (1000, 2000), 7: (1000, 2000)})
    assert err.value.servo_id == 7
    with pytest.raises(BusError) as err:
        create_bus("dynamixel2", "loop://", 1_000_000, {3: "ax-12a"})
    assert err.value.servo_id == 3 and "speaks dynamixel1" in str(err.value)


class _RefusingBus(MockBus):
    """A mock whose servo 2 answers every instruction with an instruction error in its status."""

    def _status_byte(self, s):
        return 0x40 if s is self.mock_servos.get(2) else super()._status_byte(s)

    def _decode_status(self, model, error_byte):
        if error_byte == 0x40:
            return StatusDecode(errors=("data limit",))
        return super()._decode_status(model, error_byte)


def test_a_servo_that_refuses_a_read_or_a_write_is_named_with_its_error():
    bus = _RefusingBus("mock", 1_000_000, dict.fromkeys((1, 2), "ax-12a"), clock=ManualClock()).open()
    r = bus.read_positions()
    assert r[1].ok
    assert (r[2].ok, r[2].value, r[2].error) == (False, None, "servo refused the read: data limit")
    with pytest.raises(BusError) as err:
        bus.write_register(2, "torque_enable", 1)
    assert err.value.servo_id == 2 and str(err.value) == "servo 2 refused torque_enable=1: data limit"
    bus.write_register(1, "torque_enable", 1)  # servo 1 is fine


def test_an_open_that_fails_with_a_bug_is_not_taken_for_a_port_error():
    class Broken(MockBus):
        def _open(self):
            raise ValueError("a bug, not a port")

    bus = Broken("mock", 1_000_000, {1: XL})
    with pytest.raises(ValueError, match="a bug, not a port"):
        bus.open()
    assert not bus.is_open


def test_scan_lists_a_servo_of_an_unknown_model_with_no_name():
    odd = dataclasses.replace(get_model(XL), name="odd", model_number=9999)
    bus = MockBus("mock", 1_000_000, {1: odd}, clock=ManualClock()).open()
    assert bus.scan([1]) == [(1, 9999, None)]


def test_a_vanished_port_error_names_the_port():
    bus = _bus()
    bus.vanish()
    with pytest.raises(BusError) as err:
        bus.read_positions()
    assert err.value.port == "mock"


def test_after_a_settled_write_the_next_transaction_does_not_settle_again():
    bus = _CountingBus("mock", 1_000_000, dict.fromkeys((1, 2), XL), clock=ManualClock(), retries=1).open()
    bus.silence(2)
    with pytest.raises(BusTimeoutError):
        bus.set_torque([2], True)
    bus.set_torque([1], True)  # settles first
    bus.set_torque([1], False)  # a clean transaction before it: no settle
    assert bus.settles == 1


def test_a_read_that_failed_without_retries_still_settles_the_next_transaction():
    bus = _CountingBus("mock", 1_000_000, dict.fromkeys((1, 2), XL), clock=ManualClock(), retries=0).open()
    bus.fail_reads(1, 1)
    assert not bus.read_positions()[1].ok
    bus.read_positions()
    assert bus.settles == 1


def test_set_torque_names_every_servo_that_did_not_acknowledge():
    bus = _bus(n=3)
    bus.silence(1)
    bus.silence(3)
    with pytest.raises(BusTimeoutError) as err:
        bus.set_torque([1, 2, 3], True)
    assert str(err.value) == (
        "torque on not acknowledged by servo(s) 1 (no reply (timeout)), 3 (no reply (timeout))"
    )


def test_torque_off_all_says_which_servos_did_not_acknowledge_and_when_the_port_is_gone():
    bus = _bus()
    bus.silence(2)
    failures = bus.torque_off_all()
    assert [(type(f), f.servo_id, str(f)) for f in failures] == [
        (BusTimeoutError, 2, "servo 2: torque off not acknowledged (no reply (timeout))")
    ]
    bus.vanish()
    failures = bus.torque_off_all()
    assert [f.servo_id for f in failures] == [1, 2]
    assert all(type(f).__name__ == "PortError" for f in failures)
    assert str(failures[0]).startswith("servo 1: torque not turned off: ")


# -- from the bus base's mutation run on today's code ---------------------------------------------


def test_a_servo_fault_travels_with_its_load_reading_as_with_its_position():
    bus = _bus()
    bus.set_fault(1, "overload")
    positions, loads = bus.read_present(loads=[1, 2])
    assert positions[1].ok and loads[1].ok
    assert positions[1].fault == loads[1].fault and "overload" in str(loads[1].fault)
    assert loads[2].fault is None
    assert bus.read_loads([1])[1].fault == positions[1].fault


def test_a_torque_off_that_fails_with_a_non_bus_error_is_reported_as_bus_errors_per_servo():
    bus = _bus()

    def broken(register, values):
        raise RuntimeError("the SDK fell over")

    bus._write_each = broken
    failures = bus.torque_off_all()
    assert [(type(f), f.servo_id) for f in failures] == [(BusError, 1), (BusError, 2)]
    assert str(failures[1]) == "servo 2: torque not turned off: the SDK fell over"
