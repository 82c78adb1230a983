"""Jitter: how much of a motion signal's power lies above a cutoff frequency.

A walk's joints and base move at the step frequency (about 1-2 Hz) and its first few
harmonics; power well above that (the policies' knees and ankles at 8-11 Hz) is chatter
of the control loop, not gait. ``high_frequency_share`` is the fraction of each signal's
power (the periodogram of the signal minus its mean) above ``cutoff_hz``: 0 for a pure
step-frequency motion, 1 for pure chatter.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from gmpctl.core.errors import InputError

FloatArray = npt.NDArray[np.float64]

#: Default cutoff, Hz: above a walk's step frequency and its second harmonic.
DEFAULT_CUTOFF_HZ = 4.0


def high_frequency_share(
    signal: npt.ArrayLike, fps: float, cutoff_hz: float = DEFAULT_CUTOFF_HZ
) -> FloatArray:
    """``(K,)`` share of each column's power above ``cutoff_hz`` for a ``(T,)`` or ``(T, K)``
    signal sampled at ``fps``; NaN for a column without power (constant)."""
    x = np.asarray(signal, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[0] < 4:
        raise InputError(f"jitter: signal of shape {x.shape}; expected (T, K) with T >= 4")
    if not 0 < cutoff_hz < fps / 2:
        raise InputError(f"jitter: cutoff {cutoff_hz} Hz; expected 0 < cutoff < {fps / 2} Hz")
    power = np.abs(np.fft.rfft(x - x.mean(axis=0), axis=0)) ** 2
    freqs = np.fft.rfftfreq(x.shape[0], d=1.0 / fps)
    total = power.sum(axis=0)
    high = power[freqs > cutoff_hz].sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(total > 0, high / np.where(total > 0, total, 1.0), np.nan)
