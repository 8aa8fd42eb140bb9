"""The zero-lag low-pass filter that smooths captured motion (sim.motion.smoothing)."""

from __future__ import annotations

import numpy as np
import pytest

from sim.motion.smoothing import zero_lag_lowpass

RATE = 60.0


def test_a_slow_motion_passes_without_lag_or_loss():
    t = np.arange(0.0, 10.0, 1.0 / RATE)
    x = np.sin(2 * np.pi * 0.5 * t)
    y = zero_lag_lowpass(x, RATE, 3.0)
    lags = np.arange(-10, 11)
    middle = slice(60, -60)
    corr = [np.dot(x[middle], np.roll(y, k)[middle]) for k in lags]
    assert lags[int(np.argmax(corr))] == 0  # no lag, to the frame
    np.testing.assert_allclose(y[middle], x[middle], atol=0.02)  # 0.5 Hz at a 3 Hz cut-off: ~0.1 % off


def test_jitter_above_the_cut_off_is_removed():
    t = np.arange(0.0, 10.0, 1.0 / RATE)
    jitter = np.sin(2 * np.pi * 15.0 * t)
    y = zero_lag_lowpass(jitter, RATE, 3.0)
    assert np.abs(y[60:-60]).max() < 0.01  # 15 Hz at a 3 Hz cut-off, twice: below -40 dB


def test_a_still_hand_stays_exactly_still_ends_included():
    x = np.tile([0.1, -0.2, 0.3], (50, 1))
    np.testing.assert_allclose(zero_lag_lowpass(x, RATE, 3.0), x, atol=1e-12)


def test_the_ends_follow_a_moving_hand_instead_of_sagging():
    x = np.linspace(0.0, 1.0, 120)  # a steady ramp
    np.testing.assert_allclose(zero_lag_lowpass(x, RATE, 3.0), x, atol=2e-3)


@pytest.mark.parametrize("cutoff", [0.0, -1.0, 30.0, 45.0])
def test_a_cut_off_outside_the_frame_rate_is_refused(cutoff):
    with pytest.raises(ValueError, match="between 0 and half the frame rate"):
        zero_lag_lowpass(np.zeros(10), RATE, cutoff)
