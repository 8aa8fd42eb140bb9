"""``graspbridge dry-run``: the main job — a simulated grasp driving a hand file's servos on mock buses."""

from __future__ import annotations

import argparse
import time

from . import _rerun, _shared

NAME = "dry-run"
HELP = "Simulate a grasp and drive the hand file's servos on simulated (mock) buses; log and summarise."


def configure(p: argparse.ArgumentParser) -> None:
    _shared.add_hand(p, required=False, default="mock25")
    _shared.add_scenario(p)
    _shared.add_motion(p, live=True)
    _shared.add_drive_options(p)
    _rerun.add_rerun(p)
    p.add_argument(
        "--realtime",
        action="store_true",
        help="pace the loop in real time (default: virtual time, as fast as it runs; always with --motion -)",
    )
    p.add_argument(
        "--contact-margin",
        metavar="M",
        type=_shared.number_in(0, _shared.MAX_CONTACT_MARGIN_M, unit="m", what="a margin"),
        default=0.0,
        help="grow the object the mock servos feel by M metres, "
        f"0 <= M <= {_shared.MAX_CONTACT_MARGIN_M:g} (exercises contact by load)",
    )


def run(args: argparse.Namespace) -> int:
    from bridge.buses.mock import ManualClock
    from bridge.drive import DriveConfig, Driver, bus_for
    from bridge.grasp_report import grasp_summary
    from bridge.handfile import load_hand
    from bridge.jointmap import JointMap
    from bridge.obstacle import SimObstacle
    from bridge.progress import Progress
    from sim.model import LIVE

    hand = load_hand(args.hand).with_mock_buses()
    _shared.check_calibrated(hand, nominal=True, mock=True)
    scenario = _shared.load_run_scenario(args)
    meta = _shared.log_meta(hand, scenario, mode="dry-run")
    log = _shared.open_drive_log(args, "dry-run", hand, meta, _shared.scenario_inputs(args, scenario))
    rerun = _rerun.rerun_target(
        args, [*_shared.scenario_inputs(args, scenario), *_shared.run_inputs(hand.path)]
    )
    _shared.prepare_simulation(scenario, sensed=True)  # the hand's sensed contact goes back in
    source = _shared.live_source(scenario, args)
    obstacle = SimObstacle(JointMap(hand), source, margin=args.contact_margin)
    if args.realtime or scenario.motion.file == LIVE:
        clock, sleep = time.monotonic, time.sleep
    else:
        virtual = ManualClock()
        clock, sleep = virtual, virtual.advance
    # history=0: the mock buses keep no record of their writes (nobody reads them; memory stays flat)
    buses = {name: bus_for(hand, name, clock=clock, obstacle=obstacle, history=0) for name in hand.buses}
    config = DriveConfig(
        rate_hz=args.rate, on_fault=args.on_fault, read_loads=args.loads, setup=not args.no_setup
    )
    virtual_time = isinstance(clock, ManualClock)  # nothing waits on the clock: keep every frame
    view = _rerun.open_view(
        rerun, name=f"dry-run {scenario.name}", block=virtual_time, hand=hand, force=args.force
    )
    log = _rerun.tee_drive_log(log, view, source)
    with log:
        driver = Driver(
            hand,
            buses,
            source,
            config=config,
            log=log,
            progress=Progress("dry-run"),
            clock=clock,
            sleep=sleep,
        )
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
        "scenario": scenario.name,
        "servos": len(hand.servos),
        "cycles": result.cycles,
        "ramp_cycles": result.ramp_cycles,
        "stopped_by": result.stopped_by,
        "stop_reason": source.stop_reason,
        "final_phase": _phase(source),
        "limit_events": result.limit_events,
        "read_failures": result.read_failures,
        "closed_on_load": result.held_joints,
        "sensed_contacts": result.sensed_contacts,
        "setup_writes": result.setup_writes,
        "log": str(log.path) if log.created else None,
        "log_rows": rows,
        **totals,
    }
    summary.update(grasp_summary(hand, source))
    m = source.metrics()
    summary.update(grasped=m.grasped, lifted=m.lifted, simulation_passed=m.passed)
    _shared.print_summary(summary, args.json)
    return 0


def _phase(source) -> str:
    from sim.names import PHASES

    return PHASES[int(source.state.phase[0])]
