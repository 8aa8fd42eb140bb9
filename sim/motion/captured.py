"""A captured hand as a joint trajectory on the simulation's step: landmarks -> joints -> step.

:func:`joints_from_landmarks` retargets every frame with a hand (``landmarks.retarget``), puts the
joints on the step (``resample``: frames without a hand are gaps, interpolated up to ``max_gap_s`` and
held beyond it), takes the tracking jitter off with the zero-lag low-pass (``smoothing``) and clamps
the finger joints to the geometry's limits again (a filter may overshoot them by a little).
"""

from __future__ import annotations

import numpy as np

from ..geometry import HandGeometry
from ..infra.errors import ConfigError
from ..kinematics import FINGER_Q0
from ..names import JOINTS
from .landmark_files import LandmarkTrack
from .landmarks import retarget
from .resample import DEFAULT_MAX_GAP_S, Resampled, resample
from .smoothing import DEFAULT_CUTOFF_HZ, zero_lag_lowpass

PALM_EULER = (3, 4, 5)  # columns of q that are angles to unwrap


def joints_from_landmarks(
    track: LandmarkTrack,
    geometry: HandGeometry,
    dt: float,
    *,
    cutoff_hz: float = DEFAULT_CUTOFF_HZ,
    max_gap_s: float = DEFAULT_MAX_GAP_S,
) -> Resampled:
    """The 25 joints of ``geometry``'s hand at every step of ``dt`` over the recording."""
    ok = track.has_hand
    if not ok.any():
        raise ConfigError("no frame of the recording holds a hand", where=track.source)
    q = np.full((len(track.t), len(JOINTS)), np.nan)
    q[ok] = retarget(track.landmarks[ok], geometry, track.handedness).q
    on_step = resample(track.t, q, dt, max_gap_s=max_gap_s, unwrap=PALM_EULER)
    smooth = zero_lag_lowpass(on_step.values, 1.0 / dt, cutoff_hz)  # fewer than 3 steps: unchanged
    smooth[:, FINGER_Q0:] = np.clip(smooth[:, FINGER_Q0:], geometry.joint_min, geometry.joint_max)
    return Resampled(on_step.t, smooth, on_step.gaps)
