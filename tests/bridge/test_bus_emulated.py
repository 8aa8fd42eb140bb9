"""SDK buses over the emulator, beyond the contract: bytes on the wire per cycle equal the protocol's
minimum (docs/protocols.md §5), STS and SCS buses in one process, lossy links (no stale value passed on
as fresh, every fault retried and counted), and the benchmark tool."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from bridge.buses.mock import ManualClock
from bridge.buses.registry import create_bus
from bridge.emulator import EmulatedServoSpec, Emulator
from bridge.errors import PortError
from bridge.wire import sizes
from bridge.wire.sizes import drive_cycle_bytes

MODEL = {
    "dynamixel2": "xl330-m288",
    "dynamixel1": "ax-12a",
    "feetech-sts": "sts3215",
    "feetech-scs": "scs0009",
}


# How each protocol's model is read, from its model data: X series answer FAST_SYNC_READ; AX-12A
# (Protocol 1.0) and SCS0009 (no SYNC_READ in its firmware) are read one servo at a time.
SCHEME = {"dynamixel2": "fast", "dynamixel1": "single", "feetech-sts": "sync", "feetech-scs": "single"}


def cycle_bytes(protocol: str, n: int) -> int:
    """Sync write of goal positions + a read of present positions by the model's scheme: the read is
    of the present block (position through load), so it has the length every present-value read
    has and a late reply of a load read is never taken for a position."""
    width = 4 if protocol == "dynamixel2" else 2
    return sizes.sync_write_bytes(protocol, n, width) + sizes.read_cycle_bytes(
        protocol, n, sizes.PRESENT_BLOCK_LENGTH[protocol], SCHEME[protocol]
    )


def emulator(protocol: str, n: int, **kw) -> Emulator:
    specs = [EmulatedServoSpec(i, MODEL[protocol], initial_position=300 + 10 * i) for i in range(1, n + 1)]
    kw.setdefault("clock", ManualClock(1000.0))
    return Emulator(specs, protocol, **kw)


@pytest.mark.parametrize("protocol", list(MODEL))
@pytest.mark.parametrize("n", [1, 5, 25])
def test_bytes_per_cycle_equal_the_protocol_minimum(protocol, n):
    with emulator(protocol, n) as emu:
        with create_bus(
            protocol, emu.port, 1_000_000, dict.fromkeys(range(1, n + 1), MODEL[protocol])
        ) as bus:
            bus.read_positions()
            start = bus.stats.bytes_written + bus.stats.bytes_read
            cycles = 3
            for k in range(cycles):
                bus.write_goals(dict.fromkeys(range(1, n + 1), 400 + k))
                assert all(r.ok for r in bus.read_positions().values())
            total = bus.stats.bytes_written + bus.stats.bytes_read
            assert bus.read_scheme() == SCHEME[protocol]
            assert total - start == cycles * cycle_bytes(protocol, n)
            # The other end of the wire agrees (it counts its output just after writing it).
            emu.wait_until(lambda: emu.counters["bytes_in"] + emu.counters["bytes_out"] >= total)
            assert emu.counters["bytes_in"] + emu.counters["bytes_out"] == total
            if protocol == "dynamixel2":  # 14 + 5 N goals, 14 + N request, 8 + 14 N merged status
                assert cycle_bytes(protocol, n) == 36 + 20 * n
            elif protocol == "feetech-sts":
                assert cycle_bytes(protocol, n) == 16 + 16 * n


@pytest.mark.parametrize("protocol", list(MODEL))
@pytest.mark.parametrize("n", [1, 5, 25])
def test_a_drive_cycle_costs_one_read_of_the_present_block(protocol, n):
    """Sync write + one read of each servo's present block (position through load): the protocol's
    minimum for that transaction, and both values come back from the one reply."""
    with emulator(protocol, n) as emu:
        for sid in range(1, n + 1):
            emu.set_load(sid, -(20 + sid))
        with create_bus(
            protocol, emu.port, 1_000_000, dict.fromkeys(range(1, n + 1), MODEL[protocol])
        ) as bus:
            bus.read_present()
            start = bus.stats.bytes_written + bus.stats.bytes_read
            cycles = 3
            for k in range(cycles):
                bus.write_goals(dict.fromkeys(range(1, n + 1), 400 + k))
                positions, loads = bus.read_present()
                assert {s: r.value for s, r in positions.items()} == {s: 300 + 10 * s for s in positions}
                assert {s: r.value for s, r in loads.items()} == {s: -(20 + s) for s in loads}
            total = bus.stats.bytes_written + bus.stats.bytes_read
            assert total - start == cycles * drive_cycle_bytes(protocol, n, SCHEME[protocol])


def test_sts_and_scs_buses_in_one_process_read_and_write_correctly():
    import scservo_sdk.scservo_def as scs_def

    clock = ManualClock(1000.0)
    with (
        emulator("feetech-sts", 3, clock=clock) as sts_emu,
        emulator("feetech-scs", 3, clock=clock) as scs_emu,
    ):
        sts = create_bus("feetech-sts", sts_emu.port, 1_000_000, dict.fromkeys((1, 2, 3), "sts3215")).open()
        scs = create_bus("feetech-scs", scs_emu.port, 1_000_000, dict.fromkeys((1, 2, 3), "scs0009")).open()
        try:
            for k, end in enumerate((0, 1, 0, 1)):
                scs_def.SCS_SETEND(end)  # whatever another library left in the SDK's global
                assert sts.ping(1) == 777 and scs.ping(1) == 1284
                sts.set_torque([1, 2, 3], True)
                scs.set_torque([1, 2, 3], True)
                sts_goals = {1: 0x0102 + k, 2: 3000 + k, 3: 17}
                scs_goals = {1: 0x0102 + k, 2: 1000 - k, 3: 5}
                sts.write_goals(sts_goals)
                scs.write_goals(scs_goals)
                for emu, bus in ((sts_emu, sts), (scs_emu, scs)):  # the sync writes have arrived
                    assert emu.wait_until(
                        lambda e=emu, b=bus: e.counters["bytes_in"] >= b.stats.bytes_written
                    )
                clock.advance(10.0)
                assert {s: r.value for s, r in sts.read_positions().items()} == sts_goals
                assert {s: r.value for s, r in scs.read_positions().items()} == scs_goals
                assert [g.value for g in scs_emu.servo(1).goal_writes][-1] == 0x0102 + k
        finally:
            scs_def.SCS_SETEND(0)
            sts.close()
            scs.close()


@pytest.mark.parametrize("protocol", list(MODEL))
def test_a_lossy_link_never_passes_a_stale_value_as_fresh(protocol):
    """3 % dropped and 3 % corrupted replies: every fresh reading is exactly the servo's value, every
    failed one carries no value, and every fault is retried within the budget and counted."""
    n, cycles = 5, 150
    with emulator(protocol, n, faults="drop=0.03,corrupt=0.03,seed=7") as emu:
        for sid in range(1, n + 1):
            emu.set_load(sid, 40 + sid)
        bus = create_bus(
            protocol,
            emu.port,
            1_000_000,
            dict.fromkeys(range(1, n + 1), MODEL[protocol]),
            retries=2,
            timeout_s=0.01,
        )
        with bus:
            fresh = failed = 0
            for _ in range(cycles):
                for readings, expected in (
                    (bus.read_positions(), {s: 300 + 10 * s for s in range(1, n + 1)}),
                    (bus.read_loads(), {s: 40 + s for s in range(1, n + 1)}),
                ):
                    for sid, r in readings.items():
                        if r.ok:
                            fresh += 1
                            assert r.value == expected[sid] and 1 <= r.attempts <= 3
                        else:
                            failed += 1
                            assert r.value is None and r.time is None and r.error and r.attempts == 3
            faults = emu.counters["dropped"] + emu.counters["corrupted"]
            assert faults > 0 and bus.stats.retries > 0
            # every reply that went wrong cost its servo one attempt (a busy machine may add timeouts)
            assert sum(bus.stats.attempt_failures.values()) >= faults
            assert sum(bus.stats.read_failures.values()) == failed
            assert fresh + failed == 2 * cycles * n


def test_late_replies_are_not_taken_for_another_register():
    """Protocol 2.0: a position reply arriving while currents are being read is skipped (it is 4 bytes
    long, a current 2), so no load reading ever shows a position."""
    n = 3
    with emulator("dynamixel2", n, faults="late=0.1,late_ms=15,seed=3") as emu:
        for sid in range(1, n + 1):
            emu.set_load(sid, 7)
        bus = create_bus(
            "dynamixel2",
            emu.port,
            1_000_000,
            dict.fromkeys(range(1, n + 1), "xl330-m288"),
            retries=1,
            timeout_s=0.005,
        )
        with bus:
            for _ in range(60):
                for sid, r in bus.read_positions().items():
                    assert not r.ok or r.value == 300 + 10 * sid
                for r in bus.read_loads().values():
                    assert not r.ok or r.value == 7
            assert emu.counters["late"] > 0


@pytest.mark.parametrize("protocol", list(MODEL))
def test_a_vanished_port_is_one_port_error_and_torque_off_all_reports_it(protocol):
    with emulator(protocol, 2) as emu:
        bus = create_bus(
            protocol, emu.port, 1_000_000, dict.fromkeys((1, 2), MODEL[protocol]), timeout_s=0.02
        )
        with bus:
            assert all(r.ok for r in bus.read_positions().values())
            emu.vanish()
            for action in (bus.read_positions, lambda: bus.write_goals({1: 400, 2: 400})):
                with pytest.raises(PortError) as info:
                    action()
                assert "unplugged" in str(info.value) and "\n" not in str(info.value)
            failures = bus.torque_off_all()  # never raises on the way out
            assert [e.servo_id for e in failures] == [1, 2]
            assert all(isinstance(e, PortError) for e in failures)
        assert not bus.is_open


def test_bench_tool_reports_bytes_equal_to_the_minimum():
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools"))
    try:
        import bench_bridge
    finally:
        sys.path.pop(0)
    out = []
    # the emulator in its own process, as a user runs the tool: no thread of an earlier test competes
    code = bench_bridge.main(["--servos", "4", "--cycles", "10", "--json"], out=out.append)
    result = json.loads(out[0])
    assert code == 0 and result["servos"] == 4
    assert [r["protocol"] for r in result["results"]] == list(bench_bridge.PROTOCOLS)
    for r in result["results"]:
        assert r["read"] == SCHEME[r["protocol"]]
        expected = drive_cycle_bytes(r["protocol"], 4, SCHEME[r["protocol"]])
        assert r["bytes_per_cycle"] == r["min_bytes_per_cycle"] == expected
        assert r["bytes_ok"] and r["failed_reads"] == 0 and r["median_ms"] > 0


def test_bench_tool_compares_fast_sync_and_single_reads_byte_for_byte():
    """``--read all`` on 25 XL330: the fast sync read's bytes are the formula with the present block's
    length L = 10 (request 14 + N, merged status 8 + N (L + 4)), beside the plain sync read and the
    per-servo reads, each exactly its own formula."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools"))
    try:
        import bench_bridge
    finally:
        sys.path.pop(0)
    out = []
    argv = ["--protocol", "dynamixel2", "--servos", "25", "--cycles", "5", "--read", "all", "--json"]
    assert bench_bridge.main(argv, out=out.append) == 0
    rows = {r["read"]: r for r in json.loads(out[0])["results"]}
    n, block, goals = 25, 10, 14 + 5 * 25
    assert rows["fast"]["bytes_per_cycle"] == goals + (14 + n) + 8 + n * (block + 4) == 536
    assert rows["sync"]["bytes_per_cycle"] == goals + (14 + n) + n * (11 + block) == 703
    assert rows["single"]["bytes_per_cycle"] == goals + n * (14 + 11 + block) == 1014
    assert all(r["bytes_ok"] and r["failed_reads"] == 0 for r in rows.values())
