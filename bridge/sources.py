"""Where joint targets come from: the live simulation, or a log being replayed.

A source hands the drive loop one ``Target`` per cycle (``next()``) until it returns None. Sources are
sampled at the drive loop's rate; ``dt`` is their natural period.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np

from sim.names import JOINT_INDEX, PHASES

from .drivelog import Targets


@dataclass(frozen=True)
class Target:
    """What to command this cycle: ``q`` (25,) rad (m for palm_t*; NaN = no target for that joint)."""

    t: float
    phase: str
    q: np.ndarray


class TargetSource(ABC):
    """A stream of targets at ``dt`` seconds per cycle; ``total`` cycles if known. ``stop_reason``:
    why ``next`` returned None before the source's natural end (a live stream that stalled)."""

    dt: float
    total: int | None
    description: str
    stop_reason: str | None = None

    @abstractmethod
    def next(self) -> Target | None:
        """The next target, or None when the trajectory is over."""

    def check(self) -> str | None:
        """Between targets (the drive loop's start ramp): why the source can no longer go on, or None.
        A live stream that stalls must stop the hand even while it ramps to its first pose."""
        return None

    def sense(self, held: Mapping[str, float], touched: Iterable[int]) -> None:  # noqa: B027 (optional)
        """What the physical hand senses, for the targets still to come: ``held`` {joint: measured
        angle (rad)} the joints its servos hold on contact, ``touched`` the hand particles
        (``sim.names.HAND_PARTICLES`` indices) in contact. A source that cannot use it ignores it
        (a replayed log)."""


MAX_LIVE_S = 3600.0  # a live stream drives the simulation for at most an hour


class SimulationSource(TargetSource):
    """Steps the simulation live, one step per cycle, and commands its joint angles.

    ``state`` is the simulation's current state (the dry-run's mock obstacle reads the object from it).
    What the physical hand senses (:meth:`sense`) is an input of every step from then on
    (``sim.sensed``): its held joints stay at their measured angles and its touching phalanges count
    as in contact, so the simulation's grasp is the one the hand makes.

    With ``stream`` (a ``sim.motion.stream.LandmarkStream``, for ``motion.file: -``) each step follows
    the stream's latest pose, the hand starts at its first frame, and the run goes on until the
    stream ends, stalls or has a bad frame (``stop_reason``), for at most ``MAX_LIVE_S``.
    """

    def __init__(self, scenario, stream=None):
        from sim.model import build_model, set_start_pose
        from sim.run import Simulation
        from sim.sensed import no_sensing

        self.scenario = scenario
        model = build_model([scenario])
        self.dt = float(scenario.dt)
        self.total = int(scenario.steps)
        self.description = f"simulation of scenario {scenario.name}"
        self._stream = stream
        if stream is not None:
            set_start_pose(model, 0, stream.first_pose(), stream.source)
            self.total = None
            model.par.steps[0] = round(MAX_LIVE_S / scenario.dt)
            self.description += f", following the landmark stream on {stream.source}"
        self._steps = int(model.par.steps[0])
        self._sim = Simulation(model)
        self.model = self._sim.model
        self._sensed = no_sensing(1)
        self._k = 0

    def sense(self, held: Mapping[str, float], touched: Iterable[int]) -> None:
        self._sensed.q[0] = np.nan
        for joint, angle in held.items():
            self._sensed.q[0, JOINT_INDEX[joint]] = angle
        self._sensed.touch[0] = False
        for i in touched:
            self._sensed.touch[0, i] = True

    def next(self) -> Target | None:
        if self._k >= self._steps:
            return None
        if self._k > 0:
            if self._stream is None:
                self._sim.advance(1, sensed=self._sensed)
            else:
                self.stop_reason = self._stream.stopped()
                if self.stop_reason is not None:
                    return None
                self._sim.advance(1, motion=self._stream.pose()[None, None, :], sensed=self._sensed)
        self._k += 1
        s = self.state
        return Target(float(s.t[0]), PHASES[int(s.phase[0])], np.array(s.q[0], dtype=float))

    def check(self) -> str | None:
        if self._stream is not None and self.stop_reason is None:
            self.stop_reason = self._stream.stopped()
        return self.stop_reason

    def metrics(self):
        """The simulation's evaluation (``sim.metrics.Metrics``) of the steps run so far."""
        return self._sim.metrics()[0]

    @property
    def state(self):
        """The simulation's current state (its arrays are reused two steps later: read, don't keep)."""
        return self._sim.state


MAX_REPLAY_CYCLES = 1_000_000  # about 2.8 h at 100 Hz


class ReplaySource(TargetSource):
    """Plays a log's joint targets (``bridge.drivelog.read_targets``) at ``speed`` × real time,
    interpolating linearly between rows, sampled every ``dt`` seconds. A replay that would take more
    than ``MAX_REPLAY_CYCLES`` cycles is refused (a ``LogFormatError``) before anything is sent."""

    def __init__(self, targets: Targets, dt: float, speed: float = 1.0):
        if not speed > 0:
            raise ValueError(f"speed must be > 0, got {speed}")
        if not dt > 0:
            raise ValueError(f"dt must be > 0, got {dt}")
        self.targets = targets
        self.dt = float(dt)
        self.speed = float(speed)
        duration = float(targets.t[-1]) if len(targets.t) else 0.0
        cycles = duration / (self.dt * self.speed)
        if not cycles <= MAX_REPLAY_CYCLES:
            from .errors import LogFormatError

            raise LogFormatError(
                f"replaying {duration:.6g} s at {1 / self.dt:g} Hz and {self.speed:g}x takes {cycles:.3g} "
                f"cycles; the most is {MAX_REPLAY_CYCLES}: use a lower --rate or a higher --speed",
                where=str(targets.path),
            )
        self.total = int(np.floor(cycles + 1e-9)) + 1
        self.description = f"replay of {targets.path} at {speed:g}x"
        self._k = 0

    def next(self) -> Target | None:
        if self._k >= self.total:
            return None
        tau = self._k * self.dt * self.speed
        self._k += 1
        t, q = self.targets.t, self.targets.q
        i = int(np.searchsorted(t, tau, side="right"))
        if i <= 0:
            qi, phase = q[0], self.targets.phases[0]
        elif i >= len(t):
            qi, phase = q[-1], self.targets.phases[-1]
        else:
            span = t[i] - t[i - 1]
            w = 0.0 if span <= 0 else (tau - t[i - 1]) / span
            qi = q[i - 1] + w * (q[i] - q[i - 1])
            phase = self.targets.phases[i - 1]
        return Target(tau, phase or "replay", np.array(qi, dtype=float))
