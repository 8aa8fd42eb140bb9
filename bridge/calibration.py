"""Calibration math: pure functions used by ``graspbridge calibrate`` (no bus, no files written).

A calibration is, per servo, ``zero`` (the tick at servo angle 0), ``direction`` (±1) and the allowed
tick range ``[min, max]`` (``bridge.handfile.Calibration``). Recording one:

1. The user moves the servo through its whole range while present positions are sampled.
   ``record_range(samples, model)`` unwraps the stream — on an encoder that covers a full turn
   (XL330, XM430, STS3215: 4096 ticks per turn) a jump of more than half a turn between two samples is
   taken as crossing the 4095 -> 0 seam — and returns the travelled range in *unwrapped* ticks, in the
   frame of the first sample (``unwrapped[0] == samples[0]``). Sample fast enough that the servo turns
   less than half a turn between two samples. AX-12A and SCS0009 (1024 ticks over 300°) do not wrap.
2. ``calibrate_servo(recorded, model, ...)`` expresses that range as (zero, min, max) in ticks the
   servo can be commanded with. If the range does not fit the model's tick range (it crossed the
   seam), the servo's reading has to be shifted: ``shift`` ticks are added to every raw reading (on
   the servo by its homing-offset register, or in software), chosen so that the range is centred on
   the centre tick. ``shift`` is 0 when the range already fits (unless ``center=True``).
3. ``check_range(joint_map, servo_id, lo, hi)`` says whether the joint limits of the hand file map
   inside the recorded range, and by how much they do not.

Sign convention of ``shift``: ``reading = raw + shift`` (mod a turn). Converting that into a model's
homing-offset register value (whose sign convention differs between Dynamixel and Feetech) is left to
the code that writes the register.

``set_calibration_in_text`` edits the calibration numbers of one servo in hand-file text in place,
keeping comments and layout (writing the file atomically is the caller's job).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import yaml

from .errors import HandFileError, SafetyError
from .handfile import Calibration
from .jointmap import JointMap
from .servo_models import ServoModel


def encoder_modulus(model: ServoModel) -> int | None:
    """Ticks per turn if the encoder wraps around a full turn (4096 for XL330/XM430/STS3215), else None
    (AX-12A and SCS0009 read 0..1023 over 300° and have a dead zone, no seam)."""
    lo, hi = model.tick_range
    span = hi - lo + 1
    return span if float(span) == float(model.ticks_per_rev) else None


def unwrap_ticks(samples: Sequence[int] | np.ndarray, modulus: int | None) -> np.ndarray:
    """Present-position samples (k,) -> unwrapped ticks (k,) int64, starting at ``samples[0]``.

    With a ``modulus`` (ticks per turn) each step larger than half a turn is taken as a seam crossing
    (4095 -> 0 is +1 tick, 0 -> 4095 is -1 tick). Without one, samples are returned as they are.
    """
    s = np.asarray(samples)
    if s.ndim != 1 or len(s) == 0:
        raise ValueError("need a non-empty 1-D sequence of tick samples")
    if not np.all(np.isfinite(s)) or np.any(s != np.round(s)):
        raise ValueError("tick samples must be integers")
    s = s.astype(np.int64)
    if modulus is None:
        return s
    if np.any(s < 0) or np.any(s >= modulus):
        raise ValueError(f"tick samples must be in 0..{modulus - 1} on a wrapping encoder")
    d = np.diff(s)
    d = (d + modulus // 2) % modulus - modulus // 2  # each step mapped to [-modulus/2, modulus/2)
    return np.concatenate(([s[0]], s[0] + np.cumsum(d)))


@dataclass(frozen=True)
class RecordedRange:
    """The range a servo travelled, in unwrapped ticks (frame of the first sample).

    ``lo``/``hi``: lowest and highest unwrapped tick; ``first``/``last``: unwrapped start and end;
    ``crossed_seam``: the travel went past the encoder's 4095/0 seam (lo < 0 or hi > 4095).
    """

    lo: int
    hi: int
    first: int
    last: int
    modulus: int | None
    crossed_seam: bool

    @property
    def span(self) -> int:
        return self.hi - self.lo


def record_range(samples: Sequence[int] | np.ndarray, model: ServoModel) -> RecordedRange:
    """The travelled range of a stream of present-position ticks on a servo of ``model``."""
    mod = encoder_modulus(model)
    u = unwrap_ticks(samples, mod)
    lo, hi = int(u.min()), int(u.max())
    t_lo, t_hi = model.tick_range
    return RecordedRange(lo, hi, int(u[0]), int(u[-1]), mod, lo < t_lo or hi > t_hi)


@dataclass(frozen=True)
class CalibrationResult:
    """What a range recording gives: the calibration values and the reading shift they assume.

    ``calibration``: zero/direction/min/max in shifted ticks (what the hand file holds);
    ``shift``: ticks added to every raw reading (0 when none is needed).
    """

    calibration: Calibration
    shift: int

    def as_dict(self) -> dict[str, int]:
        c = self.calibration
        return {"zero": c.zero, "direction": c.direction, "min": c.min, "max": c.max}


def centering_shift(recorded: RecordedRange, model: ServoModel) -> int:
    """Ticks to add to raw readings so the recorded range is centred on the model's centre tick,
    normalised to one turn (|shift| <= half a turn). Raises SafetyError when the range is wider than
    the tick range, or when the encoder does not wrap and the range cannot be moved."""
    t_lo, t_hi = model.tick_range
    if recorded.span > t_hi - t_lo:
        raise SafetyError(
            f"recorded range {recorded.span} ticks is wider than the {model.name} tick range {t_lo}..{t_hi}"
        )
    mod = recorded.modulus
    if mod is None:  # absolute encoder with a dead zone: readings cannot be shifted
        if recorded.crossed_seam:
            raise SafetyError(f"{model.name} does not wrap; a range outside {t_lo}..{t_hi} cannot be shifted")
        return 0
    shift = model.center_tick - (recorded.lo + recorded.hi + 1) // 2
    shift = (shift + mod // 2) % mod - mod // 2
    if model.has("homing_offset"):  # keep it representable in the register if we can
        reg = model.reg("homing_offset")
        limit = (1 << reg.sign_bit) - 1 if reg.sign_magnitude and reg.sign_bit else None
        if limit is not None and abs(shift) > limit:
            shift = int(math.copysign(limit, shift))
    return shift


def calibrate_servo(
    recorded: RecordedRange,
    model: ServoModel,
    *,
    direction: int = 1,
    zero: int | None = None,
    offset: float = 0.0,
    margin: int = 0,
    center: bool = False,
) -> CalibrationResult:
    """Turn a recorded range into calibration values for the hand file.

    ``zero``: the unwrapped tick (same frame as ``recorded``) at which the servo's joints were all at 0
    (e.g. the first sample if the user started at the zero pose); ``offset`` is that servo's offset
    (rad, the servo angle at joints 0), so the zero tick at servo angle 0 is
    ``zero - direction·offset/rad_per_tick``. Without ``zero`` the centre of the range is used.
    ``margin``: ticks kept clear of each recorded end. The range is shifted (see ``centering_shift``)
    when it does not fit the tick range, or always with ``center=True``.
    """
    if direction not in (1, -1):
        raise ValueError(f"direction must be 1 or -1, got {direction!r}")
    if margin < 0 or 2 * margin > recorded.span:
        raise SafetyError(f"margin {margin} ticks does not fit a recorded range of {recorded.span} ticks")
    t_lo, t_hi = model.tick_range
    shift = 0
    if center or recorded.crossed_seam:
        shift = centering_shift(recorded, model)
    # Readings are (raw + shift) mod a turn: the shifted window may sit whole turns away from the tick
    # range in the unwrapped frame; ``turns`` brings it (and the zero) back. ``shift`` stays normalised.
    turns = 0
    if recorded.modulus is not None:
        turns = (recorded.lo + shift - t_lo) // recorded.modulus
    lo = recorded.lo + shift - turns * (recorded.modulus or 0)
    hi = recorded.hi + shift - turns * (recorded.modulus or 0)
    if lo < t_lo or hi > t_hi:
        raise SafetyError(
            f"recorded range [{lo}, {hi}] does not fit the {model.name} tick range {t_lo}..{t_hi}"
        )
    if zero is None:
        zero_tick = (lo + hi + 1) // 2
    else:
        zero_tick = round(zero + (lo - recorded.lo) - direction * offset / model.rad_per_tick)
        if not t_lo <= zero_tick <= t_hi:
            raise SafetyError(
                f"zero tick {zero_tick} falls outside the {model.name} tick range {t_lo}..{t_hi}"
            )
    cal = Calibration(zero=int(zero_tick), direction=direction, min=int(lo + margin), max=int(hi - margin))
    return CalibrationResult(cal, int(shift))


def direction_from_motion(tick_at_zero: int, tick_at_positive: int) -> int:
    """Direction from two readings: at joint 0, and after moving the joint the positive way (closing)."""
    if tick_at_zero == tick_at_positive:
        raise SafetyError("the servo did not move between the two readings; direction unknown")
    return 1 if tick_at_positive > tick_at_zero else -1


@dataclass(frozen=True)
class RangeCheck:
    """Whether a servo's joint limits map inside a tick range (``needed`` vs ``available``, ticks)."""

    servo_id: int
    needed: tuple[float, float]
    available: tuple[int, int]
    problems: tuple[str, ...]

    @property
    def ok(self) -> bool:
        return not self.problems


