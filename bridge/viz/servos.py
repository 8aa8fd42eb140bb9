"""A drive log's servo columns as a plot shows them: per servo (by its hand-file name), what was
commanded and what was read back, in joint angles through the hand's own joint map and calibration
(``bridge.jointmap``), the load, the stale reads and the events that name it. Pure numpy.

The hand is the one the run used: the hand file's text kept in the log's sidecar (so a hand file
edited or recalibrated since does not change what an old log says).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from sim.infra.csvlog import CsvLog, sidecar_path
from sim.infra.errors import ConfigError
from sim.names import JOINT_INDEX

from ..handfile import Hand, parse_hand
from ..jointmap import JointMap

_NAMES_SERVO = re.compile(r"\bservos? (\d+)\b")


@dataclass(frozen=True)
class ServoTrace:
    """One servo over the N rows of a drive log.

    ``joints``: the joints its row of the map moves (k of them); ``target`` (N, k) the commanded joint
    angles the source asked for (``q.<joint>``), ``commanded`` (N, k) the goal ticks written, and
    ``read`` (N, k) the ticks read back, both turned into joint angles by the joint map (NaN where the
    read failed); ``goal``/``pos`` (N,) ticks; ``load`` (N,) model units; ``stale`` (N,) bool, no fresh
    read that cycle; ``events`` the rows whose event names this servo (or no servo: the whole hand)."""

    id: int
    label: str
    describe: str
    joints: tuple[str, ...]
    target: np.ndarray
    commanded: np.ndarray
    read: np.ndarray
    goal: np.ndarray
    pos: np.ndarray
    load: np.ndarray
    stale: np.ndarray
    events: tuple[tuple[int, str], ...]


def log_hand(log: CsvLog) -> Hand:
    """The hand a drive log was made with, from its sidecar (``meta["hand"]["text"]``)."""
    hand = log.meta.get("hand")
    if not isinstance(hand, dict) or not isinstance(hand.get("text"), str):
        raise ConfigError(
            "no hand file in the drive log's sidecar (needed to name the servos)",
            where=str(sidecar_path(log.path)),
        )
    return parse_hand(hand["text"], str(hand.get("path") or "hand file in the sidecar"))


def _ticks(log: CsvLog, prefix: str, ids: tuple[int, ...]) -> np.ndarray:
    names = [f"{prefix}.{sid}" for sid in ids]
    missing = [n for n in names if n not in log.columns]
    if missing:
        raise ConfigError(
            f"missing column {missing[0]}: this log was not made with the hand in its sidecar",
            where=f"{log.path}:1",
        )
    return np.stack([np.array(log.floats(n), dtype=float) for n in names], axis=1)


def _joints_of(jmap: JointMap, ticks: np.ndarray) -> np.ndarray:
    """(N, n) ticks -> (N, 25) joint angles, row by row (NaN where a servo of a group is missing)."""
    out = np.empty((len(ticks), len(JOINT_INDEX)))
    for k, row in enumerate(ticks):
        out[k] = jmap.to_joints(dict(zip(jmap.ids, row.tolist(), strict=True)))
    return out


def servo_traces(log: CsvLog, hand: Hand) -> list[ServoTrace]:
    """Every servo of ``hand``, in hand-file order."""
    jmap = JointMap(hand)
    ids = jmap.ids
    goal, pos, load = (_ticks(log, p, ids) for p in ("goal", "pos", "load"))
    ok = _ticks(log, "ok", ids) > 0.5
    commanded, read = _joints_of(jmap, goal), _joints_of(jmap, pos)
    events = log.column("event") if "event" in log.columns else [""] * len(log.rows)
    by_servo: dict[int | None, list[tuple[int, str]]] = {}
    for row, text in enumerate(events):
        if not text:
            continue
        named = {int(m) for m in _NAMES_SERVO.findall(text)} & set(ids)
        for sid in named or {None}:
            by_servo.setdefault(sid, []).append((row, text))
    everyone = by_servo.get(None, [])
    traces = []
    for i, servo in enumerate(hand.servos):
        joints = tuple(servo.joints)
        cols = [JOINT_INDEX[j] for j in joints]
        target = np.stack(
            [np.array(log.floats(f"q.{j}"), dtype=float) for j in joints] or [np.empty(len(log.rows))],
            axis=1,
        )[:, : len(joints)]  # a hold servo has no joint: an empty (rows, 0) array
        traces.append(
            ServoTrace(
                id=servo.id,
                label=servo.label,
                describe=servo.describe(),
                joints=joints,
                target=target,
                commanded=commanded[:, cols],
                read=read[:, cols],
                goal=goal[:, i],
                pos=pos[:, i],
                load=load[:, i],
                stale=~ok[:, i],
                events=tuple(sorted(everyone + by_servo.get(servo.id, []))),
            )
        )
    return traces
