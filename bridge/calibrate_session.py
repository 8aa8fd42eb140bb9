"""Interactive calibration of a hand's servos: the logic behind ``graspbridge calibrate``.

The session talks through two functions, so a terminal, a pipe or a test can drive it:
``write(text)`` shows one line, ``read_line()`` waits for one key press (a line; it raises EOFError
when the input ends). The math is ``bridge.calibration``; this module adds the bus, the steps, the
background sampling, the summary and the atomic file write.

The interaction, exactly (``>`` is where it waits for Enter)::

    Calibrating tendon5 (tendon5.yaml): 5 servos, bus hand on /dev/pts/4 (feetech-sts, 1000000 baud).
    Torque is now OFF on every servo: the fingers move freely. Support the hand.
    Step 1/6, zero pose: put every driven joint at 0 rad (fingers straight, not spread), hold still.
      press Enter when done (Ctrl-C aborts; nothing is written)
    >
      zero pose: servo 1 = 3626, servo 2 = 470, ...
    Step 2/6, thumb: move servo 1 (thumb_curl: thumb_proximal_x+thumb_intermediate_x) slowly
      through its whole range, to both ends.
      press Enter when done (Ctrl-C aborts; nothing is written)
    >
      servo 1 (thumb_curl: ...): 1103..3626 (2523 ticks)
    ... one step per finger (``each="finger"``, default) or per servo (``each="servo"``) ...
    Summary (ticks; zero = the tick at servo angle 0):
      servo 1 (thumb_curl: ...): zero 2048 min 1103 max 2993 -> zero 2051 min 1114 max 3615  ok
      servo 2 (index_curl: ...): ... -> ...  homing offset 0 -> 1200 (the travel crossed the seam)
      servo 4 (ring_curl: ...): not moved (3 ticks): keeps zero 2048 min 406 max 3690
    Write the new calibration of 4 servos into tendon5.yaml (and 1 homing offset into the servos)? [y/N]
    >
    Wrote tendon5.yaml: servos 1, 2, 3, 5. Torque stays off.

Rules:
- Torque is turned off (acknowledged) on every servo before the first step and never turned on;
  SIGINT/SIGTERM and every exit path leave it off (``TorqueGuard``). Ctrl-C, SIGTERM or the end of the
  input at any prompt abort with ``CalibrationAbortedError``: nothing is written, not the file, not a
  register.
- Present positions of every servo are sampled in a background thread (every ``interval_s``) from
  the first step to the summary, so each servo's stream is continuous and ``record_range`` can unwrap
  it across the encoder's 4095/0 seam (sample faster than half a turn per interval; by hand that is
  never an issue).
- Zero: with ``zero_pose=True`` (default) the first step records each servo's reading with every
  joint at 0; the new ``zero`` is that reading minus the servo's offset (``calibrate_servo``).
  ``zero_pose=False`` keeps the file's zeros. ``direction`` is always kept from the file.
- Range: the recorded travel, ``margin`` (degrees, default 1) clear of each end, as ``min``/``max``.
  A servo that moved less than ``MIN_TRAVEL_DEG`` keeps its old calibration ("not moved"), so a run
  can re-calibrate only some fingers.
- Travel across the seam (the range does not fit 0..4095 without one): Feetech STS servos get a new
  homing offset (register 31, "position correction"; the servo reports ``encoder - offset``, so the
  offset moves the seam) that centres the range, and the calibration is written in the new readings.
  Dynamixel X servos cannot do that in position mode (their homing offset relabels readings but
  does not move the seam, and the valid range is ±1024), so such a servo is refused with advice to
  turn the horn on the shaft; it keeps its old calibration.
- Check: ``check_range`` maps the joint limits of the file through the new calibration; a servo
  whose range cannot hold them is written anyway but flagged "narrow" (the drive clamps those joints).
- Writing: only after the summary and a "y" (or ``yes=True``). Homing offsets first, each verified
  by reading it back and by the servo's new reading; then the file, rebuilt with
  ``set_calibration_in_text`` (comments and layout kept), validated as a hand file, and written
  atomically (a temporary file beside it, then ``os.replace``). If the file on disk changed since it
  was loaded, nothing is written. A failure after an offset was written puts the old offset back.
"""

