import numpy as np
import pytest

from gmpctl.core.errors import InputError
from gmpctl.metrics.jitter import high_frequency_share

FPS = 50.0


def _t(seconds: float = 10.0) -> np.ndarray:
    return np.arange(round(seconds * FPS)) / FPS


def test_share_of_two_sines_is_the_high_ones_power_fraction():
    t = _t()  # whole periods of both: no leakage
    slow, fast = 1.0 * np.sin(2 * np.pi * 1.0 * t), 0.5 * np.sin(2 * np.pi * 10.0 * t)
    share = high_frequency_share(np.stack([slow, slow + fast, fast], axis=1) + 3.0, FPS)
    np.testing.assert_allclose(share, [0.0, 0.25 / 1.25, 1.0], atol=1e-9)


def test_cutoff_splits_between_the_sines():
    t = _t()
    x = np.sin(2 * np.pi * 3.0 * t) + np.sin(2 * np.pi * 6.0 * t)
    assert high_frequency_share(x, FPS, cutoff_hz=2.0)[0] == pytest.approx(1.0)
    assert high_frequency_share(x, FPS, cutoff_hz=4.0)[0] == pytest.approx(0.5)
    assert high_frequency_share(x, FPS, cutoff_hz=8.0)[0] == pytest.approx(0.0, abs=1e-12)


def test_constant_column_has_no_share():
    assert np.isnan(high_frequency_share(np.ones((100, 1)), FPS)[0])


@pytest.mark.parametrize("cutoff", [0.0, 25.0, 40.0])
def test_cutoff_outside_the_band_is_an_input_error(cutoff):
    with pytest.raises(InputError, match="cutoff"):
        high_frequency_share(np.zeros((100, 1)), FPS, cutoff_hz=cutoff)


def test_too_short_signal_is_an_input_error():
    with pytest.raises(InputError, match="T >= 4"):
        high_frequency_share(np.zeros((3, 2)), FPS)
