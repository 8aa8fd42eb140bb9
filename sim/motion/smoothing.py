"""A zero-lag low-pass filter for captured motion (tracking jitter), in numpy.

:func:`zero_lag_lowpass` runs a second-order Butterworth low-pass forward over the frames and then
backward (as ``scipy.signal.filtfilt`` does): the backward pass undoes the forward pass's phase lag,
so a captured hand is smoothed without arriving late at the object, and the response is that of the
filter squared (-6 dB at the cut-off). The ends are padded
with the signal's odd mirror image (as filtfilt's default) so the first and last frames do not sag
toward zero, mirrored about a line fitted to the first (last) quarter period rather than about one
frame, whose jitter would otherwise stay in the filtered ends. scipy is not a dependency of
graspbridge for this one filter.
"""

from __future__ import annotations

import math

import numpy as np

DEFAULT_CUTOFF_HZ = 2.5  # Hz: a reach and grasp moves mostly below 2 Hz; tracking jitter is broadband
PAD_PERIODS = 3  # padding at each end, in periods of the cut-off (at least 6 frames)


def butterworth2(cutoff_hz: float, rate_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """The coefficients ``(b, a)`` of a second-order Butterworth low-pass (bilinear transform with
    pre-warping), ``a[0] = 1``."""
    if not 0.0 < cutoff_hz < rate_hz / 2.0:
        raise ValueError(
            f"the cut-off must be between 0 and half the frame rate ({rate_hz / 2:g} Hz), "
            f"got {cutoff_hz:g} Hz"
        )
    k = math.tan(math.pi * cutoff_hz / rate_hz)
    norm = 1.0 / (1.0 + math.sqrt(2.0) * k + k * k)
    b = np.array([k * k, 2.0 * k * k, k * k]) * norm
    a = np.array([1.0, 2.0 * (k * k - 1.0) * norm, (1.0 - math.sqrt(2.0) * k + k * k) * norm])
    return b, a


def zero_lag_lowpass(x: np.ndarray, rate_hz: float, cutoff_hz: float) -> np.ndarray:
    """``x`` ``(F, ...)`` sampled at ``rate_hz``, low-passed at ``cutoff_hz`` along its first axis with no
    lag. Fewer than 3 frames are returned unchanged."""
    x = np.asarray(x, dtype=float)
    frames = x.shape[0]
    b, a = butterworth2(cutoff_hz, rate_hz)
    if frames < 3:
        return x.copy()
    pad = min(frames - 1, max(6, int(PAD_PERIODS * rate_hz / cutoff_hz)))
    # the mirror's centre: a line fitted to the first (last) quarter period, at the end frame
    m = max(2, min(frames, int(0.25 * rate_hz / cutoff_hz)))
    first, last = _end_value(x[:m]), _end_value(x[::-1][:m])
    head = 2.0 * first - x[pad:0:-1]
    tail = 2.0 * last - x[-2 : -pad - 2 : -1]
    padded = np.concatenate([head, x, tail])
    forward = _biquad(padded, b, a)
    both = _biquad(forward[::-1], b, a)[::-1]
    return both[pad : pad + frames]


def _end_value(x: np.ndarray) -> np.ndarray:
    """The least-squares line through ``x`` ``(m, ...)`` evaluated at its frame 0."""
    n = np.arange(x.shape[0], dtype=float).reshape(-1, *([1] * (x.ndim - 1)))
    nbar, xbar = n.mean(), x.mean(axis=0)
    slope = ((n - nbar) * (x - xbar)).sum(axis=0) / ((n - nbar) ** 2).sum()
    return xbar - slope * nbar


def _biquad(x: np.ndarray, b: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Direct form II transposed, started in the steady state of the first sample (no step at t = 0)."""
    y = np.empty_like(x)
    # steady state for a constant input x0: the filter's DC gain is 1
    z1 = x[0] * (1.0 - b[0])
    z2 = x[0] * (b[2] - a[2])
    for n in range(x.shape[0]):
        xn = x[n]
        yn = b[0] * xn + z1
        z1 = b[1] * xn - a[1] * yn + z2
        z2 = b[2] * xn - a[2] * yn
        y[n] = yn
    return y