from __future__ import annotations

import math
import signal
import threading
import time
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from sim.infra.errors import ConfigError
from sim.names import FINGERS, finger_joints

from .buses.base import Bus
from .calibrate_view import LiveView
from .calibration import (
    CalibrationResult,
    RangeCheck,
    RecordedRange,
    calibrate_servo,
    check_range,
    encoder_modulus,
    record_range,
    set_calibration_in_text,
    unwrap_ticks,
)
from .errors import BridgeError, BusError, HandFileError, SafetyError
from .guard import StopRequested, TorqueGuard
from .handfile import Calibration, Hand, ServoSpec, parse_hand
from .jointmap import JointMap

__all__ = [
    "MIN_TRAVEL_DEG",
    "CalibrationAbortedError",
    "CalibrationSession",
    "PositionSampler",
    "ServoOutcome",
    "SessionResult",
    "Step",
    "plan_steps",
    "write_text_atomic",
]

MIN_TRAVEL_DEG = 5.0  # a servo that travelled less than this during the session was not calibrated
ENTER = "  press Enter when done (Ctrl-C aborts; nothing is written)"
OFFSET_TOLERANCE = 64  # ticks: how far the reading after a new homing offset may be from the expected


class CalibrationAbortedError(BridgeError):
    """Ctrl-C, SIGTERM or the end of the input before the file was written: nothing was written.
    ``exit_code``: 128 + signal, or 2 when the input ended."""

    def __init__(self, message: str, exit_code: int):
        super().__init__(message)
        self.exit_code = exit_code


@dataclass(frozen=True)
class Step:
    """One thing the user does before pressing Enter: ``servo_ids`` are the servos it moves."""

    title: str
    servo_ids: tuple[int, ...]
    text: str
    zero_pose: bool = False


def _servo_words(servos: Sequence[ServoSpec]) -> str:
    names = [s.describe() for s in servos]
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


def plan_steps(hand: Hand, *, each: str = "finger", zero_pose: bool = True) -> list[Step]:
    """The steps of a session: the zero pose (optional), then one step per finger whose servos drive
    only that finger's joints (``each="finger"``) -- the rest, and everything with ``each="servo"``,
    one step per servo, in file order."""
    if each not in ("finger", "servo"):
        raise ValueError(f"each must be 'finger' or 'servo', not {each!r}")
    steps: list[Step] = []
    if zero_pose:
        steps.append(
            Step(
                "zero pose",
                hand.ids,
                "put every driven joint at 0 rad (fingers straight, not spread), and hold still.",
                zero_pose=True,
            )
        )
    left = list(hand.servos)
    if each == "finger":
        for finger in FINGERS:
            joints = set(finger_joints(finger))
            group = [s for s in left if s.joints and set(s.joints) <= joints]  # a hold has none
            if not group:
                continue
            left = [s for s in left if s not in group]
            what = "every joint" if len(group) > 1 or len(group[0].joints) > 1 else "it"
            steps.append(
                Step(
                    finger,
                    tuple(s.id for s in group),
                    f"move the {finger}: {_servo_words(group)}; slowly, {what} through its whole range, "
                    "to both ends.",
                )
            )
    for s in left:
        steps.append(
            Step(
                f"servo {s.id}",
                (s.id,),
                f"move {s.describe()} slowly through its whole range, to both ends.",
            )
        )
    return steps


