"""The mock bus beyond the contract: motion model, obstacle contact and load, firmware limits,
fault hooks, the write record, and mixed models."""

from __future__ import annotations

import pytest

from bridge.buses.mock import ManualClock, MockBus
from bridge.errors import BusError, BusTimeoutError, PortError


def make(servos=None, **kw) -> tuple[MockBus, ManualClock]:
    clock = ManualClock()
    bus = MockBus("mock", 1_000_000, servos or {1: "xl330-m288"}, clock=clock, **kw)
    return bus.open(), clock


def test_motion_is_bounded_by_speed_and_reaches_the_goal():
    bus, clock = make(speed=1000.0, positions={1: 1000})
    bus.set_torque([1], True)
    bus.write_goals({1: 3000})
    clock.advance(0.5)
    assert bus.read_positions()[1].value == 1500  # 1000 ticks/s for 0.5 s
    clock.advance(0.25)
    assert bus.read_positions()[1].value == 1750
    clock.advance(10)
    assert bus.read_positions()[1].value == 3000  # and stays at the goal
    bus.write_goals({1: 2900})
    clock.advance(0.05)
    assert bus.read_positions()[1].value == 2950  # the way back too


def test_servos_only_move_while_torque_is_on():
    bus, clock = make(speed=1000.0, positions={1: 1000})
    bus.write_goals({1: 2000})
    clock.advance(1.0)
    assert bus.read_positions()[1].value == 1000
    bus.set_torque([1], True)
    clock.advance(0.1)
    assert bus.read_positions()[1].value == 1100
    bus.set_torque([1], False)
    clock.advance(1.0)
    assert bus.read_positions()[1].value == 1100


def test_default_start_is_the_safe_range_centre_and_speed_one_turn_per_second():
    bus, clock = make({1: "ax-12a", 2: "xl330-m288"}, safe_ranges={2: (100, 301)})
    assert {s: r.value for s, r in bus.read_positions().items()} == {1: 512, 2: 201}
    bus.set_torque([2], True)
    bus.write_goals({2: 301})
    clock.advance(0.01)  # 4096 ticks/s -> 40.96 ticks
    assert bus.read_positions()[2].value == 242


def wall(limit: int, servo_id: int = 1):
    """A synthetic obstacle: servo ``servo_id`` cannot move past tick ``limit``."""
    calls = []

    def obstacle(proposed: dict[int, int]) -> dict[int, int | None]:
        calls.append(dict(proposed))
        return {servo_id: limit}

    return obstacle, calls


def test_an_obstacle_stops_the_servo_and_it_reports_contact_load():
    obstacle, calls = wall(1500)
    bus, clock = make(speed=1000.0, positions={1: 1000}, obstacle=obstacle, contact_load=350, free_load=10)
    bus.set_torque([1], True)
    bus.write_goals({1: 3000})
    clock.advance(0.2)
    assert bus.read_positions()[1].value == 1200
    assert bus.read_loads()[1].value == 10  # moving freely
    clock.advance(2.0)
    assert bus.read_positions()[1].value == 1500  # not past the wall
    assert bus.read_loads()[1].value == 350  # pressed against it
    assert bus.mock_servos[1].pressed
    assert calls and all(isinstance(v, int) for c in calls for v in c.values())


def test_backing_away_from_the_obstacle_is_free_and_the_load_drops():
    obstacle, _ = wall(1500)
    bus, clock = make(speed=1000.0, positions={1: 1000}, obstacle=obstacle)
    bus.set_torque([1], True)
    bus.write_goals({1: 3000})
    clock.advance(2.0)
    assert bus.read_loads()[1].value == 400
    bus.write_goals({1: 1200})
    clock.advance(0.1)
    assert bus.read_positions()[1].value == 1400
    clock.advance(1.0)
    assert bus.read_positions()[1].value == 1200
    assert bus.read_loads()[1].value == 0  # at rest, nothing pressing


def test_obstacle_from_above_blocks_downward_motion_with_a_signed_load():
    obstacle, _ = wall(800)
    bus, clock = make(speed=1000.0, positions={1: 1000}, obstacle=obstacle)
    bus.set_torque([1], True)
    bus.write_goals({1: 100})
    clock.advance(5.0)
    assert bus.read_positions()[1].value == 800
    assert bus.read_loads()[1].value == -400  # pushing toward lower ticks


def test_obstacle_that_depends_on_the_other_servos_pose():
    """A coupled block (like a phalanx touching an object): servo 2 is blocked at 2000 only once
    servo 1 has passed 1500."""

    def obstacle(proposed):
        return {2: 2000 if proposed[1] >= 1500 else None}

    bus, clock = make(
        {1: "xl330-m288", 2: "xl330-m288"}, speed=1000.0, positions={1: 1000, 2: 1000}, obstacle=obstacle
    )
    bus.set_torque([1, 2], True)
    bus.write_goals({1: 3000, 2: 3000})
    clock.advance(5.0)
    pos = {s: r.value for s, r in bus.read_positions().items()}
    assert pos == {1: 3000, 2: 2000}
    loads = bus.read_loads()
    assert loads[2].value == 400 and loads[1].value == 0


