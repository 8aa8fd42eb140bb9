"""The drive loop's one read per cycle (``Driver._read``) and what it logs of it, pinned down where
mutation testing (tools/mutate.py) found them loose after the loop moved to arrays: a hand on two
buses put together in the joint map's order; a bus's times and tries handed on; a load asked for
but not read logged empty, never as a value; the stop row through the real log writer."""

from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from test_drive import Hooked  # wraps a source, calls hook(k) before cycle k
from test_drive_mutants import DT, _Rows, _targets

from bridge.buses.mock import ManualClock
from bridge.drive import DriveConfig, DriveFaultError, Driver, bus_for
from bridge.drivelog import DriveLogWriter
from bridge.handfile import load_hand
from bridge.sources import ReplaySource
from sim.infra.csvlog import CsvLogWriter, read_csv_log
from sim.names import JOINTS

HANDS = Path(__file__).resolve().parents[2] / "config" / "hands"


def _two_bus_hand(tmp_path):
    """mock25 with servos 13-25 on a second bus, ``aux``."""
    lines, sid = [], None
    for line in (HANDS / "mock25.yaml").read_text().splitlines():
        if m := re.match(r"\s*- id: (\d+)", line):
            sid = int(m.group(1))
        if line.strip() == "bus: main" and sid is not None and sid >= 13:
            line = line.replace("main", "aux")
        lines.append(line)
        if line.startswith("  main: {protocol: mock"):
            lines.append("  aux: {protocol: mock, port: mock-aux, baud: 1000000}")
    path = tmp_path / "two_buses.yaml"
    path.write_text("\n".join(lines) + "\n")
    return load_hand(path).with_mock_buses()


def _driver(hand, config=None, log=None, source=None):
    clock = ManualClock(1.5)
    buses = {n: bus_for(hand, n, clock=clock) for n in hand.buses}
    source = source or ReplaySource(_targets(), DT)
    driver = Driver(hand, buses, source, config=config, log=log, clock=clock, sleep=clock.advance)
    return driver, buses


def test_a_hand_on_two_buses_is_read_as_each_bus_reads_in_the_joint_maps_order(tmp_path):
    hand = _two_bus_hand(tmp_path)
    assert set(hand.buses) == {"main", "aux"}
    driver, buses = _driver(hand)
    assert not driver._one_read
    for bus in buses.values():
        bus.open()
    buses["aux"].fail_reads(20, None)
    buses["main"].set_fault(3, "overload")
    buses["main"].fail_reads(4, 1)  # answers its second try
    read = driver._read()
    ids = driver.jointmap.ids
    servo = {sid: bus.mock_servos[sid] for bus in buses.values() for sid in bus.servos}
    assert read.ids == ids and len(ids) == 25
    assert read.positions.tolist() == [0 if sid == 20 else servo[sid].ticks for sid in ids]
    assert read.loads.tolist() == [0 if sid == 20 else servo[sid].load for sid in ids]
    assert read.ok.tolist() == read.load_ok.tolist() == [sid != 20 for sid in ids]
    assert [t if t == t else None for t in read.times.tolist()] == [None if sid == 20 else 1.5 for sid in ids]
    assert read.attempts.tolist() == [{20: 3, 4: 2}.get(sid, 1) for sid in ids]
    assert read.faults == {3: "overload"} and read.errors == {20: "no reply (timeout)"}
    assert [
        a.dtype for a in (read.positions, read.loads, read.ok, read.load_ok, read.times, read.attempts)
    ] == [np.int64, np.int64, np.bool_, np.bool_, np.float64, np.int64]


def test_a_bus_that_also_carries_a_servo_the_hand_does_not_name_is_read_for_the_hands_only(tmp_path):
    hand = _two_bus_hand(tmp_path)
    clock = ManualClock(1.5)
    buses = {n: bus_for(hand, n, clock=clock) for n in hand.buses}
    aux = buses["aux"]
    servos = {**aux.servos, 99: aux.servos[13]}  # another device on the same line
    buses["aux"] = type(aux)(servos=servos, clock=clock, port=aux.port)
    driver = Driver(hand, buses, ReplaySource(_targets(), DT), clock=clock, sleep=clock.advance)
    for bus in buses.values():
        bus.open()
    buses["aux"].fail_reads(99, None)  # were it read, its failure would count
    read = driver._read()
    assert read.ids == driver.jointmap.ids and 99 not in read.ids and read.ok.all()
    assert buses["aux"].stats.read_failures[99] == 0