def check_range(
    jmap: JointMap,
    servo_id: int,
    lo: int,
    hi: int,
    calibration: Calibration | None = None,
) -> RangeCheck:
    """Does the box of joint limits of ``servo_id`` map inside ticks [lo, hi]?

    ``calibration`` (e.g. a freshly recorded one) replaces the servo's zero and direction from the hand
    file for the check. Each problem names the servo and joints, the ticks needed and the limit.
    """
    i = jmap.index[servo_id]
    spec = jmap.hand.servo(servo_id)
    zero = jmap.zero[i] if calibration is None else calibration.zero
    direction = jmap.direction[i] if calibration is None else calibration.direction
    # Servo-angle interval of the joint box, then ticks with the (possibly new) zero and direction.
    used = jmap.A[i] != 0
    a = jmap.A[i][used]
    jlo, jhi = jmap.joint_lo[used], jmap.joint_hi[used]
    ang_lo = jmap.offset[i] + np.minimum(a * jlo, a * jhi).sum()
    ang_hi = jmap.offset[i] + np.maximum(a * jlo, a * jhi).sum()
    t = sorted(float(zero + direction * x / jmap.rad_per_tick[i]) for x in (ang_lo, ang_hi))
    problems = []
    who = spec.describe()
    if t[0] < lo - 0.5:
        problems.append(
            f"{who}: joint limits need {t[0]:.0f} ticks, below the range's low end {lo} by {lo - t[0]:.0f}"
        )
    if t[1] > hi + 0.5:
        problems.append(
            f"{who}: joint limits need {t[1]:.0f} ticks, above the range's high end {hi} by {t[1] - hi:.0f}"
        )
    return RangeCheck(servo_id, (t[0], t[1]), (int(lo), int(hi)), tuple(problems))