class PositionSampler:
    """Reads the present position of every servo of every bus in a background thread, every
    ``interval_s`` seconds, until ``stop()``. Keeps, per servo, the fresh readings (ticks) in order,
    each one different from the one before (a servo at rest adds nothing). Failed reads are counted,
    never stored. An exception in the thread (a port that vanished) is kept in ``error``."""

    def __init__(
        self, buses: Mapping[str, Bus], ids_on: Mapping[str, Sequence[int]], interval_s: float = 0.02
    ):
        self.buses = dict(buses)
        self.ids_on = {name: list(ids) for name, ids in ids_on.items()}
        self.interval_s = float(interval_s)
        self._samples: dict[int, list[int]] = {sid: [] for ids in self.ids_on.values() for sid in ids}
        self.failures: Counter = Counter()
        self.error: BaseException | None = None
        self._sweeps = 0
        self._cond = threading.Condition()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name="calibration sampler", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)

    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                for name, bus in self.buses.items():
                    readings = bus.read_positions(self.ids_on[name])
                    with self._cond:
                        for sid, r in readings.items():
                            if not r.ok or r.value is None:
                                self.failures[sid] += 1
                                continue
                            stream = self._samples[sid]
                            if not stream or stream[-1] != r.value:
                                stream.append(int(r.value))
                with self._cond:
                    self._sweeps += 1
                    self._cond.notify_all()
                self._stop.wait(self.interval_s)
        except BaseException as err:  # reported to the main thread at its next prompt
            self.error = err
        finally:
            with self._cond:
                self._cond.notify_all()

    @property
    def sweeps(self) -> int:
        """Completed reads of every servo so far."""
        with self._cond:
            return self._sweeps

    def wait_for_sweeps(self, n: int, timeout: float = 5.0) -> bool:
        """Wait until ``n`` sweeps are complete (False on timeout or if the thread ended)."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while self._sweeps < n:
                left = deadline - time.monotonic()
                if left <= 0 or self.error is not None or (self._thread and not self._thread.is_alive()):
                    return self._sweeps >= n
                self._cond.wait(min(left, 0.1))
        return True

    def samples(self, servo_id: int, since: int = 0) -> list[int]:
        """Readings of one servo from index ``since`` on (ticks)."""
        with self._cond:
            return list(self._samples[servo_id][since:])

    def count(self, servo_id: int) -> int:
        with self._cond:
            return len(self._samples[servo_id])


@dataclass(frozen=True)
class ServoOutcome:
    """What the session found for one servo.

    ``status``: "ok"; "narrow" (written, but the joint limits need more than the range); "not moved",
    "seam" (a Dynamixel whose travel crossed the seam), "no readings" or "error" (kept as it was).
    ``new``: the calibration to write, or None to keep ``old``. ``homing_offset``: (old, new) register
    values to write first (Feetech, travel across the seam), else None.
    """

    servo: ServoSpec
    status: str
    old: Calibration
    new: Calibration | None = None
    recorded: RecordedRange | None = None
    result: CalibrationResult | None = None
    homing_offset: tuple[int, int] | None = None
    check: RangeCheck | None = None
    note: str = ""

    @property
    def written(self) -> bool:
        return self.new is not None


@dataclass
class SessionResult:
    """The outcome of a session: every servo's ``ServoOutcome``, the new file text (None when there
    was nothing to write), and what was actually written."""

    outcomes: list[ServoOutcome]
    text: str | None = None
    path: Path | None = None
    wrote_file: bool = False
    wrote_offsets: list[int] = field(default_factory=list)

    @property
    def changed(self) -> list[ServoOutcome]:
        return [o for o in self.outcomes if o.written]


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically, keeping the file's mode (``sim.infra.paths``, the one
    place outputs are written): a reader or a crash sees the old file or the new one, never half."""
    from sim.infra.paths import write_text_atomic as write

    write(path, text, what="calibrated hand file")


def _ticks(model, degrees: float) -> int:
    return round(math.radians(degrees) / model.rad_per_tick)