def test_a_one_bus_read_hands_on_the_buss_times_and_tries():
    driver, buses = _driver(load_hand("mock25").with_mock_buses())
    assert driver._one_read
    (bus,) = buses.values()
    bus.open()
    bus.fail_reads(5, 1)
    read = driver._read()
    i = driver.jointmap.index[5]
    assert read.times.tolist() == [1.5] * 25
    assert read.attempts[i] == 2 and read.attempts.sum() == 26


def test_a_load_asked_for_but_not_read_is_logged_empty_never_as_a_value():
    hand = load_hand("mock25").with_mock_buses()
    hand = replace(
        hand, servos=tuple(replace(s, load_threshold=300 if s.id == 5 else None) for s in hand.servos)
    )
    log = _Rows()
    driver, buses = _driver(hand, config=DriveConfig(read_loads="contact"), log=log)
    (bus,) = buses.values()
    bus.open()
    q = np.zeros(len(JOINTS))
    read = driver._read("close")
    driver._log(0.0, "close", q, read, 1.0, 0.0, "")
    assert log.records[-1].loads == {5: bus.mock_servos[5].load}
    bus.fail_reads(5, None)
    read = driver._read("close")
    driver._log(0.0, "close", q, read, 1.0, 0.0, "")
    assert log.records[-1].loads == {5: None}
    driver._log(0.0, "hold", q, driver._read("hold"), 1.0, 0.0, "")
    assert log.records[-1].loads == {}  # not asked for outside the close


@pytest.mark.parametrize("writer", ["line", "row"])
def test_a_run_stopped_by_a_fault_ends_its_log_with_the_stop_row(tmp_path, writer):
    hand = load_hand("mock25").with_mock_buses()

    def hook(k):
        if k == 5:
            buses["main"].set_fault(7, "overheating")

    def by_rows(columns, meta):  # a writer without write_line: the log hands it row() lists
        return CsvLogWriter(tmp_path / "drive.csv", columns, meta)

    make = by_rows if writer == "row" else None
    log = DriveLogWriter(tmp_path / "drive.csv", hand.ids, {"test": True}, make_writer=make)
    assert (log._write_line is None) == (writer == "row")
    driver, buses = _driver(hand, log=log, source=Hooked(ReplaySource(_targets(30), DT), hook))
    with pytest.raises(DriveFaultError, match="overheating"):
        driver.run()
    log.close()
    rows = read_csv_log(tmp_path / "drive.csv")
    last = dict(zip(rows.columns, rows.rows[-1], strict=True))
    assert last["phase"] == "stop" and last["event"].endswith(
        "reports a hardware fault: overheating; torque off"
    )
    assert all(last[f"load.{sid}"] == "" and last[f"pos.{sid}"] == "" for sid in hand.ids)
    q_cells = [v for k, v in last.items() if k.startswith("q.")]
    assert len(q_cells) == len(JOINTS) and set(q_cells) == {"nan"}  # no pose at a stop


def test_a_servo_is_not_stale_for_a_bus_not_read_yet_nor_when_it_answers(tmp_path):
    driver, buses = _driver(_two_bus_hand(tmp_path))
    for bus in buses.values():
        bus.open()
    stale = driver.config.stale_limit_s
    driver._last_fresh[:] = 1.5 - 2 * stale  # every servo's last fresh position is old
    driver._read()  # all answer: nobody is stale, the second bus's servos not before their read
    buses["main"].fail_reads(2, 1)
    buses["main"].retries = 0
    driver._last_fresh[:] = 1.5 - 2 * stale
    driver._last_fresh[driver.jointmap.index[2]] = 1.5  # the one that fails was fresh just now
    read = driver._read()  # a servo that answered is never stale, however old its last position
    assert not read.ok[driver.jointmap.index[2]] and read.ok.sum() == 24


def test_a_stale_servo_of_the_last_bus_read_stops_the_read_itself(tmp_path):
    driver, buses = _driver(_two_bus_hand(tmp_path))
    for bus in buses.values():
        bus.open()
    stale = driver.config.stale_limit_s
    driver._last_fresh[:] = 1.5  # fresh just now, but servo 20 (on aux, read last; not its first)
    driver._last_fresh[driver.jointmap.index[20]] = 1.5 - 2 * stale
    buses["aux"].fail_reads(20, None)
    with pytest.raises(DriveFaultError, match=r"servo 20\b"):
        driver._read()


def test_read_failures_count_each_servo_once_the_first_in_the_map_too():
    hand = load_hand("mock25").with_mock_buses()
    first = None

    def hook(k):
        if k == 3:
            buses["main"].fail_reads(first, 3)  # every try of one cycle's read (two retries)

    driver, buses = _driver(hand, source=Hooked(ReplaySource(_targets(10), DT), hook))
    first = driver.jointmap.ids[0]
    result = driver.run()
    assert result.read_failures == 1
