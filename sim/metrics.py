"""The paper's five evaluation questions, measured per scenario while a batch runs.

The run keeps one accumulator record per scenario (``ACC_DTYPE``: no trajectory, a few numbers):
:func:`start` fills it from the initial state, :func:`update` folds in every step (compiled, inside
the run loop of ``sim.run``), and :func:`finish` turns the records into one :class:`Metrics` each:

1. Does the hand rotate correctly: ``aim_error_deg``, the angle between the palm's forward axis and the
   direction to the object in the first state with the palm in contact (a pinch, ``sim.grasp``: to its
   aim point, in the first state with any hand sphere in contact).
2. Does collision stop the particles: ``palm_speed_after_contact`` (m/s, one step after that state) and
   ``max_penetration`` (m): max over every hand sphere and every state of ``max(0, r_i + r_o − |c_i − c_o|)``.
3. Do the fingers rotate correctly: ``fingers_in_contact`` (fingers with a phalanx within epsilon.finger
   of the object) and ``joints_at_limit`` when the grasp closes; ``pass_through``: any state where a hand
   sphere's centre is inside the object (it is deeper than its own radius).
4. Does the object stay in the hand: ``drift`` (m), how far the object moved relative to the palm from
   the grasp's close (the first state in lift) to the end of holding (the state before release, or the
   last state); ``object_rise`` and ``palm_rise`` (m) over the same span; ``lifted``: the object rose at
   least half of hand.lift_height and is clear of the ground at the end of holding.
5. Does it look like a grasp: ``grasped``: the thumb and at least two opposing fingers (a pinch: one)
   touch the object when the grasp closes and still do at the end of holding.

A run is also watched for leaving physics: ``diverged`` names the step at which the palm or the object
had a non-finite or absurd position or speed (beyond ``DIVERGED_M`` m or ``DIVERGED_M_S`` m/s; the
scenario stops there), and the likely cause; ``left_workspace``: the object went farther than
``WORKSPACE_M`` from where it started.

``expected`` is what the physics says must happen (:func:`expected_outcome`: lifted when the lift
force beats the object's weight by 10 %, stays when it is 10 % below it) and ``outcome`` what did.

``passed``: grasped, no pass-through, not diverged, in the workspace, the outcome as expected, and
the thresholds of ``THRESHOLDS`` (aim error < 2°, penetration < 1 mm, drift < 2 mm; penetration as
DexGraspNet's 1 mm).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import fingers, grasp
from .infra.jit import jit
from .kinematics import FINGER_Q0, FLEXION_JOINTS, SLOT_PARTICLE
from .names import FINGERS, OBJECT_INDEX, PHASES
from .state import LIFT, RELEASE

THRESHOLDS: dict[str, float] = {"aim_error_deg": 2.0, "max_penetration": 0.001, "drift": 0.002}
DIVERGED_M = 1.0e4  # m: a palm or object this far from the origin has left physics
DIVERGED_M_S = 1.0e4  # m/s
WORKSPACE_M = 3.0  # m: an object this far from its start has left any plausible workspace
LIFT_MARGIN = 0.1  # the lift force must beat the object's weight by 10 % to be expected to lift it


def expected_outcome(lift_force: float, weight: float) -> str:
    """What the physics says the grasp must do: "lifted" when the arm's lift force exceeds the
    object's weight (N) by the margin, "stays" when it is below it by the margin, else "either"."""
    if lift_force >= (1.0 + LIFT_MARGIN) * weight:
        return "lifted"
    if lift_force <= (1.0 - LIFT_MARGIN) * weight:
        return "stays"
    return "either"


