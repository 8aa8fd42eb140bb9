"""The paper's five evaluation questions, measured per scenario while a batch runs.

``MetricsAccumulator(model, state0)`` is updated with every new state (``update(model, state)``; it
keeps no trajectory, only a few (B,) arrays and a reference to the previous state) and
``finish(model, state)`` returns one :class:`Metrics` per scenario:

1. Does the hand rotate correctly: ``aim_error_deg``, the angle between the palm's forward axis and the
   direction to the object in the first state with the palm in contact.
2. Does collision stop the particles: ``palm_speed_after_contact`` (m/s, one step after that state) and
   ``max_penetration`` (m): max over every hand sphere and every state of ``max(0, r_i + r_o − |c_i − c_o|)``.
3. Do the fingers rotate correctly: ``fingers_in_contact`` (fingers with a phalanx within epsilon.finger
   of the object) and ``joints_at_limit`` when the grasp closes; ``pass_through``: any state where a hand
   sphere's centre is inside the object (it is deeper than its own radius).
4. Does the object stay in the hand: ``drift`` (m), how far the object moved relative to the palm from
   the grasp's close (the first state in lift) to the end of holding (the state before release, or the
   last state); ``object_rise`` and ``palm_rise`` (m) over the same span; ``lifted``: the object rose at
   least half of hand.lift_height and is clear of the ground at the end of holding.
5. Does it look like a grasp: ``grasped``: the thumb and at least two opposing fingers touch the object
   when the grasp closes and still do at the end of holding.

``passed``: grasped, no pass-through and the thresholds of ``THRESHOLDS`` (aim error < 2°, penetration
< 1 mm, drift < 2 mm; penetration as DexGraspNet's 1 mm).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import aim, fingers
from .kinematics import FINGER_Q0, FLEXION_JOINTS
from .model import Model
from .names import FINGERS, HAND_PARTICLES, OBJECT_INDEX, PHASES
from .state import LIFT, RELEASE, State

THRESHOLDS: dict[str, float] = {"aim_error_deg": 2.0, "max_penetration": 0.001, "drift": 0.002}

# Hand particle columns of each finger.
_FINGER_COLS = [np.array([i for i, n in enumerate(HAND_PARTICLES) if n.startswith(f + "_")]) for f in FINGERS]


def finger_contacts(collided: np.ndarray) -> np.ndarray:
    """``(B, 16)`` contact flags -> ``(B, 5)`` finger has a phalanx in contact (names.FINGERS order)."""
    return np.stack([collided[:, cols].any(axis=1) for cols in _FINGER_COLS], axis=1)


def _thumb_and_two(fc: np.ndarray) -> np.ndarray:
    return fc[:, 0] & (fc[:, 1:].sum(axis=1) >= 2)


def _opt(x: float) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


@dataclass(frozen=True)
class Metrics:
    """The evaluation of one scenario. Lengths in m, speeds in m/s, times in s; None = did not happen."""

    scenario: str
    aim_error_deg: float | None
    palm_speed_after_contact: float | None
    max_penetration: float
    fingers_in_contact: tuple[str, ...]
    joints_at_limit: tuple[str, ...]
    pass_through: bool
    drift: float | None
    object_rise: float | None
    palm_rise: float | None
    lifted: bool
    grasped: bool
    contact_time: float | None
    close_time: float | None
    release_time: float | None
    final_phase: str

    @property
    def fingers_in_contact_count(self) -> int:
        return len(self.fingers_in_contact)

    @property
    def checks(self) -> dict[str, bool]:
        """Each pass criterion and whether it holds."""
        return {
            "aim_error_deg": self.aim_error_deg is not None
            and self.aim_error_deg < THRESHOLDS["aim_error_deg"],
            "max_penetration": self.max_penetration < THRESHOLDS["max_penetration"],
            "drift": self.drift is not None and self.drift < THRESHOLDS["drift"],
            "grasped": self.grasped,
            "no_pass_through": not self.pass_through,
        }

    @property
    def passed(self) -> bool:
        return all(self.checks.values())

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly: tuples become lists, missing values None."""
        return {
            "scenario": self.scenario,
            "aim_error_deg": self.aim_error_deg,
            "palm_speed_after_contact": self.palm_speed_after_contact,
            "max_penetration": self.max_penetration,
            "fingers_in_contact": list(self.fingers_in_contact),
            "fingers_in_contact_count": self.fingers_in_contact_count,
            "joints_at_limit": list(self.joints_at_limit),
            "pass_through": self.pass_through,
            "drift": self.drift,
            "object_rise": self.object_rise,
            "palm_rise": self.palm_rise,
            "lifted": self.lifted,
            "grasped": self.grasped,
            "contact_time": self.contact_time,
            "close_time": self.close_time,
            "release_time": self.release_time,
            "final_phase": self.final_phase,
            "passed": self.passed,
        }

    def table(self) -> str:
        """A text table of this scenario's evaluation, with the pass thresholds."""
        checks = self.checks

        def mark(key: str) -> str:
            return "ok" if checks[key] else "FAIL"

        def num(x: float | None, scale: float = 1.0, fmt: str = ".3f") -> str:
            return "—" if x is None else format(x * scale, fmt)

        rows = [
            (
                "1 aim error at palm contact",
                f"{num(self.aim_error_deg, fmt='.2f')} °",
                f"< 2 °  {mark('aim_error_deg')}",
            ),
            ("2 palm speed after contact", f"{num(self.palm_speed_after_contact, fmt='.4f')} m/s", ""),
            (
                "  max penetration",
                f"{num(self.max_penetration, 1000)} mm",
                f"< 1 mm  {mark('max_penetration')}",
            ),
            (
                "3 fingers in contact",
                f"{self.fingers_in_contact_count}: {', '.join(self.fingers_in_contact) or '—'}",
                "",
            ),
            ("  joints at their limit", ", ".join(self.joints_at_limit) or "—", ""),
            ("  pass-through", "yes" if self.pass_through else "no", mark("no_pass_through")),
            ("4 drift (object vs palm)", f"{num(self.drift, 1000)} mm", f"< 2 mm  {mark('drift')}"),
            (
                "  object rise / palm rise",
                f"{num(self.object_rise, 1000, '.1f')} / {num(self.palm_rise, 1000, '.1f')} mm",
                "",
            ),
            ("  lifted", "yes" if self.lifted else "no", ""),
            ("5 grasped (thumb + 2 fingers)", "yes" if self.grasped else "no", mark("grasped")),
            ("  final phase", self.final_phase, ""),
            ("passed", "yes" if self.passed else "no", ""),
        ]
        w0 = max(len(r[0]) for r in rows)
        # A long value (a list of joints) runs past the threshold column instead of widening it.
        w1 = max(len(r[1]) for r in rows if r[2]) if any(r[2] for r in rows) else 0
        return "\n".join(f"{a:<{w0}}  {b:<{w1}}  {c}".rstrip() for a, b, c in rows)


