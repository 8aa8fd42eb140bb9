#!/usr/bin/env python3
"""Benchmark one drive cycle (sync write of N goals + one read of N present blocks) per protocol.

    tools/bench_bridge.py [--protocol P] [--servos N] [--cycles K] [--port PORT] [--json]
                          [--wire-timing [--return-delay-us US]] [--read SCHEME]

For each protocol (default: all four) it prints the median time per cycle and the bytes on the wire
per cycle next to the protocol's minimum for that transaction (docs/protocols.md §5; sync write + sync
read of each servo's present block -- position through load, as the drive reads them -- or + one
READ per servo on Dynamixel 1.0). Without --port it starts the emulator on a pty, in
a child process so it does not share the GIL with the bus being measured (--in-process: in a
thread). With --port it runs against any port that answers as servos 1..N (a real bus or an
emulator started elsewhere); --port needs exactly one --protocol. --json prints one JSON object.

With --wire-timing the emulator delays every byte by its time on the wire at the baud and every reply
by the servos' return delay (--return-delay-us, default 0 as LeRobot configures it); the table then
shows the achieved cycle rate next to the wire-limited maximum (docs/protocols.md §5) and their ratio.

--read picks how the present blocks are read: "model" (default: as the model data says -- a
FAST_SYNC_READ on X series, a SYNC_READ on STS, one READ per servo on AX-12A and SCS0009), "fast",
"sync", "single", or "all" (each scheme the protocol has, one row each). The minimum bytes of a row
are the formula of its scheme with the model's present-block length L (bridge.wire.sizes): fast
14 + N + 8 + N (L + 4), sync 14 + N + N (11 + L), single N (14 + 11 + L) on Protocol 2.0, plus the
sync write of the goals.

Each row also times the health read a drive makes every --health-every cycles (default 50, the hand
file's ``health.every``): one read of each servo's health block (input voltage through temperature,
2 or 3 bytes), by the same scheme; "health ms" is one such read, "+ms/cycle" its share of every
cycle, and its bytes are checked against the same formula with the health block's length.

Targets: bytes equal to the minimum; under 1 ms per cycle over a pty (no wire timing); with wire
timing at 1 Mbaud and 25 servos on dynamixel2 and feetech-sts, at least 90 % of the wire maximum;
25 XL330 at 1 Mbaud with the factory return delay (--return-delay-us 500) at most 8 ms a cycle by
fast sync read.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import statistics
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from bridge.buses.health import health_block
from bridge.buses.present import present_block
from bridge.buses.registry import create_bus
from bridge.errors import BridgeError
from bridge.servo_models import ServoModel, get_model
from bridge.wire.sizes import READ_SCHEMES, drive_cycle_bytes, drive_cycle_time_s, read_cycle_bytes

PROTOCOLS = ("dynamixel2", "dynamixel1", "feetech-sts", "feetech-scs")
DEFAULT_MODEL = {
    "dynamixel2": "xl330-m288",
    "dynamixel1": "ax-12a",
    "feetech-sts": "sts3215",
    "feetech-scs": "scs0009",
}

_CHILD = """
import sys
from bridge.emulator import Emulator, EmulatedServoSpec
specs = [EmulatedServoSpec(i, {model!r}, registers={registers!r}) for i in range(1, {n} + 1)]
with Emulator(specs, {protocol!r}, wire_timing={wire_timing!r}) as emu:
    print(emu.port, flush=True)
    sys.stdin.read()
"""


@contextlib.contextmanager
def emulated_port(
    protocol: str,
    n: int,
    model: str,
    *,
    in_process: bool = False,
    wire_timing: bool = False,
    return_delay_us: int = 0,
) -> Iterator[str]:
    """An emulator answering as servos 1..n of ``model``; yields its pty path.

    ``wire_timing`` is passed to the emulator (bytes and return delays take their wire time);
    ``return_delay_us`` sets each servo's Return Delay Time register (unit 2 µs).
    """
    registers = {"return_delay_time": int(return_delay_us) // 2}
    if in_process:
        from bridge.emulator import EmulatedServoSpec, Emulator

        specs = [EmulatedServoSpec(i, model, registers=registers) for i in range(1, n + 1)]
        with Emulator(specs, protocol, wire_timing=wire_timing) as emu:
            yield emu.port
        return
    code = _CHILD.format(model=model, n=n, protocol=protocol, wire_timing=wire_timing, registers=registers)
    root = str(Path(__file__).resolve().parent.parent)
    child = subprocess.Popen(
        [sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, cwd=root
    )
    try:
        port = child.stdout.readline().strip()
        if not port:
            raise BridgeError(f"the emulator for {protocol} did not start (exit code {child.wait()})")
        yield port
    finally:
        child.stdin.close()
        try:
            child.wait(timeout=5)
        except subprocess.TimeoutExpired:
            child.kill()
            child.wait()


def schemes_of(model: ServoModel) -> tuple[str, ...]:
    """The read schemes a model's firmware answers (``--read all``)."""
    has = {"fast": model.fast_sync_read, "sync": model.sync_read, "single": True}
    return tuple(s for s in READ_SCHEMES if has[s])


