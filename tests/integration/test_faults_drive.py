"""The drive loop over the real SDK buses and the emulator's pty, surviving what real buses do.

- 1 % dropped and 1 % corrupted replies over a few thousand cycles (Dynamixel 2.0 and Feetech STS):
  the drive completes, each fault is retried and counted, no stale value is logged as fresh (every
  ``ok.<id>=1`` row carries exactly the position and load the servo showed that cycle), and no goal
  outside the limits ever reaches a servo (the emulator checks every write).
- Late replies (after the reply timeout): never taken for the answer to a later request.
- Late replies after the settle: never taken for another register's value (position and load are
  read as one block).
- What one cycle costs on the wire: one sync write and one sync read (the present block: position
  through load), nothing else.

The emulator runs on a frozen clock, so its servos stay wherever the test puts them: before each
cycle the test moves every servo to a position (and load) unique to that cycle, which makes a stale
value impossible to mistake for a fresh one.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from bridge.buses.base import Bus
from bridge.buses.mock import ManualClock
from bridge.drive import DriveConfig, Driver, DriveResult, bus_for
from bridge.drivelog import DriveLogWriter, Targets
from bridge.emulator import Emulator
from bridge.handfile import Hand, load_hand, parse_hand
from bridge.sources import ReplaySource, Target, TargetSource
from bridge.wire.sizes import PRESENT_BLOCK_LENGTH, read_cycle_bytes, sync_write_bytes
from sim.infra.csvlog import read_csv_log
from sim.names import JOINT_INDEX, JOINTS

DT = 0.01

# Five XL330 on one Protocol 2.0 bus: the index finger and two middle-finger joints.
DXL5 = (Path(__file__).parent / "dxl5.yaml").read_text()


# dxl5 read with the plain SYNC_READ: its XL330 without FAST_SYNC_READ (a hand file's models:
# override), so that every servo sends its own status and faults are counted per servo.
DXL5_PLAIN = "models:\n  xl330-m288: {like: xl330-m288, fast_sync_read: false}\n" + DXL5


def hand_named(name: str) -> Hand:
    if name == "dxl5":
        return parse_hand(DXL5, "dxl5.yaml")
    if name == "dxl5-plain":
        return parse_hand(DXL5_PLAIN, "dxl5.yaml")
    return load_hand(name)


def sweep(hand: Hand, n: int) -> Targets:
    """n cycles of every mapped joint sweeping its whole range (and a little beyond, to be clamped)."""
    q = np.zeros((n, len(JOINTS)))
    phase = np.sin(np.arange(n) * 0.02)
    for j in hand.mapped_joints:
        lo, hi = hand.joint_limits[j]
        q[:, JOINT_INDEX[j]] = (lo + hi) / 2 + 0.55 * (hi - lo) * phase
    return Targets("<sweep>", np.arange(n) * DT, q, ["close"] * n, list(JOINTS))


class Scripted(TargetSource):
    """Wraps a source; before cycle k (k = 0 is the first target, read before the ramp) it calls
    ``hook(k)``, which moves the emulated servos."""

    def __init__(self, inner: TargetSource, hook):
        self.inner, self.hook, self.k = inner, hook, 0
        self.dt, self.total, self.description = inner.dt, inner.total, "scripted"

    def next(self) -> Target | None:
        self.hook(self.k)
        self.k += 1
        return self.inner.next()


def position(hand: Hand, sid: int, k: int) -> int:
    """Where servo ``sid`` is during trajectory cycle ``k``: inside its range, never twice in a row."""
    cal = hand.servo(sid).calibration
    return cal.min + (7 * k + 13 * sid) % (cal.max - cal.min)


def load(sid: int, k: int) -> int:
    return 1 + (3 * k + sid) % 200  # below every load threshold: no contact holds


@dataclass
class Run:
    """What a scripted drive left behind: the result, the emulator (stopped) and the bus."""

    result: DriveResult
    emu: Emulator
    bus: Bus


def scripted_drive(tmp_path, hand: Hand, faults: str, cycles: int, *, timeout_s: float, kill_at: int) -> Run:
    """Drive ``hand`` over an emulator with ``faults`` for ``cycles`` cycles, every servo moved to
    ``position(...)`` (and ``load(...)``) before each cycle; servo 3 misses the whole cycle ``kill_at``.
    Checks what holds whatever the faults: the drive completed, torque is off, every goal that
    arrived was inside the limits, and every row of the log is either exactly that cycle's values
    (``ok=1``) or empty (``ok=0``)."""
    emu = Emulator.from_hand(hand, faults=faults, clock=ManualClock(5.0))

    def hook(k):
        emu.kill(3, dead=(k == kill_at))
        for s in hand.servos:
            emu.set_position(s.id, position(hand, s.id, k))
            emu.set_load(s.id, load(s.id, k))

    with emu:
        hand = hand.with_port(emu.port)
        buses = {name: bus_for(hand, name, timeout_s=timeout_s) for name in hand.buses}
        log_path = tmp_path / "drive.csv"
        with DriveLogWriter(log_path, hand.ids, {"test": faults}) as log:
            driver = Driver(
                hand,
                buses,
                Scripted(ReplaySource(sweep(hand, cycles), DT), hook),
                config=DriveConfig(realtime=False, stale_limit_s=1.0),
                log=log,
            )
            result = driver.run()

        # the drive completed and left torque off
        assert result.stopped_by == "end" and result.cycles == cycles
        assert not any(s.torque for s in emu.servos)
        # no goal outside the limits ever reached a servo, and every cycle's goals arrived
        assert emu.violations == []
        for s in emu.servos:
            lo, hi = s.limits
            assert all(lo <= g.value <= hi and g.accepted for g in s.goal_writes)
        assert len(emu.servo(1).goal_writes) == result.ramp_cycles + cycles + 1

    # the log: every fresh value is the one the servo showed that cycle; failed reads are empty
    rows = read_csv_log(log_path)
    assert rows.warnings == [] and len(rows.rows) == result.ramp_cycles + cycles
    phases = rows.column("phase")
    trajectory = [i for i, p in enumerate(phases) if p != "ramp"]
    assert len(trajectory) == cycles
    failed_reads = 0
    for s in hand.servos:
        ok, pos, ld = (rows.column(f"{c}.{s.id}") for c in ("ok", "pos", "load"))
        for row, phase in enumerate(phases):
            k = 0 if phase == "ramp" else row - trajectory[0]  # ramp rows come first, at cycle 0's pose
            if ok[row] == "1":
                assert int(pos[row]) == position(hand, s.id, k), (s.id, row)
                assert ld[row] == "" or int(ld[row]) == load(s.id, k), (s.id, row)
            else:
                assert ok[row] == "0" and pos[row] == "" and ld[row] == ""
                failed_reads += phase != "ramp"
        if s.id == 3:
            assert ok[trajectory[0] + kill_at] == "0"
    assert failed_reads == result.read_failures >= 1
    (bus,) = buses.values()
    return Run(result, emu, bus)


@pytest.mark.slow  # 20-25 s each: each fault costs a reply timeout, then a quiet line for two
@pytest.mark.parametrize("hand_name", ["dxl5-plain", "tendon5", "dxl5"])
def test_lossy_link_drive_completes_without_stale_values_or_bad_goals(tmp_path, hand_name):
    """1 % dropped and 1 % corrupted replies over 2000 cycles. With a fast sync read (dxl5) one
    merged reply carries every servo, so a fault costs them all at once and is counted against the
    servo that heads the reply: only what ``scripted_drive`` checks holds there (no stale value
    logged, no bad goal, the drive completes), not the per-servo fault count."""
    faults = "drop=0.01,corrupt=0.01,seed=11"
    run = scripted_drive(tmp_path, hand_named(hand_name), faults, 2000, timeout_s=0.008, kill_at=700)
    if hand_name == "dxl5":
        assert run.bus.read_scheme() == "fast"
        return
    emu, stats = run.emu, run.bus.stats
    # each fault was retried and counted, per servo
    dropped, corrupted = emu.counters["dropped"], emu.counters["corrupted"]
    assert dropped > 0.5 * 0.01 * emu.counters["replies"] and corrupted > 0
    for s in emu.servos:
        faults = s.counters["dropped"] + s.counters["corrupted"]
        assert stats.attempt_failures[s.id] >= faults > 0
    assert stats.retries >= dropped + corrupted


@pytest.mark.parametrize("hand_name", ["dxl5", "tendon5"])
def test_late_replies_are_never_logged_as_fresh(tmp_path, hand_name):
    """Replies that come after the reply timeout (12 ms against 10 ms). Before the bus waited for
    the line to go quiet between tries, Feetech logged a late position as the next load."""
    faults = "late=0.02,late_ms=12,seed=5"
    run = scripted_drive(tmp_path, hand_named(hand_name), faults, 300, timeout_s=0.01, kill_at=100)
    assert run.emu.counters["late"] > 10 and run.bus.stats.retries >= run.emu.counters["late"]


@pytest.mark.parametrize("hand_name", ["dxl5", "tendon5"])
def test_one_cycle_costs_one_sync_write_and_one_sync_read(hand_name):
    """Reading load as well as position each cycle: one sync read of the present block (position
    through load in one byte range; a fast sync read on XL330), no second read and no per-servo
    traffic."""
    hand = hand_named(hand_name)
    protocol = next(iter(hand.buses.values())).protocol
    n = len(hand.servos)
    marks: dict[int, tuple[int, int, int]] = {}
    holder: dict[str, object] = {}

    def hook(k):
        if 10 <= k <= 60:
            stats = holder["bus"].stats
            marks[k] = (stats.bytes_written + stats.bytes_read, stats.packets_sent, stats.retries)

    with Emulator.from_hand(hand, clock=ManualClock(5.0)) as emu:
        hand = hand.with_port(emu.port)
        buses = {name: bus_for(hand, name) for name in hand.buses}
        holder["bus"] = next(iter(buses.values()))
        driver = Driver(
            hand,
            buses,
            Scripted(ReplaySource(sweep(hand, 80), DT), hook),
            config=DriveConfig(realtime=False),
        )
        assert driver.run().stopped_by == "end"
    pos_len = 4 if protocol == "dynamixel2" else 2
    block_len = 10 if protocol == "dynamixel2" else 6  # 126..135 / 56..61
    assert PRESENT_BLOCK_LENGTH[protocol] == block_len
    # XL330 answer FAST_SYNC_READ (one merged status), STS3215 the plain SYNC_READ (model data)
    scheme = "fast" if protocol == "dynamixel2" else "sync"
    assert holder["bus"].read_scheme() == scheme
    per_cycle = sync_write_bytes(protocol, n, pos_len) + read_cycle_bytes(protocol, n, block_len, scheme)
    # Every cycle without a retry is exactly one sync write and one sync read, and every
    # health.every-th (50 by default) one more sync read: the health block (voltage through
    # temperature, 3 bytes on the X series, 2 on Feetech). (On a loaded machine an in-process
    # emulator can rarely miss a reply timeout; that cycle then carries its retry, which is correct
    # behaviour, and is left out of the count. Nearly all cycles must be clean.)
    health_len = 3 if protocol == "dynamixel2" else 2
    with_health = per_cycle + read_cycle_bytes(protocol, n, health_len, scheme)
    assert hand.health.every == 50
    clean = healthy = 0
    for k in range(10, 60):
        (b0, p0, r0), (b1, p1, r1) = marks[k], marks[k + 1]
        if r1 == r0:
            cost = (b1 - b0, p1 - p0)
            assert cost in ((per_cycle, 2), (with_health, 3)), f"cycle {k}"
            healthy += cost == (with_health, 3)
            clean += 1
    assert clean >= 45 and healthy <= 1 and (healthy == 1 or clean < 50)


def _cycles_showing(hand: Hand, sid: int, ticks: int, upto: int) -> set[int]:
    """The cycles j <= upto during which servo ``sid`` showed position ``ticks`` (0: the ramp's pose)."""
    return {j for j in range(upto + 1) if position(hand, sid, j) == ticks}


@pytest.mark.parametrize("hand_name", ["tendon5"])
def test_a_reply_later_than_the_settle_is_never_taken_for_another_register(tmp_path, hand_name):
    """Feetech status packets name neither the instruction nor the address they answer, and present
    position and present load are both 2 bytes there. Replies to three packets in a row come 30 ms
    late -- past the reply timeout (4 ms) and the settle after it (two more timeouts of silence) --
    so each lands in a later read. Reading position and load as two 2-byte reads, a late load was
    logged as a fresh position (or a position as a load). Read as one block, a reply of another
    length is skipped: every logged position is one the servo showed, and the load beside it is the
    one it showed at that same moment. (A block that comes this late may still be an earlier
    cycle's: the window the README's safety section documents.)"""
    hand = hand_named(hand_name)
    faults = "late@70,late@71,late@72,late@160,late@161,late@162,late_ms=30"
    emu = Emulator.from_hand(hand, faults=faults, clock=ManualClock(5.0))
    cycles = 150

    def hook(k):
        for s in hand.servos:
            emu.set_position(s.id, position(hand, s.id, k))
            emu.set_load(s.id, load(s.id, k))

    with emu:
        hand = hand.with_port(emu.port)
        buses = {name: bus_for(hand, name, timeout_s=0.004) for name in hand.buses}
        log_path = tmp_path / "drive.csv"
        with DriveLogWriter(log_path, hand.ids, {"test": faults}) as log:
            driver = Driver(
                hand,
                buses,
                Scripted(ReplaySource(sweep(hand, cycles), DT), hook),
                config=DriveConfig(realtime=False, stale_limit_s=5.0),
                log=log,
            )
            result = driver.run()
        assert result.stopped_by == "end" and result.cycles == cycles
        assert emu.counters["late"] >= 3 and emu.violations == []

    rows = read_csv_log(log_path)
    phases = rows.column("phase")
    trajectory = [i for i, p in enumerate(phases) if p != "ramp"]
    for s in hand.servos:
        ok, pos, ld = (rows.column(f"{c}.{s.id}") for c in ("ok", "pos", "load"))
        for row, phase in enumerate(phases):
            if ok[row] != "1":
                continue
            k = 0 if phase == "ramp" else row - trajectory[0]
            shown = _cycles_showing(hand, s.id, int(pos[row]), k)
            assert shown, f"servo {s.id}, row {row}: position {pos[row]} was never shown (a load?)"
            if ld[row] != "":
                assert any(int(ld[row]) == load(s.id, j) for j in shown), (
                    f"servo {s.id}, row {row}: load {ld[row]} is not the load shown with position {pos[row]}"
                )