class CalibrationSession:
    """One calibration of ``hand`` on ``buses`` ({bus name: Bus, not yet opened}); see the module
    docstring for the interaction.

    - ``read_line()``: blocks for one line of input (a key press); raises EOFError at the end.
    - ``write(text)``: shows one line.
    - ``each``: "finger" or "servo" (the steps); ``zero_pose``: record zeros (else keep the file's).
    - ``margin``: degrees kept clear of each recorded end; ``interval_s``: sampling period (s).
    - ``output``: the file to write (default: the hand file); ``yes``: write without asking.
    - ``live``: a ``LiveView`` that shows each servo's position and min/max during the steps.

    ``sampler`` is the running ``PositionSampler`` while the steps run (tests wait on it).
    """

    def __init__(
        self,
        hand: Hand,
        buses: Mapping[str, Bus],
        *,
        read_line: Callable[[], str],
        write: Callable[[str], None],
        each: str = "finger",
        zero_pose: bool = True,
        margin: float = 1.0,
        interval_s: float = 0.02,
        output: str | Path | None = None,
        yes: bool = False,
        live: LiveView | None = None,
    ):
        if not margin >= 0:
            raise ConfigError(f"must be >= 0 degrees, got {margin}", key="--margin", where="calibrate")
        self.hand = hand
        self.buses = dict(buses)
        self.read_line = read_line
        self.write = write
        self.steps = plan_steps(hand, each=each, zero_pose=zero_pose)
        self.zero_pose = zero_pose
        self.margin = float(margin)
        self.interval_s = interval_s
        self.output = Path(output) if output is not None else Path(hand.path)
        self.yes = yes
        self.live = live
        self.jointmap = JointMap(hand)
        self.ids_on = {name: [s.id for s in hand.servos_on(name)] for name in self.buses}
        self.sampler: PositionSampler | None = None
        self._zero_index: dict[int, int] = {}
        self._old_offsets: dict[int, int] = {}

    # ------------------------------------------------------------------ the run
    def run(self) -> SessionResult:
        """Torque off, the steps, the summary, then (confirmed) the write. Raises CalibrationAbortedError
        (nothing written), or a BridgeError for the hardware (a servo that does not answer...)."""
        guard = TorqueGuard(list(self.buses.values()))
        try:
            for bus in self.buses.values():
                bus.open()
            with guard:
                try:
                    return self._run()
                except StopRequested as err:
                    by = "Ctrl-C" if err.signum == signal.SIGINT else str(err)
                    raise CalibrationAbortedError(
                        f"calibration aborted by {by}: nothing was written; torque is off", 128 + err.signum
                    ) from None
                except KeyboardInterrupt:
                    raise CalibrationAbortedError(
                        "calibration aborted by Ctrl-C: nothing was written; torque is off", 130
                    ) from None
                except EOFError:
                    raise CalibrationAbortedError(
                        "the input ended before the calibration was confirmed: nothing was written; "
                        "torque is off",
                        2,
                    ) from None
                finally:
                    if self.sampler is not None:
                        self.sampler.stop()
        finally:
            for bus in self.buses.values():
                bus.close()

    def _run(self) -> SessionResult:
        self._start()
        self.sampler = PositionSampler(self.buses, self.ids_on, self.interval_s)
        self.sampler.start()
        marks: dict[int, int] = {}
        for k, step in enumerate(self.steps, 1):
            self.write(f"Step {k}/{len(self.steps)}, {step.title}: {step.text}")
            marks = {sid: max(0, self.sampler.count(sid) - 1) for sid in step.servo_ids}
            self.write(ENTER)
            if self.live is not None:  # each servo's position and min/max so far, while moving
                self.live.start([self.hand.servo(s) for s in step.servo_ids], self.sampler.samples, marks)
            try:
                self.read_line()
            finally:
                if self.live is not None:
                    self.live.stop()
            self._catch_up()
            if step.zero_pose:
                self._record_zero()
            else:
                self._show_travel(step, marks)
        self.sampler.stop()
        self._raise_sampler_error()
        outcomes = [self._outcome(s) for s in self.hand.servos]
        result = SessionResult(outcomes)
        self._summary(outcomes)
        changed = result.changed
        if not changed:
            self.write("Nothing to write: no servo has a new calibration. Torque stays off.")
            return result
        result.text = self._new_text(changed)
        offsets = [o for o in changed if o.homing_offset is not None]
        extra = f" (and {len(offsets)} homing offset(s) into the servos)" if offsets else ""
        question = f"Write the new calibration of {len(changed)} servo(s) into {self.output}{extra}? [y/N]"
        self.write(question)
        if not self.yes and self.read_line().strip().lower() not in ("y", "yes"):
            self.write("Not written. Torque stays off.")
            return result
        self._apply(result, offsets)
        ids = ", ".join(str(o.servo.id) for o in changed)
        self.write(f"Wrote {self.output}: servo(s) {ids}. Torque stays off.")
        return result

    def _start(self) -> None:
        hand = self.hand
        where = "; ".join(
            f"bus {name} on {bus.port} ({hand.buses[name].protocol}, {bus.baud} baud)"
            for name, bus in self.buses.items()
        )
        self.write(f"Calibrating {hand.name} ({hand.path}): {len(hand.servos)} servos, {where}.")
        for name, bus in self.buses.items():
            for sid in self.ids_on[name]:
                servo = hand.servo(sid)
                number = bus.ping(sid)
                if number is None:
                    raise BusError(f"{servo.describe()}: does not answer a ping on {bus.port}", servo_id=sid)
                expected = servo.model.model_number
                if expected is None:  # no public source gives it (model data): the hand file must
                    raise BusError(
                        f"{servo.describe()}: answers as model number {number}, but no public source gives "
                        f"the model number of a {servo.model.name}; give it in the hand file's models: "
                        f"section ({servo.model.name}: {{like: {servo.model.name}, model_number: {number}}})",
                        servo_id=sid,
                    )
                if number != expected:
                    raise BusError(
                        f"{servo.describe()}: answers as model number {number}, but the hand file says "
                        f"{servo.model.name} ({expected})",
                        servo_id=sid,
                    )
            try:
                bus.set_torque(self.ids_on[name], False)
            except BusError as err:
                sid = err.servo_id
                who = hand.servo(sid).describe() if sid in hand.ids else f"bus {name}"
                raise BusError(f"{who}: torque off not acknowledged: {err}", servo_id=sid) from err
            offset_ids = [sid for sid in self.ids_on[name] if self._offset_moves_seam(hand.servo(sid))]
            if offset_ids:
                for sid, r in bus.read_register("homing_offset", offset_ids).items():
                    if not r.ok:
                        raise BusError(
                            f"{hand.servo(sid).describe()}: homing offset unreadable ({r.error})",
                            servo_id=sid,
                        )
                    self._old_offsets[sid] = int(r.value)  # type: ignore[arg-type]
        self.write("Torque is now OFF on every servo: the fingers move freely. Support the hand.")

    def _catch_up(self) -> None:
        """After Enter: one more complete sweep, so the readings include where the servos are now."""
        assert self.sampler is not None
        self._raise_sampler_error()
        self.sampler.wait_for_sweeps(self.sampler.sweeps + 1)
        self._raise_sampler_error()

    def _raise_sampler_error(self) -> None:
        if self.sampler is not None and self.sampler.error is not None:
            raise self.sampler.error

    def _record_zero(self) -> None:
        assert self.sampler is not None
        parts = []
        for s in self.hand.servos:
            n = self.sampler.count(s.id)
            if n == 0:
                raise BusError(f"{s.describe()}: no position read at the zero pose", servo_id=s.id)
            self._zero_index[s.id] = n - 1
            parts.append(f"servo {s.id} = {self.sampler.samples(s.id, n - 1)[0]}")
        self.write("  zero pose: " + ", ".join(parts))

    def _show_travel(self, step: Step, marks: Mapping[int, int]) -> None:
        assert self.sampler is not None
        for sid in step.servo_ids:
            servo = self.hand.servo(sid)
            samples = self.sampler.samples(sid, marks.get(sid, 0))
            if not samples:
                self.write(f"  {servo.describe()}: no readings")
                continue
            rec = record_range(samples, servo.model)
            self.write(f"  {servo.describe()}: {_travel_text(rec)}")

    # ------------------------------------------------------------------ the numbers
    @staticmethod
    def _offset_moves_seam(servo: ServoSpec) -> bool:
        """Feetech STS: the homing offset shifts readings modulo a turn (it moves the seam)."""
        return servo.model.protocol.startswith("feetech") and servo.model.has("homing_offset")

    def _outcome(self, servo: ServoSpec) -> ServoOutcome:
        assert self.sampler is not None
        model, old = servo.model, servo.calibration
        samples = self.sampler.samples(servo.id)
        if not samples:
            return ServoOutcome(servo, "no readings", old, note="no position was read")
        rec = record_range(samples, model)
        if rec.span < _ticks(model, MIN_TRAVEL_DEG):
            return ServoOutcome(servo, "not moved", old, recorded=rec, note=f"not moved ({rec.span} ticks)")
        if rec.crossed_seam and not self._offset_moves_seam(servo):
            lo, hi = rec.lo % (rec.modulus or 1), rec.hi % (rec.modulus or 1)
            return ServoOutcome(
                servo,
                "seam",
                old,
                recorded=rec,
                note=(
                    f"its travel crosses the encoder's {model.tick_range[1]}/0 seam (from {lo} through "
                    f"{model.tick_range[1]}/0 to {hi}); a Dynamixel {model.name} in position mode "
                    "cannot move across it and its homing offset does not move the seam: turn the horn "
                    "on the shaft "
                    "(about half a turn) so the travel sits inside "
                    f"{model.tick_range[0]}..{model.tick_range[1]}, then calibrate again"
                ),
            )
        zero = None
        if self.zero_pose:
            unwrapped = unwrap_ticks(samples, encoder_modulus(model))
            zero = int(unwrapped[self._zero_index[servo.id]])
        try:
            res = calibrate_servo(
                rec,
                model,
                direction=old.direction,
                zero=zero,
                offset=servo.offset,
                margin=min(_ticks(model, self.margin), rec.span // 2),
            )
        except SafetyError as err:
            return ServoOutcome(servo, "error", old, recorded=rec, note=str(err))
        cal = res.calibration
        offset_pair = None
        if res.shift:
            turn = rec.modulus or 0
            if not self.zero_pose:  # the old zero, in the new readings
                cal = Calibration((old.zero + res.shift) % turn, cal.direction, cal.min, cal.max)
            old_offset = self._old_offsets.get(servo.id, 0)
            new_offset = (old_offset - res.shift + turn // 2) % turn - turn // 2  # reading = encoder - offset
            limit = _offset_limit(model)
            if abs(new_offset) > limit:
                return ServoOutcome(
                    servo,
                    "error",
                    old,
                    recorded=rec,
                    note=f"the homing offset {new_offset} it needs is outside ±{limit}: turn the horn a "
                    "little on the shaft and calibrate again",
                )
            offset_pair = (old_offset, new_offset)
        elif not self.zero_pose:
            cal = Calibration(old.zero, cal.direction, cal.min, cal.max)
        check = check_range(self.jointmap, servo.id, cal.min, cal.max, calibration=cal)
        status = "ok" if check.ok else "narrow"
        who = f"{servo.describe()}: "
        problems = [p[len(who) :] if p.startswith(who) else p for p in check.problems]
        note = "" if check.ok else "; ".join(problems) + " (the drive will clamp those joints)"
        if offset_pair is not None:
            moved = f"homing offset {offset_pair[0]} -> {offset_pair[1]} (the travel crossed the seam)"
            note = moved + (f"; {note}" if note else "")
        return ServoOutcome(servo, status, old, cal, rec, res, offset_pair, check, note)

    def _summary(self, outcomes: Sequence[ServoOutcome]) -> None:
        self.write("Summary (ticks; zero = the tick at servo angle 0):")
        for o in outcomes:
            who = o.servo.describe()
            if o.new is None:
                label = "" if o.status == "not moved" else "NOT CALIBRATED: "
                keeps = f"keeps zero {o.old.zero} min {o.old.min} max {o.old.max}"
                self.write(f"  {who}: {label}{o.note}; {keeps}")
                continue
            self.write(
                f"  {who}: zero {o.old.zero} min {o.old.min} max {o.old.max} -> "
                f"zero {o.new.zero} min {o.new.min} max {o.new.max}  {o.status}"
                + (f": {o.note}" if o.note else "")
            )

    def _new_text(self, changed: Sequence[ServoOutcome]) -> str:
        text = self.hand.text
        for o in changed:
            c = o.new
            assert c is not None
            values = {"zero": c.zero, "min": c.min, "max": c.max}
            if o.old.nominal:  # no calibration in the file yet: the whole block is written
                values["direction"] = c.direction
            text = set_calibration_in_text(text, o.servo.id, values)
        parse_hand(text, str(self.output))  # the result must still be a valid hand file
        return text

    # ------------------------------------------------------------------ writing
    def _apply(self, result: SessionResult, offsets: Sequence[ServoOutcome]) -> None:
        """Homing offsets (verified), then the file; a failure puts the written offsets back."""
        assert result.text is not None
        self._check_unchanged_on_disk()
        done: list[ServoOutcome] = []
        try:
            for o in offsets:
                self._write_offset(o)
                done.append(o)
                result.wrote_offsets.append(o.servo.id)
            write_text_atomic(self.output, result.text)
        except BaseException:
            for o in done:
                try:
                    self._bus_of(o.servo).write_register(o.servo.id, "homing_offset", o.homing_offset[0])
                except BridgeError:
                    pass
            result.wrote_offsets.clear()
            raise
        result.path, result.wrote_file = self.output, True

    def _check_unchanged_on_disk(self) -> None:
        import hashlib

        if Path(self.hand.path) != self.output or not self.output.exists():
            return
        if hashlib.sha256(self.output.read_bytes()).hexdigest() != self.hand.sha256:
            raise HandFileError(
                "the hand file changed on disk during the calibration; nothing was written "
                "(run graspbridge calibrate again)",
                where=str(self.output),
            )

    def _bus_of(self, servo: ServoSpec) -> Bus:
        return self.buses[servo.bus]

    def _write_offset(self, o: ServoOutcome) -> None:
        """Unlock the EEPROM, write the offset, lock it; check it reads back and that the servo's
        reading moved by the shift."""
        assert o.homing_offset is not None and o.result is not None and o.recorded is not None
        bus, sid, (old, new) = self._bus_of(o.servo), o.servo.id, o.homing_offset
        before = bus.read_positions([sid])[sid]
        model = o.servo.model
        if model.has("lock"):
            bus.write_register(sid, "lock", 0)
        bus.write_register(sid, "homing_offset", new)
        if model.has("lock"):
            bus.write_register(sid, "lock", 1)
        back = bus.read_register("homing_offset", [sid])[sid]
        after = bus.read_positions([sid])[sid]
        who = o.servo.describe()
        if not back.ok or back.value != new:
            raise BusError(f"{who}: homing offset {new} written but reads back {back.value}", servo_id=sid)
        if before.ok and after.ok:
            turn = o.recorded.modulus or 4096
            expected = (before.value + o.result.shift) % turn  # type: ignore[operator]
            off = abs((after.value - expected + turn // 2) % turn - turn // 2)  # type: ignore[operator]
            if off > OFFSET_TOLERANCE:
                raise BusError(
                    f"{who}: after homing offset {old} -> {new} it reads {after.value}, expected about "
                    f"{expected}: this servo applies the offset the other way; the old offset is put back "
                    "and nothing is written",
                    servo_id=sid,
                )


def _offset_limit(model) -> int:
    reg = model.reg("homing_offset")
    if reg.sign_magnitude and reg.sign_bit is not None:
        return (1 << reg.sign_bit) - 1
    return int(model.ticks_per_rev) // 2


def _travel_text(rec: RecordedRange) -> str:
    if rec.crossed_seam and rec.modulus:
        m = rec.modulus
        return f"{rec.lo % m}..{m - 1} and 0..{rec.hi % m} across the seam ({rec.span} ticks)"
    return f"{rec.lo}..{rec.hi} ({rec.span} ticks)"
