"""``graspbridge drive``: the simulated grasp on the hand's real bus."""

from __future__ import annotations

import argparse
import time

from . import _rerun, _shared

NAME = "drive"
HELP = "Simulate a grasp and drive the hand's real servos with it (asks first unless --yes)."


def configure(p: argparse.ArgumentParser) -> None:
    _shared.add_hand(p, required=True)
    _shared.add_port(p)
    _shared.add_scenario(p)
    _shared.add_motion(p, live=True)
    _shared.add_drive_options(p)
    _shared.add_nominal(p)
    _rerun.add_rerun(p)
    p.add_argument("--yes", action="store_true", help="do not ask for confirmation before moving")


def run(args: argparse.Namespace) -> int:
    hand = _shared.load_hand_with_port(args)
    scenario = _shared.load_run_scenario(args)
    inputs = _shared.scenario_inputs(args, scenario)
    _shared.prepare_simulation(scenario, sensed=True)  # the hand's sensed contact goes back in
    source = _shared.live_source(scenario, args)
    return drive_source(args, hand, source, scenario=scenario, kind="drive", inputs=inputs)


def drive_source(
    args: argparse.Namespace, hand, source, *, scenario=None, kind: str, inputs=(), clock=None, sleep=None
) -> int:
    """Check the log path, confirm, open the hand's buses, run ``source`` on them with the log, print
    the summary. ``clock``/``sleep`` (virtual time on mock buses) default to real time."""
    from bridge.drive import DriveConfig, Driver, bus_for
    from bridge.grasp_report import grasp_summary
    from bridge.progress import Progress
    from bridge.sources import SimulationSource

    mock = all(b.protocol == "mock" for b in hand.buses.values())
    _shared.check_calibrated(hand, nominal=getattr(args, "nominal", False), mock=mock)
    meta = _shared.log_meta(hand, scenario, mode=kind, source=source.description)
    log = _shared.open_drive_log(args, kind, hand, meta, inputs)  # checked before anything moves
    rerun = _rerun.rerun_target(args, [*inputs, *_shared.run_inputs(hand.path)])
    where = ", ".join(f"{b.port} ({b.protocol}, {b.baud} baud)" for b in hand.buses.values())
    _shared.confirm(f"Move {len(hand.servos)} servos of {hand.name} on {where} with torque on?", args.yes)
    timing = {} if clock is None else {"clock": clock, "sleep": sleep}
    buses = {name: bus_for(hand, name, **({"clock": clock} if clock else {})) for name in hand.buses}
    config = DriveConfig(
        rate_hz=args.rate, on_fault=args.on_fault, read_loads=args.loads, setup=not args.no_setup
    )
    # in real time the loop must not wait for the view: frames it cannot take are dropped
    view = _rerun.open_view(rerun, name=f"{kind} {hand.name}", block=clock is not None, hand=hand,
                            force=args.force)  # fmt: skip
    log = _rerun.tee_drive_log(log, view, source)
    with log:
        driver = Driver(hand, buses, source, config=config, log=log, progress=Progress(kind), **timing)
        try:
            started = time.perf_counter()
            result = driver.run()
        finally:
            _shared.close_log(
                log,
                stopped_by=driver.result.stopped_by,
                reads=_shared.read_reports(buses),
                **_shared.grasp_meta(source),
            )
        rows = log.rows
    totals = _shared.run_totals(result, log, time.perf_counter() - started)
    summary = {
        "hand": hand.name,
        "source": source.description,
        "cycles": result.cycles,
        "ramp_cycles": result.ramp_cycles,
        "stopped_by": result.stopped_by,
        "stop_reason": source.stop_reason,
        "limit_events": result.limit_events,
        "read_failures": result.read_failures,
        "median_cycle_ms": result.median_cycle_ms,
        "closed_on_load": result.held_joints,
        "sensed_contacts": result.sensed_contacts,
        "warnings": result.warnings,
        "setup_writes": result.setup_writes,
        "log": str(log.path) if log.created else None,
        "log_rows": rows,
        **totals,
    }
    if isinstance(source, SimulationSource):
        summary.update(grasp_summary(hand, source))
    _shared.print_summary(summary, args.json)
    return 0