def test_every_write_that_reached_the_bus_is_recorded():
    bus, clock = make({1: "sts3215", 2: "sts3215"})
    bus.set_torque([1, 2], True)
    clock.advance(1)
    bus.write_goals({1: 100, 2: 200})
    kinds = [(w.kind, w.register, w.values) for w in bus.writes]
    assert kinds == [
        ("single", "torque_enable", {1: 1}),
        ("single", "torque_enable", {2: 1}),
        ("sync", "goal_position", {1: 100, 2: 200}),
    ]
    assert bus.goal_writes(2)[0].time == 1.0


def test_mixed_models_get_one_packet_per_register_layout():
    bus, _ = make({1: "xl330-m288", 2: "xm430-w350", 3: "ax-12a"})
    sent = bus.stats.packets_sent
    bus.write_goals({1: 10, 2: 20, 3: 30})
    assert bus.stats.packets_sent - sent == 2  # X series share a table; the AX-12A has its own
    assert [w.values for w in bus.goal_writes()] == [{1: 10, 2: 20}, {3: 30}]


def test_firmware_limit_registers_refuse_goals_like_the_real_firmware():
    bus, _ = make()
    bus.write_register(1, "max_position_limit", 3000)
    bus.write_goals({1: 3500})  # inside the bus's safe range (the model's), outside the firmware's
    assert bus.mock_servos[1].goal != 3500
    assert bus.refused[-1].values == {1: 3500}
    with pytest.raises(BusError, match="servo 1 refused goal_position=3500"):
        bus.write_register(1, "goal_position", 3500)


def test_a_silent_servo_fails_reads_and_acknowledged_writes():
    bus, _ = make({1: "xl330-m288", 2: "xl330-m288"}, retries=1)
    bus.silence(2)
    assert bus.ping(2) is None and bus.ping(1) == 1200
    r = bus.read_positions()
    assert r[1].ok and not r[2].ok and "no reply" in r[2].error
    with pytest.raises(BusTimeoutError) as info:
        bus.set_torque([1, 2], True)
    assert info.value.servo_id == 2 and "servo(s) 2" in str(info.value)
    assert bus.mock_servos[1].torque  # servo 1 was still tried and turned on
    failures = bus.torque_off_all()
    assert [e.servo_id for e in failures] == [2] and not bus.mock_servos[1].torque
    bus.silence(2, False)
    assert bus.read_positions()[2].ok


def test_fail_reads_with_a_reason():
    bus, _ = make(retries=0)
    bus.fail_reads(1, 1, reason="corrupt reply")
    assert bus.read_positions()[1].error == "corrupt reply"
    assert bus.read_positions()[1].ok


def test_fault_with_shutdown_drops_torque_and_clears():
    bus, _ = make({1: "sts3215"})
    bus.set_torque([1], True)
    bus.set_fault(1, "overheating", torque_off=True)
    assert not bus.mock_servos[1].torque
    assert bus.read_positions()[1].fault == "overheating"
    bus.set_fault(1)
    assert bus.read_positions()[1].fault is None and bus.faults() == {}
    with pytest.raises(ValueError, match="no fault"):
        bus.set_fault(1, "bored")


def test_dynamixel_2_faults_come_from_the_hardware_error_register():
    bus, _ = make({1: "xl330-m288"})
    bus.set_fault(1, "overload", "overheating")
    sent = bus.stats.packets_sent
    r = bus.read_positions()[1]
    assert r.fault == "overheating, overload"
    assert bus.last_status()[1] == 0x80
    assert bus.stats.packets_sent - sent == 2  # the read + one read of register 70
    sent = bus.stats.packets_sent
    bus.read_positions()
    assert bus.stats.packets_sent - sent == 1  # the same alert again: not re-read


def test_a_vanished_port_raises_port_error_and_torque_off_all_does_not():
    bus, _ = make()
    bus.vanish()
    with pytest.raises(PortError, match="mock"):
        bus.read_positions()
    failures = bus.torque_off_all()
    assert [e.servo_id for e in failures] == [1]
    bus.close()
    bus.close()


@pytest.mark.parametrize(
    "kind, hint", [("missing", "plugged in"), ("busy", "another program"), ("denied", "dialout")]
)
def test_open_errors_are_one_line_with_a_hint(kind, hint):
    bus = MockBus("/dev/ttyUSB7", 1_000_000, {1: "xl330-m288"}, open_error=kind)
    with pytest.raises(PortError) as info:
        bus.open()
    assert hint in str(info.value) and "/dev/ttyUSB7" in str(info.value) and "\n" not in str(info.value)
    assert not bus.is_open and bus.writes == []
    bus.close()


def test_closed_bus_torque_off_all_reports_instead_of_raising():
    bus = MockBus("mock", 1_000_000, {1: "xl330-m288", 2: "xl330-m288"})
    assert [e.servo_id for e in bus.torque_off_all()] == [1, 2]