def set_calibration_in_text(text: str, servo_id: int, values: Mapping[str, int]) -> str:
    """Hand-file text with servo ``servo_id``'s calibration numbers replaced by ``values`` (keys among
    zero, direction, min, max), keeping every comment and the layout. Raises HandFileError when the
    servo or a key is not found in the text."""
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as err:
        raise HandFileError(f"cannot parse hand file: {err}") from err
    servos = _child(root, "servos")
    if not isinstance(servos, yaml.SequenceNode):
        raise HandFileError("no 'servos' list in the hand file")
    found = cal = None
    for item in servos.value:
        sid = _child(item, "id")
        if isinstance(sid, yaml.ScalarNode) and sid.value.strip() == str(servo_id):
            found, cal = item, _child(item, "calibration")
            break
    if cal is None and isinstance(found, yaml.MappingNode) and _is_block(text, found):
        return _insert_calibration(text, servo_id, found, values)
    if not isinstance(cal, yaml.MappingNode):
        raise HandFileError(f"servo {servo_id} with a calibration mapping not found in the hand file")
    edits = []
    for key, value in values.items():
        if key not in ("zero", "direction", "min", "max"):
            raise HandFileError(f"unknown calibration key {key!r}")
        node = _child(cal, key)
        if not isinstance(node, yaml.ScalarNode):
            raise HandFileError(f"servo {servo_id}: calibration has no {key!r} to replace")
        edits.append((node.start_mark.index, node.end_mark.index, str(int(value))))
    for start, end, new in sorted(edits, reverse=True):
        text = text[:start] + new + text[end:]
    return text


def _is_block(text: str, item: yaml.MappingNode) -> bool:
    """The servo is a block mapping (one key per line), where a line can be added."""
    return bool(item.value) and not text[item.start_mark.index :].startswith("{")


def _insert_calibration(text: str, servo_id: int, item: yaml.MappingNode, values: Mapping[str, int]) -> str:
    """A servo with no ``calibration:`` yet (it ran on nominal values): add the line after its last
    key, at that key's indentation. Every one of zero, direction, min and max must be given."""
    missing = [k for k in ("zero", "direction", "min", "max") if k not in values]
    if missing:
        raise HandFileError(f"servo {servo_id} has no calibration yet: {', '.join(missing)} must be given")
    first_key = item.value[0][0]
    indent = " " * first_key.start_mark.column
    end = item.value[-1][1].end_mark.index
    while end > 0 and text[end - 1] in " \n":  # a nested block value ends where the next line starts
        end -= 1
    line_end = text.find("\n", end)
    line_end = len(text) if line_end < 0 else line_end
    body = ", ".join(f"{k}: {int(values[k])}" for k in ("zero", "direction", "min", "max"))
    return text[:line_end] + f"\n{indent}calibration: {{{body}}}" + text[line_end:]


def _child(node: yaml.Node | None, key: str) -> yaml.Node | None:
    if not isinstance(node, yaml.MappingNode):
        return None
    for k, v in node.value:
        if isinstance(k, yaml.ScalarNode) and k.value == key:
            return v
    return None