def _bus_settings(model: ServoModel, read: str) -> tuple[ServoModel, str]:
    """(the model to put on the bus, its ``sync_read`` setting) for a ``--read`` choice."""
    if read == "model":
        return model, "on"
    if read == "single":
        return model, "off"
    if read == "sync":  # the same firmware without 0x8A: plain SYNC_READ
        return dataclasses.replace(model, fast_sync_read=False), "on"
    if read == "fast" and model.fast_sync_read:
        return model, "on"
    raise BridgeError(f"{model.name} does not answer a {read} read (its model data)")


def bench(
    protocol: str,
    port: str,
    n: int,
    cycles: int,
    *,
    baud: int = 1_000_000,
    model: str | None = None,
    return_delay_us: int = 0,
    read: str = "model",
    health_every: int = 50,
) -> dict:
    """Run ``cycles`` cycles on servos 1..n and measure them.

    Returns {"protocol", "servos", "cycles", "read", "median_ms", "p90_ms", "bytes_per_cycle",
    "min_bytes_per_cycle", "bytes_ok", "failed_reads", "port", ...}.
    """
    model = model or DEFAULT_MODEL[protocol]
    record, sync_read = _bus_settings(get_model(model), read)
    lo, hi = record.tick_range
    goals_a = {i: lo + (hi - lo) // 3 for i in range(1, n + 1)}
    goals_b = {i: lo + 2 * (hi - lo) // 3 for i in range(1, n + 1)}
    times = []
    failed = 0
    servos = dict.fromkeys(range(1, n + 1), record)
    with create_bus(protocol, port, baud, servos, sync_read=sync_read) as bus:
        for warm in range(3):  # first packets: port setup, caches
            bus.write_goals(goals_a if warm % 2 else goals_b)
            bus.read_present()
        bus.reset_stats()
        for k in range(cycles):
            t0 = time.perf_counter()
            bus.write_goals(goals_a if k % 2 else goals_b)
            readings, _ = bus.read_present()
            times.append(time.perf_counter() - t0)
            failed += sum(not r.ok for r in readings.values())
        moved = bus.stats.bytes_written + bus.stats.bytes_read
        retries = bus.stats.retries
        scheme = bus.read_scheme()
        # the health read a drive makes every health_every cycles, timed on its own
        bus.reset_stats()
        health_times = []
        health_reads = max(cycles // health_every, 5)
        for _ in range(health_reads):
            t0 = time.perf_counter()
            temperatures, _ = bus.read_health()
            health_times.append(time.perf_counter() - t0)
            failed += sum(not r.ok for r in temperatures.values())
        health_bytes = (bus.stats.bytes_written + bus.stats.bytes_read) / health_reads
        retries += bus.stats.retries
    block = present_block(record).length
    minimum = drive_cycle_bytes(protocol, n, scheme, block)
    health_len = health_block(record).length  # type: ignore[union-attr]
    health_min = read_cycle_bytes(protocol, n, health_len, scheme)
    health_ms = 1000 * statistics.median(health_times)
    per_cycle = moved / cycles
    median_s = statistics.median(times)
    wire_max = 1.0 / drive_cycle_time_s(protocol, n, baud, return_delay_us * 1e-6, scheme, block)
    return {
        "protocol": protocol,
        "port": port,
        "servos": n,
        "model": model,
        "read": scheme,
        "block_length": block,
        "cycles": cycles,
        "median_ms": 1000 * median_s,
        "achieved_hz": 1.0 / median_s,
        "wire_max_hz": wire_max,
        "fraction_of_wire_max": (1.0 / median_s) / wire_max,
        "return_delay_us": return_delay_us,
        "p90_ms": 1000 * sorted(times)[int(0.9 * (len(times) - 1))],
        "bytes_per_cycle": per_cycle,
        "min_bytes_per_cycle": minimum,
        "bytes_ok": per_cycle == minimum and health_bytes == health_min,
        "health_every": health_every,
        "health_ms": health_ms,
        "health_ms_per_cycle": health_ms / health_every,
        "health_bytes": health_bytes,
        "health_min_bytes": health_min,
        "failed_reads": failed,
        "retries": retries,
    }


def _table(results: list[dict], wire_timing: bool = False) -> str:
    head = (
        f"{'protocol':<12} {'read':<6} {'N':>3} {'cycles':>6} {'median ms':>9} {'p90 ms':>7} "
        f"{'bytes/cycle':>11} {'minimum':>7} {'health ms':>9} {'+ms/cycle':>9} {'health B':>8} {'min':>5}"
    )
    if wire_timing:
        head += f" {'Hz':>7} {'wire max':>8} {'of max':>6}"
    lines = [head, "-" * len(head)]
    for r in results:
        mark = "" if r["bytes_ok"] else "  <- not the minimum"
        if r["failed_reads"]:
            mark += f"  ({r['failed_reads']} failed reads)"
        lines.append(
            f"{r['protocol']:<12} {r['read']:<6} {r['servos']:>3} {r['cycles']:>6} {r['median_ms']:>9.3f} "
            f"{r['p90_ms']:>7.3f} {r['bytes_per_cycle']:>11.1f} {r['min_bytes_per_cycle']:>7}"
            f" {r['health_ms']:>9.3f} {r['health_ms_per_cycle']:>9.4f} {r['health_bytes']:>8.1f}"
            f" {r['health_min_bytes']:>5}"
            + (
                f" {r['achieved_hz']:>7.1f} {r['wire_max_hz']:>8.1f} {100 * r['fraction_of_wire_max']:>5.1f}%"
                if wire_timing
                else ""
            )
            + mark
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None, out: Callable[[str], object] = print) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[1], formatter_class=argparse.RawTextHelpFormatter
    )
    parser.add_argument(
        "--protocol", action="append", choices=PROTOCOLS, help="repeatable; default: all four"
    )
    parser.add_argument("--servos", type=int, default=25, help="N: servos 1..N (default 25)")
    parser.add_argument("--cycles", type=int, default=500, help="cycles to time (default 500)")
    parser.add_argument("--port", help="a port that answers as servos 1..N (default: start the emulator)")
    parser.add_argument("--baud", type=int, default=1_000_000)
    parser.add_argument("--model", help="servo model (default: the protocol's usual one)")
    parser.add_argument("--in-process", action="store_true", help="run the emulator in a thread")
    parser.add_argument(
        "--wire-timing",
        action="store_true",
        help="the emulator takes each byte's wire time and each reply's return delay",
    )
    parser.add_argument(
        "--return-delay-us", type=int, default=0, help="servo return delay with --wire-timing (µs, default 0)"
    )
    parser.add_argument(
        "--read",
        choices=("model", *READ_SCHEMES, "all"),
        default="model",
        help="how present blocks are read (default: as the model data says; all: every scheme)",
    )
    parser.add_argument(
        "--health-every", type=int, default=50, help="cycles between two health reads (default 50)"
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    protocols = args.protocol or list(PROTOCOLS)
    if args.port and len(protocols) != 1:
        parser.error("--port speaks one protocol: give exactly one --protocol")
    if args.servos < 1 or args.cycles < 1 or args.health_every < 1:
        parser.error("--servos, --cycles and --health-every must be at least 1")
    results = []
    try:
        for protocol in protocols:
            model = args.model or DEFAULT_MODEL[protocol]
            reads = schemes_of(get_model(model)) if args.read == "all" else (args.read,)
            for read in reads:
                kw = {
                    "baud": args.baud,
                    "model": model,
                    "return_delay_us": args.return_delay_us,
                    "read": read,
                    "health_every": args.health_every,
                }
                if args.port:
                    results.append(bench(protocol, args.port, args.servos, args.cycles, **kw))
                    continue
                with emulated_port(
                    protocol,
                    args.servos,
                    model,
                    in_process=args.in_process,
                    wire_timing=args.wire_timing,
                    return_delay_us=args.return_delay_us,
                ) as port:
                    results.append(bench(protocol, port, args.servos, args.cycles, **kw))
    except BridgeError as err:
        print(f"bench_bridge: {err}", file=sys.stderr)
        return 2
    if args.json:
        out(
            json.dumps(
                {
                    "servos": args.servos,
                    "cycles": args.cycles,
                    "wire_timing": args.wire_timing,
                    "results": results,
                }
            )
        )
    else:
        out(_table(results, args.wire_timing))
    return 0 if all(r["bytes_ok"] and not r["failed_reads"] for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
