"""The drive loop: targets -> the one safety gate -> the bus -> read back -> log, at a fixed rate.

    for each cycle (every 1/rate s):
        target q (25,)   <- the source (live simulation, or a log being replayed)
        hold on contact  <- a finger whose servo load passed its threshold stops closing
                            (and the simulation is told: bridge.holds, sim.sensed)
        goals            <- JointMap.limit(q, previous goals, dt)   (joint, servo and speed limits)
        bus.write_goals  <- one sync write per bus (the bus refuses anything out of range)
        positions, loads <- one sync read per bus of each servo's present block, position through
                            load in one byte range (per-servo READs where there is no sync read)
        log row          <- commanded q, goals, fresh read-backs (failed reads logged as not ok)

Start-up: open every bus (a missing or busy port is one error, nothing sent), ping every servo and
check its model, write the hand file's setup registers with torque off and verify them
(``bridge.servo_setup``; skipped with ``DriveConfig.setup=False``), read the present pose (every servo
must answer), write it as the goal, turn torque on, then move slowly from it to the first target
(``JointMap.start_ramp``) — so enabling torque never makes a servo jump — and only then follow the
trajectory.

Closing on contact: during the trajectory a finger stops closing when the simulation's phalanx
touches the object (the simulation stops the joint) or when the servo's measured load passes its
``load_threshold`` (the physical form of the paper's "rotate until collided", ``bridge.holds``): the
servo then keeps pressing at the goal it had, and the simulation is told (``TargetSource.sense``):
its joint is held at the angle measured from the servos, its phalanges count as in contact. The hold
ends when the load falls away (the finger may close again) or the simulation opens the finger.

Stops: a servo that gives no fresh position for ``stale_limit_s``, a hardware fault (overload,
overheating, ...; ``on_fault="stop"``, or ``"warn"`` to log it and go on), a bus error, a port that
vanishes (``PortLostError``, naming the port and the servos whose torque could not be confirmed
off), a log write that fails (``LogWriteError``), or a signal in ``guard.STOP_SIGNALS``. Every one of
them ends with torque off on every servo that still answers (``TorqueGuard``), a last log row naming
what happened, and an error naming the servo ID and its joint where one servo is to blame.

The log is written only once the run has started (torque on): a run refused at start-up (a port that
cannot be opened, a servo that does not answer its ping) leaves no log at all.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from sim.names import JOINT_INDEX

from .buses.base import Bus, Reading
from .buses.present import PresentRead
from .drivelog import CycleRecord, DriveLogWriter
from .errors import BridgeError, BusError, LogWriteError, PortError
from .guard import StopRequested, TorqueGuard, stop_behind
from .handfile import Hand
from .health import problems as health_problems
from .holds import ContactHolds
from .jointmap import JointMap
from .progress import Progress
from .runstats import RunningStats
from .sources import Target, TargetSource


class DriveFaultError(BusError):
    """The drive stopped because of the hardware (a servo stopped answering, reported a fault, a bus
    failed). Names the servo ID and its joint(s)."""


class PortLostError(DriveFaultError):
    """A port that was open went away during the run (unplugged adapter, vanished pty): names the
    port and the servos on which torque could not be confirmed off."""


@dataclass
class DriveConfig:
    """How the loop runs. ``rate_hz=None`` uses the source's own rate (the simulation's 100 Hz)."""

    rate_hz: float | None = None
    realtime: bool = True  # sleep to hold the rate; False runs as fast as the bus answers
    # A servo without a fresh position this long stops the run, at the end of the position read that
    # finds it -- which first waits out the bus's retries: the run stops at most STOP_BOUND_S after
    # the servo's last fresh answer (0.10 s measured on Feetech STS, 0.17 s on Dynamixel 2.0).
    stale_limit_s: float = 0.1
    on_fault: str = "stop"  # "stop" or "warn"
    # Which loads to hand on each cycle (log, closing on contact): "always" (every servo, every cycle),
    # "contact" (only servos with a load_threshold, only while the fingers close), or "never". The
    # bus time is the same for all three: position and load are always read as one block (see _read).
    read_loads: str = "always"
    ramp_speed_fraction: float = 0.25
    check_models: bool = True
    setup: bool = True  # write the hand file's setup: registers at start, torque off (``servo_setup``)


@dataclass
class DriveResult:
    cycles: int = 0
    ramp_cycles: int = 0
    stopped_by: str = "end"  # "end", "fault", "signal", "error", "stream" (a live source stopped)
    limit_events: int = 0
    read_failures: int = 0
    held_joints: dict[str, float] = field(default_factory=dict)  # joint -> the angle it was held at
    sensed_contacts: dict[str, dict[str, float]] = field(default_factory=dict)  # servo -> {joint: angle}
    warnings: list[str] = field(default_factory=list)
    torque_off_failures: list[str] = field(default_factory=list)
    # the bus time of each trajectory cycle, as running statistics (bounded memory: see runstats)
    cycle_ms: RunningStats = field(default_factory=RunningStats)
    setup_writes: list[str] = field(default_factory=list)  # what the setup changed, servos grouped

    @property
    def median_cycle_ms(self) -> float:
        return self.cycle_ms.median


STOP_BOUND_S = (
    0.25  # see DriveConfig.stale_limit_s; README "Safety" and tests/integration/test_faults_drive.py
)


class Driver:
    """Runs one trajectory on a hand. ``buses``: {bus name: Bus (not yet opened)}.

    ``clock``/``sleep`` are injectable so a dry-run on mock buses can run in virtual time.
    """

    def __init__(
        self,
        hand: Hand,
        buses: Mapping[str, Bus],
        source: TargetSource,
        *,
        config: DriveConfig | None = None,
        log: DriveLogWriter | None = None,
        progress: Progress | None = None,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ):
        self.hand = hand
        self.jointmap = JointMap(hand)
        self.buses = dict(buses)
        self.source = source
        self.config = config or DriveConfig()
        if self.config.read_loads not in ("always", "contact", "never"):
            raise ValueError(f"read_loads must be always, contact or never, got {self.config.read_loads!r}")
        self.dt = 1.0 / self.config.rate_hz if self.config.rate_hz else source.dt
        self.log = log
        self.progress = progress
        self.clock = clock
        self.sleep = sleep
        self.result = DriveResult()
        self._ids_on = {name: [s.id for s in hand.servos_on(name)] for name in self.buses}
        # the reads as arrays in the joint map's (the hand file's) order: each bus's rows in it, and
        # the order the buses' servos are read in (the order the checks go through them)
        ids = self.jointmap.ids
        self._rows = {
            name: np.array([self.jointmap.index[sid] for sid in on], dtype=np.intp)
            for name, on in self._ids_on.items()
        }
        self._read_order = np.concatenate([*self._rows.values(), np.zeros(0, dtype=np.intp)])
        # one bus whose servos are in the map's order: its read is the hand's, as it comes
        self._one_read = len(self.buses) == 1 and np.array_equal(self._read_order, np.arange(len(ids)))
        with_threshold = np.array([s.load_threshold is not None for s in hand.servos], dtype=bool)
        self._wanted_loads = {  # read_loads -> (for the close phase, for the others): loads handed on
            "always": (np.ones(len(ids), dtype=bool),) * 2,
            "contact": (with_threshold, np.zeros(len(ids), dtype=bool)),
            "never": (np.zeros(len(ids), dtype=bool),) * 2,
        }
        self._goals: dict[int, int] = {}
        self._last_fresh = np.full(len(ids), np.nan)  # clock() of each servo's last fresh position
        self.holds = ContactHolds(hand, self.jointmap)
        self._warned: set[tuple[int, str]] = set()
        self._t0 = 0.0
        self._opened = False  # every bus open: a port error from now on is a port lost mid-run
        self._started = False  # torque went on: from now on the run is logged

    # ------------------------------------------------------------------ naming
    def joints_of(self, servo_id: int) -> str:
        return "+".join(self.hand.servo(servo_id).joints) or "(hold)"  # a hold servo drives no joint

    def _fault(self, message: str, servo_id: int | None) -> DriveFaultError:
        joint = self.joints_of(servo_id) if servo_id is not None else None
        who = f"{self.hand.servo(servo_id).describe()}: " if servo_id is not None else ""
        return DriveFaultError(who + message, servo_id=servo_id, joint=joint)

    # ------------------------------------------------------------------ bus helpers
    def _write(self, goals: Mapping[int, int]) -> None:
        for name, bus in self.buses.items():
            bus.write_goals({sid: goals[sid] for sid in self._ids_on[name]})
        self._goals = dict(goals)

    def _read(self, phase: str = "", *, with_loads: bool = True) -> PresentRead:
        """Present positions of every servo, and the loads ``DriveConfig.read_loads`` asks for, as
        arrays in the joint map's order (``load_ok`` is False for a load not asked for).

        Every read of the run -- start-up pose, ramp, trajectory, whatever ``read_loads`` says -- is
        the same one: each servo's present block (position through load, ``Bus.read_present_arrays``),
        so a late reply of one register can never be taken for another's. ``read_loads`` only chooses
        which of the loads read are handed on (logged, and used for closing on contact)."""
        n = len(self.jointmap.ids)
        mode = self.config.read_loads if with_loads else "never"
        close, other = self._wanted_loads[mode]
        wanted = close if phase == "close" else other
        if self._one_read:
            ((name, bus),) = self.buses.items()
            got = bus.read_present_arrays(self._ids_on[name])
            read = PresentRead(self.jointmap.ids, got.positions, got.loads, got.ok, got.load_ok & wanted,
                               got.times, got.attempts, got.faults, got.errors)  # fmt: skip
            self._check_stale(read, self.clock())
            return read
        positions, loads = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
        ok, load_ok = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
        times, attempts = np.full(n, np.nan), np.zeros(n, dtype=np.int64)
        faults: dict[int, str] = {}
        errors: dict[int, str] = {}
        read = PresentRead(self.jointmap.ids, positions, loads, ok, load_ok, times, attempts, faults, errors)
        done = 0
        for name, bus in self.buses.items():
            rows = self._rows[name]
            got = bus.read_present_arrays(self._ids_on[name])
            positions[rows], loads[rows], ok[rows] = got.positions, got.loads, got.ok
            load_ok[rows] = got.load_ok & wanted[rows]
            times[rows], attempts[rows] = got.times, got.attempts
            faults.update(got.faults)
            errors.update(got.errors)
            done += len(rows)
            # before the next bus's read adds its retries
            self._check_stale(read, self.clock(), self._read_order[:done])
        return read

    def _check_health(self, read: PresentRead, now: float) -> str:
        """Stale servos and hardware faults: raise DriveFaultError to stop, or return a warning event."""
        events = []
        self._last_fresh[read.ok] = now
        self._check_stale(read, now)
        faults = read.faults
        for i in self._read_order if faults else ():
            sid = self.jointmap.ids[i]
            fault = faults.get(sid)
            if not fault:
                continue
            events.append(
                self._stop_or_warn(
                    sid, f"reports a hardware fault: {fault}", f"hardware fault {fault}", fault
                )
            )
        return "; ".join(e for e in events if e)

    def _stop_or_warn(self, sid: int, stop: str, warn: str, kind: str) -> str:
        """A servo's fault: stop (``on_fault="stop"``: DriveFaultError ``stop``), or the warning event
        ``warn``, once per servo and ``kind`` ("" after the first)."""
        if self.config.on_fault == "stop":
            raise self._fault(stop, sid)
        if (sid, kind) in self._warned:
            return ""
        self._warned.add((sid, kind))
        msg = f"{self.hand.servo(sid).describe()}: {warn} (continuing: on_fault=warn)"
        self.result.warnings.append(msg)
        return msg

    def _read_health(self) -> tuple[dict[int, Reading], dict[int, float | None]]:
        """Every servo's temperature and input voltage: one health-block read per bus."""
        temperatures: dict[int, Reading] = {}
        volts: dict[int, float | None] = {}
        for name, bus in self.buses.items():
            t, v = bus.read_health(self._ids_on[name])
            temperatures.update(t)
            volts.update(v)
        return temperatures, volts

    def _check_servo_health(
        self, temperatures: Mapping[int, Reading], volts: Mapping[int, float | None]
    ) -> str:
        """Temperature and voltage out of the hand's ``health`` limits: raise DriveFaultError to stop,
        or (``on_fault="warn"``) return a warning event, once per servo and kind."""
        problems = health_problems(self.hand.health, temperatures, volts)
        events = [self._stop_or_warn(sid, what, what, what.partition(" ")[0]) for sid, what in problems]
        return "; ".join(e for e in events if e)

    def _check_stale(self, read: PresentRead, now: float, rows: np.ndarray | None = None) -> None:
        """Stop (DriveFaultError) for a servo whose last fresh position is ``stale_limit_s`` old;
        ``rows``: the servos to look at (default: all), in the order they are read."""
        if read.ok.all():
            return
        for i in self._read_order if rows is None else rows:
            last = self._last_fresh[i]
            if read.ok[i] or last != last:  # fresh, or no fresh position yet (NaN)
                continue
            if now - last >= self.config.stale_limit_s - 1e-9:
                sid = self.jointmap.ids[i]
                raise self._fault(
                    f"stopped answering: no fresh position for {float(now - last):.3f} s "
                    f"(last error: {read.errors[sid]})",
                    sid,
                )

    # ------------------------------------------------------------------ the run
    def _log(
        self,
        t: float,
        phase: str,
        q: np.ndarray,
        read: PresentRead,
        cycle_ms: float,
        late_ms: float,
        event: str,
        limits: int = 0,
        health: tuple[dict[int, Reading], dict[int, float | None]] | None = None,
    ) -> None:
        if self.log is None:
            return
        keep = getattr(self.log, "keep", None)  # --log-every: a row the log leaves out is not built
        if keep is not None and not keep(phase, event):
            return
        from sim.infra.errors import OutputError

        ids = read.ids
        positions = _fresh(ids, read.positions, read.ok)
        mode = self.config.read_loads
        if mode == "always":  # every load is handed on: None where it is not fresh
            loads = _fresh(ids, read.loads, read.load_ok)
        else:  # only the servos whose loads were asked for this cycle
            close, other = self._wanted_loads[mode]
            wanted = (close if phase == "close" else other).tolist()
            loads = {
                sid: v if f else None
                for sid, v, f, w in zip(ids, read.loads.tolist(), read.load_ok.tolist(), wanted, strict=True)
                if w
            }
        try:
            self._write_log(
                CycleRecord(
                    t=t,
                    phase=phase,
                    q=q,
                    goals=self._goals,
                    positions=positions,
                    loads=loads,
                    cycle_ms=cycle_ms,
                    late_ms=late_ms,
                    event=event,
                    q_meas=self.holds.measured_array(read, q),
                    limits=limits,
                    temperatures=None if health is None else {s: r.value for s, r in health[0].items()},
                    volts=None if health is None else health[1],
                )
            )
        except OutputError as err:
            raise LogWriteError(str(err)) from None

    def _write_log(self, record: CycleRecord) -> None:
        assert self.log is not None
        self.log.write(record)

    def _start(self) -> None:
        for bus in self.buses.values():
            bus.open()
        if self.config.check_models:
            for name, bus in self.buses.items():
                for sid in self._ids_on[name]:
                    number = bus.ping(sid)
                    expected = self.hand.servo(sid).model
                    if number is None:
                        raise self._fault(f"does not answer a ping on {bus.port}", sid)
                    if expected.model_number is None:
                        raise self._fault(
                            f"answers as model number {number}, but no public source gives the model number "
                            f"of a {expected.name}; give it in the hand file's models: section "
                            f"({expected.name}: {{like: {expected.name}, model_number: {number}}}) once "
                            "you know the servo is one",
                            sid,
                        )
                    if number != expected.model_number:
                        raise self._fault(
                            f"answers as model number {number}, but the hand file says {expected.name} "
                            f"({expected.model_number})",
                            sid,
                        )
        self._opened = True  # a port error from here on is a port lost mid-run
        if self.config.setup:
            self._setup()

    def _setup(self) -> None:
        """The hand file's setup registers, torque off, verified (``bridge.servo_setup``)."""
        from .servo_setup import SetupError, apply_setup, summarize

        for name, bus in self.buses.items():
            try:
                done = apply_setup(bus, self.hand.servos_on(name))
            except SetupError as err:
                sid = err.servo_id
                raise DriveFaultError(str(err), servo_id=sid, joint=self.joints_of(sid)) from err
            self.result.setup_writes.extend(summarize(done.written))

    def _present_pose(self) -> dict[int, int]:
        read = self._read(with_loads=False)
        missing = [i for i in self._read_order if not read.ok[i]]
        if missing:
            sid = self.jointmap.ids[missing[0]]
            raise self._fault(f"no present position at start-up ({read.errors[sid]})", sid)
        # the stale clock starts here: a servo silent from the first cycle on stops
        self._last_fresh[:] = self.clock()
        return {read.ids[i]: int(read.positions[i]) for i in self._read_order}

    def _wait(self, k: int) -> float:
        """Sleep until cycle k's slot; returns how late (ms) the cycle starts."""
        slot = self._t0 + k * self.dt
        now = self.clock()
        if self.config.realtime and now < slot:
            self.sleep(slot - now)
            now = self.clock()
        return max(0.0, (now - slot) * 1000.0) if self.config.realtime else 0.0

    def run(self) -> DriveResult:
        """Run to the end of the source, or until a stop. Raises DriveFaultError (hardware; a
        PortLostError for a port that went away), LogWriteError, SafetyError, PortError (a port that
        could not be opened) or StopRequested after torque is off and the log has its last row."""
        guard = TorqueGuard(list(self.buses.values()))
        result = self.result
        event = ""
        lost: PortError | None = None
        try:
            with guard:
                try:
                    self._start()
                    self._run_cycles()
                    if self.source.stop_reason is not None:  # a live stream stalled, ended or went bad
                        result.stopped_by = "stream"
                        result.warnings.append(self.source.stop_reason)
                        event = f"stopped: {self.source.stop_reason}"
                except StopRequested as err:
                    result.stopped_by = "signal"
                    event = f"stopped by {err}"
                    raise
                except SystemError as err:  # a signal raised inside a C extension's Python callback
                    stop = stop_behind(err)
                    if stop is None:
                        raise
                    result.stopped_by = "signal"
                    event = f"stopped by {stop}"
                    raise stop from None
                except DriveFaultError as err:
                    result.stopped_by = "fault"
                    event = f"fault: {err}"
                    raise
                except PortError as err:
                    if not self._opened:  # could not be opened: nothing was sent
                        result.stopped_by = "error"
                        event = f"error: {err}"
                        raise
                    result.stopped_by = "fault"
                    lost = err
                    raise
                except LogWriteError as err:
                    result.stopped_by = "error"
                    event = f"error: {err}"
                    raise
                except BusError as err:  # a servo or the bus failed: name the servo and its joint
                    result.stopped_by = "fault"
                    sid = err.servo_id if err.servo_id in self.hand.ids else None
                    fault = self._fault(str(err), sid)
                    event = f"fault: {fault}"
                    raise fault from err
                except BridgeError as err:
                    result.stopped_by = "error"
                    event = f"error: {err}"
                    raise
        except PortError as err:
            if lost is not err:
                raise
            gone = self._port_lost(err, guard.failures)
            event = f"fault: {gone}"
            raise gone from err
        except LogWriteError as err:
            raise LogWriteError(
                f"{err}; the run was stopped, {_torque_text(self.hand, guard.failures)}"
            ) from None
        finally:
            result.torque_off_failures = [str(f) for f in guard.failures]
            if event and self.log is not None and self._started:
                self._log_stop(event, guard.failures)
            for bus in self.buses.values():
                bus.close()
            if self.progress is not None:
                self.progress.done()
        return result

    def _log_stop(self, event: str, failures: list) -> None:
        """The last row, naming the stop; a log that can no longer be written is left as it is."""
        from sim.infra.errors import OutputError

        torque = "; torque off" if not failures else f"; torque off FAILED on {len(failures)} servo(s)"
        try:
            self._write_log(
                CycleRecord(
                    t=self.clock() - self._t0,
                    phase="stop",
                    q=np.full(len(JOINT_INDEX), np.nan),
                    goals=self._goals,
                    positions={},
                    loads={},
                    event=event + torque,
                )
            )
        except (OutputError, OSError):
            pass

    def _port_lost(self, err: PortError, failures: list) -> PortLostError:
        """The error for a port that went away mid-run: the port, why, and where torque is unconfirmed."""
        port = err.port or next((b.port for b in self.buses.values() if not b.is_open), "the port")
        reason = str(err).split(": ", 1)[-1] if str(err).startswith("cannot use port") else str(err)
        return PortLostError(
            f"port {port} went away during the run ({reason}); {_torque_text(self.hand, failures)}"
        )

    def _run_cycles(self) -> None:
        cfg, jm, result = self.config, self.jointmap, self.result
        first = self.source.next()
        if first is None:
            return
        present = self._present_pose()
        first_goal = jm.clamp(first.q, hold=present).goals
        ramp = jm.start_ramp(present, first_goal, self.dt, speed_fraction=cfg.ramp_speed_fraction)
        self._t0 = self.clock()
        self._write(ramp[0])
        self._started = True
        for name, bus in self.buses.items():
            bus.set_torque(self._ids_on[name], True)
        total = None if self.source.total is None else len(ramp) - 1 + self.source.total
        k = 0
        for goals in ramp[1:]:
            if self.source.check() is not None:  # a live stream stalled: stop (torque goes off)
                return
            k += 1
            late = self._wait(k)
            c0 = self.clock()
            self._write(goals)
            read = self._read()
            cycle_ms = (self.clock() - c0) * 1000.0
            event = self._check_health(read, self.clock())
            self._log(self.clock() - self._t0, "ramp", first.q, read, cycle_ms, late, event)
            result.ramp_cycles += 1
            if self.progress:
                self.progress.update(k, total, "ramp")
        target: Target | None = first
        while target is not None:
            k += 1
            late = self._wait(k)
            c0 = self.clock()
            q = self.holds.apply(target.q)
            limited = jm.limit(q, self._goals, self.dt)
            result.limit_events += len(limited.events)
            self._write(limited.goals)
            read = self._read(target.phase)
            health = self._read_health() if (result.cycles + 1) % self.hand.health.every == 0 else None
            cycle_ms = (self.clock() - c0) * 1000.0
            result.cycle_ms.add(cycle_ms)
            events = [str(e) for e in limited.events if e.kind != "speed"]
            events.append(self._check_health(read, self.clock()))
            if health is not None:
                events.append(self._check_servo_health(*health))
            if target.phase in ("close", "lift", "carry"):
                events.extend(self.holds.update_arrays(read, q))
            self.source.sense(*self.holds.sensed())
            order = self._read_order  # the servos read (a hand's buses not given are not)
            result.read_failures += len(order) - int(np.count_nonzero(read.ok[order]))
            self._log(
                self.clock() - self._t0,
                target.phase,
                q,
                read,
                cycle_ms,
                late,
                "; ".join(e for e in events if e),
                limits=len(limited.events),
                health=health,
            )
            result.cycles += 1
            if self.progress:
                self.progress.update(k, total, target.phase)
            target = self.source.next()
        result.held_joints = {j: h.at for j, h in self.holds.ever.items()}
        result.sensed_contacts = self.holds.report()