def metrics_table(metrics: Sequence[Metrics]) -> str:
    """One row per scenario (for sweeps): the key numbers and pass/fail."""
    head = ("scenario", "aim°", "pen mm", "fingers", "drift mm", "obj rise mm", "lifted", "grasped", "passed")
    rows = [head]
    for m in metrics:
        rows.append(
            (
                m.scenario,
                "—" if m.aim_error_deg is None else f"{m.aim_error_deg:.2f}",
                f"{m.max_penetration * 1000:.3f}",
                str(m.fingers_in_contact_count),
                "—" if m.drift is None else f"{m.drift * 1000:.3f}",
                "—" if m.object_rise is None else f"{m.object_rise * 1000:.1f}",
                "yes" if m.lifted else "no",
                "yes" if m.grasped else "no",
                "yes" if m.passed else "no",
            )
        )
    widths = [max(len(r[i]) for r in rows) for i in range(len(head))]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in rows)


class MetricsAccumulator:
    """Online evaluation of a batch: call ``update`` with every state after the first."""

    def __init__(self, model: Model, state: State):
        b = model.batch
        nan3 = np.full((b, 3), np.nan)
        self.max_penetration = np.maximum(-state.gap.min(axis=1), 0.0)
        self.pass_through = (state.gap < -model.radius[:, :OBJECT_INDEX]).any(axis=1)
        self._min_radius = float(model.radius[:, :OBJECT_INDEX].min())
        self.contact_time = np.full(b, np.nan)
        self.aim_error = np.full(b, np.nan)
        self.speed_after = np.full(b, np.nan)
        self._want_contact = ~state.collided[:, 0]
        self._want_speed = np.zeros(b, dtype=bool)
        self._any_want_contact = bool(self._want_contact.any())  # Python flags: no array test per step
        self._any_want_speed = False
        self.close_time = np.full(b, np.nan)
        self.close_rel = nan3.copy()
        self.close_y = np.full((b, 2), np.nan)  # palm, object
        self.close_fingers = np.zeros((b, len(FINGERS)), dtype=bool)
        self.close_limits = np.zeros((b, len(FLEXION_JOINTS)), dtype=bool)
        self.release_time = np.full(b, np.nan)
        self.hold_rel = nan3.copy()
        self.hold_y = np.full((b, 2), np.nan)
        self.hold_fingers = np.zeros((b, len(FINGERS)), dtype=bool)
        self._prev = state
        if state.collided[:, 0].any():  # touching at t = 0
            self._contact(model, state, state.collided[:, 0])

    def _contact(self, model: Model, state: State, new: np.ndarray) -> None:
        err = np.degrees(aim.aim_error(state.rot, state.pos[:, 0], state.pos[:, OBJECT_INDEX]))
        self.aim_error = np.where(new, err, self.aim_error)
        self.contact_time = np.where(new, state.t, self.contact_time)
        self._want_contact &= ~new
        self._want_speed |= new
        self._any_want_contact = bool(self._want_contact.any())
        self._any_want_speed = bool(self._want_speed.any())

    def _snapshot(self, state: State, mask: np.ndarray, rel: np.ndarray, y: np.ndarray, fc=None) -> None:
        rel[mask] = (state.pos[:, OBJECT_INDEX] - state.pos[:, 0])[mask]
        y[mask] = np.stack([state.pos[:, 0, 1], state.pos[:, OBJECT_INDEX, 1]], axis=1)[mask]
        if fc is not None:
            fc[mask] = finger_contacts(state.collided)[mask]

    def update(self, model: Model, state: State) -> None:
        """Fold in one new state (cheap: a few array operations unless an event happens)."""
        depth = np.negative(state.gap.min(axis=1))
        np.maximum(self.max_penetration, depth, out=self.max_penetration)
        if depth.max() > self._min_radius:
            self.pass_through |= (state.gap < -model.radius[:, :OBJECT_INDEX]).any(axis=1)
        if self._any_want_speed:
            speed = np.sqrt((state.vel[:, 0] ** 2).sum(axis=1))
            self.speed_after = np.where(self._want_speed, speed, self.speed_after)
            self._want_speed[:] = False
            self._any_want_speed = False
        if self._any_want_contact:
            new = self._want_contact & state.collided[:, 0]
            if new.any():
                self._contact(model, state, new)
        prev = self._prev
        if state.phase.tobytes() != prev.phase.tobytes():  # a phase changed (cheaper than an array test)
            closed = (state.phase >= LIFT) & (state.phase != RELEASE) & (prev.phase < LIFT)
            if closed.any():
                self.close_time[closed] = state.t[closed]
                self._snapshot(state, closed, self.close_rel, self.close_y, self.close_fingers)
                self.close_limits[closed] = fingers.at_limit(model, state.q[:, FINGER_Q0:])[closed]
            released = (state.phase == RELEASE) & (prev.phase != RELEASE)
            if released.any():
                self.release_time[released] = state.t[released]
                self._snapshot(prev, released, self.hold_rel, self.hold_y, self.hold_fingers)
        self._prev = state

    def finish(self, model: Model, state: State) -> list[Metrics]:
        """The metrics of each scenario, given the last state."""
        end = np.isnan(self.release_time)
        self._snapshot(state, end, self.hold_rel, self.hold_y, self.hold_fingers)
        drift = np.sqrt(((self.hold_rel - self.close_rel) ** 2).sum(axis=1))
        rise = self.hold_y - self.close_y
        clear = self.hold_y[:, 1] - model.object_radius > 0.0
        lifted = (rise[:, 1] >= 0.5 * model.lift_height) & clear
        grasped = _thumb_and_two(self.close_fingers) & _thumb_and_two(self.hold_fingers)
        out = []
        for b in range(model.batch):
            closed = not math.isnan(self.close_time[b])
            out.append(
                Metrics(
                    scenario=model.names[b],
                    aim_error_deg=_opt(self.aim_error[b]),
                    palm_speed_after_contact=_opt(self.speed_after[b]),
                    max_penetration=float(self.max_penetration[b]) + 0.0,
                    fingers_in_contact=tuple(
                        f for f, c in zip(FINGERS, self.close_fingers[b], strict=True) if c
                    ),
                    joints_at_limit=tuple(
                        j for j, c in zip(FLEXION_JOINTS, self.close_limits[b], strict=True) if c
                    ),
                    pass_through=bool(self.pass_through[b]),
                    drift=_opt(drift[b]) if closed else None,
                    object_rise=_opt(rise[b, 1]) if closed else None,
                    palm_rise=_opt(rise[b, 0]) if closed else None,
                    lifted=bool(lifted[b]) and closed,
                    grasped=bool(grasped[b]) and closed,
                    contact_time=_opt(self.contact_time[b]),
                    close_time=_opt(self.close_time[b]),
                    release_time=_opt(self.release_time[b]),
                    final_phase=PHASES[int(state.phase[b])],
                )
            )
        return out