ACC_DTYPE = np.dtype(
    [
        ("max_penetration", "f8"),
        ("pass_through", "?"),
        ("contact_time", "f8"),
        ("aim_error_deg", "f8"),
        ("speed_after", "f8"),
        ("want_contact", "?"),
        ("want_speed", "?"),
        ("close_time", "f8"),
        ("close_rel", "f8", (3,)),
        ("close_y", "f8", (2,)),  # palm, object
        ("close_fingers", "u1", (5,)),  # 0/1 (numba has no nested bool arrays)
        ("close_limits", "u1", (len(FLEXION_JOINTS),)),
        ("release_time", "f8"),
        ("hold_rel", "f8", (3,)),
        ("hold_y", "f8", (2,)),
        ("hold_fingers", "u1", (5,)),
        ("max_excursion", "f8"),  # m, farthest the object got from its start
        ("diverged_at", "i8"),  # step at which the run left physics (-1: never)
    ],
    align=True,
)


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
    left_workspace: bool = False
    diverged: str | None = None  # why the run stopped early (None: it ran its duration)
    expected: str = "either"  # what the physics says must happen: "lifted", "stays" or "either"
    note: str | None = None  # what a user should know of the outcome ("too heavy for hand.max_force")
    grasp: str = "power"  # the grasp the object got, "power" or "pinch" (sim.grasp)
    pinch_below: float | None = None  # m: the hand pinches objects smaller than this (None: always)

    @property
    def outcome(self) -> str:
        """What happened to the object: "lifted" (with the hand) or "stays" (on the ground, or dropped)."""
        return "lifted" if self.lifted else "stays"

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
            "in_workspace": not self.left_workspace,
            "not_diverged": self.diverged is None,
            "outcome_as_expected": self.expected in ("either", self.outcome),
        }

    @property
    def passed(self) -> bool:
        return all(self.checks.values())

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly: tuples become lists, missing values None."""
        return {
            "scenario": self.scenario,
            "grasp": self.grasp,
            "pinch_below_m": self.pinch_below,
            "aim_error_deg": self.aim_error_deg,
            "palm_speed_after_contact_m_s": self.palm_speed_after_contact,
            "max_penetration_m": self.max_penetration,
            "fingers_in_contact": list(self.fingers_in_contact),
            "fingers_in_contact_count": self.fingers_in_contact_count,
            "joints_at_limit": list(self.joints_at_limit),
            "pass_through": self.pass_through,
            "drift_m": self.drift,
            "object_rise_m": self.object_rise,
            "palm_rise_m": self.palm_rise,
            "lifted": self.lifted,
            "grasped": self.grasped,
            "contact_time_s": self.contact_time,
            "close_time_s": self.close_time,
            "release_time_s": self.release_time,
            "final_phase": self.final_phase,
            "left_workspace": self.left_workspace,
            "diverged": self.diverged,
            "expected": self.expected,
            "outcome": self.outcome,
            "note": self.note,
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
                "  grasp",
                self.grasp
                + ("" if self.pinch_below is None else f" (pinch below {self.pinch_below * 100:.2f} cm)"),
                "",
            ),
            (
                "1 aim error at first contact" if self.grasp == "pinch" else "1 aim error at palm contact",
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
            (
                "  outcome / expected",
                f"{self.outcome} / {self.expected}",
                "ok" if self.checks["outcome_as_expected"] else "FAIL",
            ),
            (
                "5 grasped (thumb + 1 finger, a pinch)"
                if self.grasp == "pinch"
                else "5 grasped (thumb + 2 fingers)",
                "yes" if self.grasped else "no",
                mark("grasped"),
            ),
            ("  final phase", self.final_phase, ""),
            (
                "  object stayed in the workspace",
                "no" if self.left_workspace else "yes",
                mark("in_workspace"),
            ),
            *([("  diverged", self.diverged, "FAIL")] if self.diverged else []),
            *([("  note", self.note, "")] if self.note else []),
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


@jit
def finger_contacts(col, out):
    """Which fingers (names.FINGERS order) have a phalanx in contact, into ``out`` (5,)."""
    for f in range(5):
        out[f] = False
        for k in range(3):
            i = SLOT_PARTICLE[f, k]
            if i >= 0 and col[i]:
                out[f] = True


@jit(inline=True)
def _snapshot(s, b, rel, y):
    for d in range(3):
        rel[d] = s.pos[b, OBJECT_INDEX, d] - s.pos[b, 0, d]
    y[0], y[1] = s.pos[b, 0, 1], s.pos[b, OBJECT_INDEX, 1]


@jit
def _first_contact(p, col):
    """Question 1 is asked in this state (``col``: its contact flags): the palm touches (a pinch: any
    hand sphere does)."""
    return col[OBJECT_INDEX] if p.pinch else col[0]


@jit(inline=True)
def _palm_contact(a, p, s, b):
    a.aim_error_deg = math.degrees(grasp.aim_error(p, s.rot[b], s.pos[b, 0], s.pos[b, OBJECT_INDEX]))
    a.contact_time = s.t[b]
    a.want_contact = False
    a.want_speed = True


@jit(inline=True)
def _depth(a, p, s, b):
    depth = -s.gap[b, 0]
    for i in range(s.gap.shape[1]):
        depth = max(depth, -s.gap[b, i])
        if s.gap[b, i] < -p.radius[i]:
            a.pass_through = True
    a.max_penetration = max(a.max_penetration, depth)


@jit
def start(a, p, s, b):
    """The accumulator ``a`` (an ACC_DTYPE record) of scenario ``b`` from its initial state ``s``."""
    a.max_penetration, a.pass_through, a.max_excursion, a.diverged_at = 0.0, False, 0.0, -1
    a.contact_time, a.aim_error_deg, a.speed_after = np.nan, np.nan, np.nan
    a.close_time, a.release_time = np.nan, np.nan
    a.close_rel[:] = np.nan
    a.close_y[:] = np.nan
    a.hold_rel[:] = np.nan
    a.hold_y[:] = np.nan
    a.close_fingers[:] = 0
    a.close_limits[:] = 0
    a.hold_fingers[:] = 0
    a.want_contact, a.want_speed = True, False
    _depth(a, p, s, b)
    if _first_contact(p, s.collided[b]):  # touching at t = 0
        _palm_contact(a, p, s, b)


@jit(inline=True)
def _left_physics(p, s, b):
    for i in (0, OBJECT_INDEX):
        for d in range(3):
            x, v = s.pos[b, i, d], s.vel[b, i, d]
            if not (abs(x) < DIVERGED_M and abs(v) < DIVERGED_M_S):  # also catches nan
                return True
    return False


@jit(inline=True)
def update(a, p, prev, s, b, k):
    """Fold step ``k`` (state ``prev`` -> ``s``) of scenario ``b`` into its accumulator ``a``. Returns
    False when the run has left physics (``a.diverged_at`` = k): the scenario must stop."""
    if _left_physics(p, s, b):
        a.diverged_at = k
        return False
    _depth(a, p, s, b)
    e = 0.0
    for d in range(3):
        e += (s.pos[b, OBJECT_INDEX, d] - p.object_start[d]) ** 2
    a.max_excursion = max(a.max_excursion, math.sqrt(e))
    if a.want_speed:
        v = s.vel[b, 0]
        a.speed_after = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        a.want_speed = False
    if a.want_contact and _first_contact(p, s.collided[b]):
        _palm_contact(a, p, s, b)
    ph, was = s.phase[b], prev.phase[b]
    if ph >= LIFT and ph != RELEASE and was < LIFT:  # the grasp closed
        a.close_time = s.t[b]
        _snapshot(s, b, a.close_rel, a.close_y)
        finger_contacts(s.collided[b], a.close_fingers)
        fingers.at_limit(p, s.q[b, FINGER_Q0:], a.close_limits)
    if ph == RELEASE and was != RELEASE:  # the end of holding is the state before release
        a.release_time = s.t[b]
        _snapshot(prev, b, a.hold_rel, a.hold_y)
        finger_contacts(prev.collided[b], a.hold_fingers)
    return True


@jit
def _end_of_holding(acc, s):
    for b in range(acc.shape[0]):
        a = acc[b]
        if math.isnan(a.release_time):
            _snapshot(s, b, a.hold_rel, a.hold_y)
            finger_contacts(s.collided[b], a.hold_fingers)


def _thumb_and(fc: np.ndarray, fingers: np.ndarray) -> np.ndarray:
    """The thumb and at least ``fingers`` (B,) opposing fingers touch."""
    return fc[:, 0] & (fc[:, 1:].sum(axis=1) >= fingers)


def _divergence_cause(model, b: int) -> str:
    """The likely cause of scenario ``b`` leaving physics, in a few words a user can act on."""
    p = model.par[b]
    omega_dt = p.dt * math.sqrt(p.spring_k / p.object_mass)
    if p.ground_paper and omega_dt > 1.0:
        limit = 1.0 / math.sqrt(p.spring_k / p.object_mass)
        return (
            f"dt = {p.dt:g} s is too large for the ground spring (k = {p.spring_k:g} N/m on "
            f"{p.object_mass:g} kg needs dt < {limit:.3g} s)"
        )
    if p.lift_force > 1000.0 * 9.8 * (p.object_mass + p.palm_mass):
        return f"hand.lift_force = {p.lift_force:g} N is absurd for the {p.object_mass:g} kg object"
    return f"check dt = {p.dt:g} s and the forces (hand.lift_force = {p.lift_force:g} N)"


def _too_heavy(model, b: int, weight: float) -> str | None:
    """With ``lift_force: auto``: an object the hand holds but the arm cannot lift, said so."""
    p = model.par[b]
    if not p.lift_auto or weight < p.lift_force:
        return None
    return f"too heavy for hand.max_force ({p.lift_force:g} N < its weight {weight:.3g} N)"


def finish(model, acc: np.ndarray, state) -> list[Metrics]:
    """The metrics of each scenario from its accumulator, given the last state."""
    _end_of_holding(acc, state)
    drift = np.sqrt(((acc.hold_rel - acc.close_rel) ** 2).sum(axis=1))
    rise = acc.hold_y - acc.close_y
    clear = acc.hold_y[:, 1] - model.object_radius > 0.0
    lifted = (rise[:, 1] >= 0.5 * model.lift_height) & clear
    opposing = np.where(model.pinch, 1, 2)  # a pinch: the thumb against one fingertip
    grasped = _thumb_and(acc.close_fingers.astype(bool), opposing) & _thumb_and(
        acc.hold_fingers.astype(bool), opposing
    )
    col = {name: acc[name].tolist() for name in ACC_DTYPE.names}  # Python values, read once
    names, dt, phase = model.names, model.dt, state.phase.tolist()
    weight = (-model.object_mass * model.gravity_y).tolist()
    lift_force = model.lift_force.tolist()
    drift, rise_o, rise_p = drift.tolist(), rise[:, 1].tolist(), rise[:, 0].tolist()
    lifted, grasped = lifted.tolist(), grasped.tolist()
    out = []
    for b in range(model.batch):
        closed = not math.isnan(col["close_time"][b])
        diverged = None
        if col["diverged_at"][b] >= 0:
            k = col["diverged_at"][b]
            diverged = f"diverged at step {k} (t = {k * dt[b]:.3f} s): " + _divergence_cause(model, b)
        out.append(
            Metrics(
                scenario=names[b],
                aim_error_deg=_opt(col["aim_error_deg"][b]),
                palm_speed_after_contact=_opt(col["speed_after"][b]),
                max_penetration=col["max_penetration"][b] + 0.0,
                fingers_in_contact=tuple(
                    f for f, c in zip(FINGERS, col["close_fingers"][b], strict=True) if c
                ),
                joints_at_limit=tuple(
                    j for j, c in zip(FLEXION_JOINTS, col["close_limits"][b], strict=True) if c
                ),
                pass_through=col["pass_through"][b],
                drift=_opt(drift[b]) if closed else None,
                object_rise=_opt(rise_o[b]) if closed else None,
                palm_rise=_opt(rise_p[b]) if closed else None,
                lifted=lifted[b] and closed,
                grasped=grasped[b] and closed,
                contact_time=_opt(col["contact_time"][b]),
                close_time=_opt(col["close_time"][b]),
                release_time=_opt(col["release_time"][b]),
                final_phase=PHASES[phase[b]],
                left_workspace=col["max_excursion"][b] > WORKSPACE_M,
                diverged=diverged,
                expected=expected_outcome(lift_force[b], weight[b]),
                note=_too_heavy(model, b, weight[b]) if closed and grasped[b] and not lifted[b] else None,
                grasp=model.grasps[b].kind,
                pinch_below=_opt(model.grasps[b].switch_radius),
            )
        )
    return out