def _fresh(ids: tuple[int, ...], values: np.ndarray, fresh: np.ndarray) -> dict[int, int | None]:
    """{id: value} for a log row, None where the value is not fresh (never an old value)."""
    if not fresh.all():
        values = np.where(fresh, values, None)  # an object array: Python ints, and None
    return dict(zip(ids, values.tolist(), strict=True))


def _torque_text(hand: Hand, failures: list) -> str:
    """``torque is off on every servo``, or the servos on which it could not be confirmed off."""
    ids = sorted({f.servo_id for f in failures if getattr(f, "servo_id", None) in hand.ids})
    if not ids and failures:
        ids = list(hand.ids)
    if not ids:
        return "torque is off on every servo"
    return "torque could not be confirmed off on servos " + ", ".join(hand.servo(i).describe() for i in ids)


def bus_for(hand: Hand, name: str, *, retries: int = 2, **kw) -> Bus:
    """A bus (not opened) for one of the hand's buses, with each servo's calibrated range as the
    bus's last-line safe range."""
    from .buses.registry import create_bus

    spec = hand.buses[name]
    servos = {s.id: s.model for s in hand.servos_on(name)}
    safe = {s.id: (s.calibration.min, s.calibration.max) for s in hand.servos_on(name)}
    kw.setdefault("sync_read", spec.sync_read)
    return create_bus(spec.protocol, spec.port, spec.baud, servos, retries=retries, safe_ranges=safe, **kw)


__all__ = [
    "STOP_BOUND_S",
    "DriveConfig",
    "DriveFaultError",
    "DriveResult",
    "Driver",
    "PortLostError",
    "bus_for",
]
