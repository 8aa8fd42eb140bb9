"""The joint map: the 25 joint angles of the simulated hand <-> servo ticks, and the ONE place limits are
enforced. Nothing reaches a bus that has not gone through ``JointMap.limit`` (or ``start_ramp``).

The map (see ``bridge.handfile`` for the file format), per servo i over the 25 joints j::

    servo_angle_i = Σ_j A[i, j] · q_j + offset_i                      (rad)
    ticks_i       = zero_i + direction_i · servo_angle_i / rad_per_tick_i

The offset is applied in servo-angle space *before* the direction inverts it; the zero tick is added
last. The inverse solves the linear system by least squares over the mapped joints, one coupled group
at a time (``to_joints``). Extra servos (``ServoSpec.role``) are rows like any other for the limits
below -- a follower's row copies joints that others drive, a hold's row is zero and its offset is
its held angle -- but take no part in the inverse: the joints are read from the servos that drive.

``limit(q, previous, dt)`` turns any target into goals that are safe to write, in this order:

1. non-finite targets (NaN, ±inf) of a mapped joint: every servo whose row uses that joint holds its
   previous goal (event ``nonfinite``);
2. joint space: each mapped joint is clamped to its [lo, hi] (event ``joint``);
3. map to ticks, then servo space: each servo's ticks are clamped to its calibrated [min, max] (event
   ``servo``) — the final guard, which also covers coupled maps where a box of joint limits maps
   outside a servo's range; then rounded to an integer inside [min, max];
4. speed: the change from the previous goal is limited to ``max_step(dt)`` ticks (event ``speed``).

A previous goal outside [min, max] (only a caller's bug can produce one; ``start_ramp`` refuses a
present pose far outside) is first clamped into the range (event ``previous``): the position limits
win over the speed limit. So for every servo, whatever ``q`` is: ``min <= goal <= max``, and when the
previous goal was inside the range, ``|goal - previous| <= max_step(dt)``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np

from sim.names import JOINT_INDEX, JOINTS

from .errors import SafetyError
from .handfile import Hand, ServoSpec

LimitKind = Literal["nonfinite", "joint", "servo", "speed", "previous"]
_WHAT = {
    "nonfinite": "non-finite target, holding the previous goal",
    "joint": "joint limit",
    "servo": "servo tick limit",
    "speed": "speed limit",
    "previous": "previous goal outside the tick limits",
}


@dataclass(frozen=True)
class LimitEvent:
    """One clamp: which servos and joints, the value asked for and the value applied.

    ``unit`` is ``rad`` for joint events (asked/applied are joint angles) and ``ticks`` otherwise.
    """

    kind: LimitKind
    servo_ids: tuple[int, ...]
    joints: tuple[str, ...]
    asked: float
    applied: float
    unit: str

    def __str__(self) -> str:
        ids = ", ".join(map(str, self.servo_ids))
        noun = "servo" if len(self.servo_ids) == 1 else "servos"
        return (
            f"{noun} {ids} ({'+'.join(self.joints)}): {_WHAT[self.kind]}: "
            f"asked {self.asked:.6g} {self.unit}, applied {self.applied:.6g} {self.unit}"
        )


class Limited(NamedTuple):
    """What ``limit`` returns: goal ticks per servo ID, and every clamp applied on the way."""

    goals: dict[int, int]
    events: list[LimitEvent]


@dataclass(frozen=True)
class _Group:
    """Servos coupled through shared joints, and those joints (indices into JOINTS)."""

    rows: np.ndarray  # (k,) servo indices
    cols: np.ndarray  # (m,) joint indices
    pinv: np.ndarray  # (m, k) pseudo-inverse of A[rows][:, cols]


class JointMap:
    """The linear map of one hand, as arrays. Servos are in the hand file's order (``ids``).

    Attributes (n = number of servos, J = 25 joints):
        A: (n, J) ratios; offset: (n,) rad; direction: (n,) ±1; zero: (n,) ticks;
        rad_per_tick: (n,) rad; tick_min, tick_max: (n,) int ticks; speed: (n,) rad/s at the shaft;
        joint_lo, joint_hi: (J,) rad (-inf/inf for unmapped joints); mapped: (J,) bool.
    """

    def __init__(self, hand: Hand):
        self.hand = hand
        servos = hand.servos
        n, nj = len(servos), len(JOINTS)
        self.ids: tuple[int, ...] = tuple(s.id for s in servos)
        self.index: dict[int, int] = {sid: i for i, sid in enumerate(self.ids)}
        self.A = np.zeros((n, nj))
        for i, s in enumerate(servos):
            for j, r in s.joints.items():
                self.A[i, JOINT_INDEX[j]] = r
        # a hold servo's angle is its ``hold`` plus its offset (its row is all zero)
        self.offset = np.array([s.offset + s.hold for s in servos], dtype=float)
        self.direction = np.array([s.calibration.direction for s in servos], dtype=float)
        self.zero = np.array([s.calibration.zero for s in servos], dtype=float)
        self.rad_per_tick = np.array([s.model.rad_per_tick for s in servos], dtype=float)
        self.tick_min = np.array([s.calibration.min for s in servos], dtype=np.int64)
        self.tick_max = np.array([s.calibration.max for s in servos], dtype=np.int64)
        self.speed = np.array([s.speed_limit for s in servos], dtype=float)
        self.mapped = (self.A != 0).any(axis=0)
        self._all_mapped = bool(self.mapped.all())
        self.joint_lo = np.full(nj, -np.inf)
        self.joint_hi = np.full(nj, np.inf)
        for j, (lo, hi) in hand.joint_limits.items():
            self.joint_lo[JOINT_INDEX[j]] = lo
            self.joint_hi[JOINT_INDEX[j]] = hi
        self._uses = self.A != 0  # (n, J): servo i's row uses joint j
        # (n,): the rows of the inverse; followers and holds are left out of it (``to_joints``)
        self._drives = np.array([s.drives for s in servos], dtype=bool)
        self._joint_names = [tuple(j for j in JOINTS if j in s.joints) for s in servos]
        self.groups = self._groups()
        # The inverse as matrices (see ``to_joints_array``): P (J, n) holds each group's pseudo-inverse
        # at (its joints, its servos); _servo_cols (n, J): the joints of servo i's group.
        self._pinv = np.zeros((nj, n))
        self._servo_cols = np.zeros((n, nj), dtype=bool)
        for g in self.groups:
            self._pinv[np.ix_(g.cols, g.rows)] = g.pinv
            self._servo_cols[np.ix_(g.rows, g.cols)] = True
        self._tick_scale = self.direction * self.rad_per_tick  # ticks -> servo angle, per tick
        self._tick_lo, self._tick_hi = self.tick_min.astype(float), self.tick_max.astype(float)
        self._steps: tuple[float, np.ndarray] | None = None  # (dt, max step) of the last ``limit``

    def _groups(self) -> tuple[_Group, ...]:
        """Coupled groups of the servos that drive (followers and holds are in none)."""
        seen = ~self._drives
        uses = self._uses & self._drives[:, None]
        groups = []
        for start in range(len(self.ids)):
            if seen[start]:
                continue
            rows = {start}
            frontier = [start]
            while frontier:  # grow through shared joints
                i = frontier.pop()
                for k in np.flatnonzero((uses[:, uses[i]]).any(axis=1)):
                    if int(k) not in rows:
                        rows.add(int(k))
                        frontier.append(int(k))
            r = np.array(sorted(rows))
            seen[r] = True
            c = np.flatnonzero(uses[r].any(axis=0))
            groups.append(_Group(r, c, np.linalg.pinv(self.A[np.ix_(r, c)])))
        return tuple(groups)

    @property
    def servos(self) -> tuple[ServoSpec, ...]:
        return self.hand.servos

    def describe(self, servo_id: int) -> str:
        """``servo 3 (index_proximal_x)`` for messages."""
        return self.hand.servo(servo_id).describe()

    # -- the pure map (no limits: never send these to a bus) ------------------------------------
    def servo_angles(self, q: np.ndarray) -> np.ndarray:
        """Joint angles q (..., 25) rad -> servo angles (..., n) rad. No limits applied.

        Only mapped joints take part, so NaN in an unmapped joint (as ``to_joints`` gives) is harmless."""
        q = np.asarray(q, dtype=float)
        if q.shape[-1:] != (len(JOINTS),):
            raise ValueError(f"q must have {len(JOINTS)} joint angles on its last axis, got shape {q.shape}")
        return q[..., self.mapped] @ self.A[:, self.mapped].T + self.offset

    def angles_to_ticks(self, angles: np.ndarray) -> np.ndarray:
        """Servo angles (..., n) rad -> ticks (..., n) as floats (not rounded, not limited)."""
        return self.zero + self.direction * np.asarray(angles, dtype=float) / self.rad_per_tick

    def ticks_to_angles(self, ticks: np.ndarray) -> np.ndarray:
        """Ticks (..., n) -> servo angles (..., n) rad (direction is ±1, so it is its own inverse)."""
        return self.direction * (np.asarray(ticks, dtype=float) - self.zero) * self.rad_per_tick

    def ticks_float(self, q: np.ndarray) -> np.ndarray:
        """Joint angles (..., 25) rad -> ticks (..., n) floats. No limits applied."""
        return self.angles_to_ticks(self.servo_angles(q))

    def to_ticks(self, q: np.ndarray) -> dict[int, int]:
        """Joint angles (25,) rad -> {servo ID: rounded ticks}. NO limits applied: for checks and
        round-trips only; what goes to a bus comes from ``limit``."""
        t = self.ticks_float(q)
        if t.shape != (len(self.ids),) or not np.all(np.isfinite(t)):
            raise ValueError(
                "to_ticks needs q of shape (25,) with finite mapped joints; use limit() for targets"
            )
        return {sid: int(np.rint(t[i])) for i, sid in enumerate(self.ids)}

    def to_joints(self, ticks: Mapping[int, float], default: np.ndarray | None = None) -> np.ndarray:
        """{servo ID: ticks} -> joint angles (25,) rad.

        Each coupled group is solved by least squares: the q closest to ``default`` (zeros when None)
        whose servo angles equal the ones given — exact for one servo per joint and differential pairs,
        the minimum-change solution for a tendon (one servo, several joints). A group with a servo missing
        from ``ticks`` (or a non-finite value) gets NaN. Unmapped joints are ``default`` or NaN.
        """
        t = np.array([float(ticks.get(sid, np.nan)) for sid in self.ids])
        return self.to_joints_array(t, default)

    def to_joints_array(self, ticks: np.ndarray, default: np.ndarray | None = None) -> np.ndarray:
        """``to_joints`` of ticks (n,) in ``ids`` order (NaN: no value for that servo), without the
        per-servo dict: the groups' least-squares solutions at once, ``q = d + P (s - A d)`` over the
        mapped joints with ``d`` the default (NaN -> 0) and P the groups' pseudo-inverses side by side
        (a group's joints depend only on its own servos, so the blocks never mix)."""
        q = np.full(len(JOINTS), np.nan) if default is None else np.array(default, dtype=float, copy=True)
        if q.shape != (len(JOINTS),):
            raise ValueError(f"default must have shape ({len(JOINTS)},), got {q.shape}")
        if default is None:
            base = np.zeros(len(JOINTS))
        else:
            base = q if np.isfinite(q).all() else np.nan_to_num(q)  # (q is only read from here on)
        s = (np.asarray(ticks, dtype=float) - self.zero) * self._tick_scale - self.offset
        finite = np.isfinite(s)
        if finite.all():
            solved = base + self._pinv @ (s - self.A @ base)
            if self._all_mapped:  # every joint mapped: the solution is the pose
                return solved
            q[self.mapped] = solved[self.mapped]
            return q
        solved = base + self._pinv @ (np.where(finite, s, 0.0) - self.A @ base)
        q[self.mapped] = solved[self.mapped]
        q[self._servo_cols[~finite].any(axis=0)] = np.nan
        return q

    # -- limits ---------------------------------------------------------------------------------
    def max_step(self, dt: float) -> dict[int, int]:
        """Largest change of goal per cycle (ticks) for each servo: floor(speed·dt/rad_per_tick), >= 1."""
        return dict(zip(self.ids, self._step(dt, self.speed).tolist(), strict=True))

    def _step(self, dt: float, speed: np.ndarray) -> np.ndarray:
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a finite number > 0 (s), got {dt!r}")
        return np.maximum(1, np.floor(speed * dt / self.rad_per_tick + 1e-9)).astype(np.int64)

    def _previous(self, previous: Mapping[int, int] | np.ndarray, events: list[LimitEvent]) -> np.ndarray:
        if isinstance(previous, np.ndarray):  # in ``ids`` order: checked as the dict's values are
            if previous.shape != (len(self.ids),):
                raise ValueError(f"previous goals must have shape ({len(self.ids)},), got {previous.shape}")
            if (
                previous.dtype.kind in "iu"
                and not ((previous < self.tick_min) | (previous > self.tick_max)).any()
            ):
                return previous.astype(np.int64)
            previous = dict(zip(self.ids, previous.tolist(), strict=True))
        missing = [sid for sid in self.ids if sid not in previous]
        if missing:
            raise ValueError(f"no previous goal for servo(s) {', '.join(map(str, missing))}")
        values = [previous[sid] for sid in self.ids]
        if all(type(v) is int for v in values):  # the drive's own goals: checked at once
            try:
                prev = np.array(values, dtype=np.int64)
            except OverflowError:  # beyond int64: the careful path below clamps it
                pass
            else:
                if not ((prev < self.tick_min) | (prev > self.tick_max)).any():
                    return prev
        prev = np.empty(len(self.ids), dtype=np.int64)
        for i, sid in enumerate(self.ids):
            v = previous[sid]
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
                if isinstance(v, (float, np.floating)) and math.isfinite(v) and float(v).is_integer():
                    v = int(v)
                else:
                    raise ValueError(
                        f"previous goal of {self.describe(sid)} must be integer ticks, got {v!r}"
                    )
            lo, hi = int(self.tick_min[i]), int(self.tick_max[i])
            if not lo <= v <= hi:
                c = min(max(int(v), lo), hi)
                events.append(
                    LimitEvent("previous", (sid,), self._joint_names[i], float(v), float(c), "ticks")
                )
                v = c
            prev[i] = int(v)
        return prev

    def _targets(self, q: np.ndarray, hold: np.ndarray | None, events: list[LimitEvent]) -> np.ndarray:
        """Position limits only: non-finite, joint clamp, map, tick clamp, round. Returns (n,) int ticks."""
        q = np.asarray(q, dtype=float)
        if q.shape != (len(JOINTS),):
            raise ValueError(
                f"q must have shape ({len(JOINTS)},) (rad, in sim.names.JOINTS order), got {q.shape}"
            )
        finite = np.isfinite(q)
        if finite.all():  # the usual target: no row to hold (the same steps as below, fewer of them)
            bad_rows = None
            qc = q
            over = self.mapped & ((q < self.joint_lo) | (q > self.joint_hi))
        else:
            bad_rows = self._uses[:, ~finite].any(axis=1)
            qc = np.where(finite, q, 0.0)
            over = self.mapped & finite & ((qc < self.joint_lo) | (qc > self.joint_hi))
        # np.clip's arithmetic (max, then min), without its overhead
        clamped = np.minimum(np.maximum(qc, self.joint_lo), self.joint_hi)
        for j in np.flatnonzero(over) if over.any() else ():
            rows = self._uses[:, j] if bad_rows is None else self._uses[:, j] & ~bad_rows
            ids = tuple(self.ids[i] for i in np.flatnonzero(rows))
            if ids:
                events.append(LimitEvent("joint", ids, (JOINTS[j],), float(qc[j]), float(clamped[j]), "rad"))
        t = self.angles_to_ticks(clamped @ self.A.T + self.offset)
        tc = np.minimum(np.maximum(t, self._tick_lo), self._tick_hi)
        target = np.minimum(np.maximum(np.rint(tc), self._tick_lo), self._tick_hi).astype(np.int64)
        clamped_rows = t != tc
        if bad_rows is None:
            for i in np.flatnonzero(clamped_rows) if clamped_rows.any() else ():
                events.append(
                    LimitEvent(
                        "servo", (self.ids[i],), self._joint_names[i], float(t[i]), float(tc[i]), "ticks"
                    )
                )
            return target
        for i in np.flatnonzero(bad_rows):
            sid = self.ids[i]
            names = tuple(JOINTS[j] for j in np.flatnonzero(self._uses[i] & ~finite))
            if hold is None:
                raise SafetyError(
                    f"{self.describe(sid)}: non-finite target for {', '.join(names)} and no goal to hold"
                )
            events.append(LimitEvent("nonfinite", (sid,), names, math.nan, float(hold[i]), "ticks"))
            target[i] = hold[i]
        for i in np.flatnonzero(~bad_rows & clamped_rows):
            events.append(
                LimitEvent("servo", (self.ids[i],), self._joint_names[i], float(t[i]), float(tc[i]), "ticks")
            )
        return target

    def clamp(self, q: np.ndarray, hold: Mapping[int, int] | None = None) -> Limited:
        """Position limits only (joint space, then servo space), no speed limit: for a first target that
        ``start_ramp`` will approach slowly. Non-finite targets hold ``hold[id]``; with no ``hold`` they
        raise SafetyError naming the servo and joint."""
        events: list[LimitEvent] = []
        held = None if hold is None else self._previous(hold, events)
        target = self._targets(q, held, events)
        return Limited(dict(zip(self.ids, target.tolist(), strict=True)), events)

    def limit(self, q: np.ndarray, previous: Mapping[int, int] | np.ndarray, dt: float) -> Limited:
        """The safe command: joint targets q (25,) rad -> goal ticks for every servo, within the joint
        limits, the tick limits and the speed limit (``max_step(dt)`` ticks from ``previous``).

        ``previous``: the last goal written, {servo ID: ticks}, for every servo (or an integer array
        of them in ``ids`` order). ``dt``: the cycle period (s). Never raises for a bad ``q`` value
        (NaN, inf, huge): it clamps and reports.
        """
        events: list[LimitEvent] = []
        prev = self._previous(previous, events)
        target = self._targets(q, prev, events)
        if self._steps is None or self._steps[0] != dt or type(dt) is not float:
            step = self._step(dt, self.speed)
            self._steps = (dt, step) if type(dt) is float else None
        else:
            step = self._steps[1]
        goal = prev + np.minimum(np.maximum(target - prev, -step), step)
        speed = goal != target
        for i in np.flatnonzero(speed) if speed.any() else ():
            events.append(
                LimitEvent(
                    "speed", (self.ids[i],), self._joint_names[i], float(target[i]), float(goal[i]), "ticks"
                )
            )
        return Limited(dict(zip(self.ids, goal.tolist(), strict=True)), events)

    def start_ramp(
        self,
        present: Mapping[int, int],
        first_goal: Mapping[int, int],
        dt: float,
        *,
        speed_fraction: float = 0.25,
        tolerance: Mapping[int, int] | int | None = None,
    ) -> list[dict[int, int]]:
        """The slow move from the present pose to the first goal, so enabling torque never jumps.

        Returns goals for consecutive cycles: element 0 is the present pose (write it before torque on),
        the last is ``first_goal``; all servos arrive together, each step at most
        ``speed_fraction · max_step(dt)`` (at least 1 tick), every goal within [min, max].

        A present position outside [min, max] by at most ``tolerance`` ticks (default: one full-speed
        step, ``max_step(dt)``) is taken as the nearest limit; further out raises SafetyError naming the
        servo, joint, position and limit (fix the calibration or move the finger by hand). A first goal
        outside the limits, or a missing servo, raises SafetyError too.
        """
        if not (math.isfinite(speed_fraction) and 0 < speed_fraction <= 1):
            raise ValueError(f"speed_fraction must be in (0, 1], got {speed_fraction!r}")
        full = self._step(dt, self.speed)
        ramp_step = np.maximum(1, np.floor(full * speed_fraction)).astype(np.int64)
        if tolerance is None:
            tol = full
        elif isinstance(tolerance, Mapping):
            tol = np.array([int(tolerance.get(sid, 0)) for sid in self.ids], dtype=np.int64)
        else:
            tol = np.full(len(self.ids), int(tolerance), dtype=np.int64)
        problems = []
        start = np.empty(len(self.ids), dtype=np.int64)
        goal = np.empty(len(self.ids), dtype=np.int64)
        for i, sid in enumerate(self.ids):
            lo, hi = int(self.tick_min[i]), int(self.tick_max[i])
            p, g = present.get(sid), first_goal.get(sid)
            if p is None or g is None:
                what = "present position" if p is None else "first goal"
                problems.append(f"{self.describe(sid)}: no {what}")
                continue
            if not _is_tick(p):
                problems.append(f"{self.describe(sid)}: present position {p!r} is not an integer tick")
                continue
            if not _is_tick(g) or not lo <= g <= hi:
                problems.append(
                    f"{self.describe(sid)}: first goal {g!r} is outside its tick limits [{lo}, {hi}]"
                )
                continue
            p = int(p)
            if p < lo - tol[i] or p > hi + tol[i]:
                limit = lo if p < lo else hi
                problems.append(
                    f"{self.describe(sid)}: present position {p} ticks is outside its tick limits "
                    f"[{lo}, {hi}] by {abs(p - limit)} ticks (tolerance {int(tol[i])}); "
                    "move it into range or recalibrate"
                )
                continue
            start[i] = min(max(p, lo), hi)
            goal[i] = int(g)
        if problems:
            raise SafetyError("cannot start: " + "; ".join(problems))
        d = goal - start
        n = int(np.max(-(-np.abs(d) // ramp_step))) if len(d) else 0
        out = [dict(zip(self.ids, start.tolist(), strict=True))]
        for k in range(1, n + 1):
            # round(start + d·k/n) in exact integer arithmetic (floor(x + 1/2))
            pose = start + (2 * d * k + n) // (2 * n)
            out.append(dict(zip(self.ids, pose.tolist(), strict=True)))
        return out

    # -- checks ---------------------------------------------------------------------------------
    def joint_box_ticks(self) -> tuple[np.ndarray, np.ndarray]:
        """The tick interval (lo, hi), each (n,) float, that each servo needs to cover the whole box of
        its joints' limits (interval arithmetic; exact for a linear map over a box)."""
        lo = np.where(self._uses, self.joint_lo, 0.0)
        hi = np.where(self._uses, self.joint_hi, 0.0)
        a_lo = self.offset + np.minimum(self.A * lo, self.A * hi).sum(axis=1)
        a_hi = self.offset + np.maximum(self.A * lo, self.A * hi).sum(axis=1)
        t1, t2 = self.angles_to_ticks(a_lo), self.angles_to_ticks(a_hi)
        return np.minimum(t1, t2), np.maximum(t1, t2)

    def coverage_problems(self) -> list[str]:
        """Servos whose tick limits do not cover their joints' limits (the tick clamp would then cut
        joint motion short). Empty when the file is consistent. One message per servo."""
        need_lo, need_hi = self.joint_box_ticks()
        out = []
        for i, sid in enumerate(self.ids):
            lo, hi = int(self.tick_min[i]), int(self.tick_max[i])
            if need_lo[i] < lo - 0.5 or need_hi[i] > hi + 0.5:
                out.append(
                    f"{self.describe(sid)}: joint limits need ticks [{need_lo[i]:.0f}, {need_hi[i]:.0f}] "
                    f"but the calibration allows [{lo}, {hi}]"
                )
        return out


def _is_tick(v: object) -> bool:
    if isinstance(v, bool):
        return False
    if isinstance(v, (int, np.integer)):
        return True
    return isinstance(v, (float, np.floating)) and math.isfinite(v) and float(v).is_integer()
