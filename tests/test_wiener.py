"""The live cleaner's Wiener filters (armocap.clean.wiener) against least squares done
another way, and hand-computed cases."""

import numpy as np
import pytest
from scipy.signal import lfilter

from armocap import ArmocapError
from armocap.clean import wiener


def test_white_noise_on_a_constant_is_averaged_with_or_without_look_ahead():
    """Nothing to follow and no price on jerk: the best estimate of a constant under
    white noise, from any window, is the window's mean."""
    signal, noise = np.ones(20), np.r_[1.0, np.zeros(19)]
    for past, delay in ((4, 0), (2, 2), (1, 5)):
        np.testing.assert_allclose(wiener.wiener_taps(signal, noise, past, delay, 0.0), 1 / (past + delay), atol=1e-12)


def test_taps_are_the_constrained_least_squares_fit_of_a_long_simulated_track():
    """A smooth random motion (white noise through two poles) plus white noise, 400,000
    frames: the taps solved from the two autocovariances equal the regression of the
    motion 2 frames back on the last 8 noisy frames, with the jerk rows and the
    sum-to-one constraint, solved by numpy's least squares on the frames themselves."""
    rng = np.random.default_rng(7)
    n = 400_000
    s = lfilter([1.0], [1.0, -1.9, 0.905], rng.normal(size=n)) * 0.01
    z = s + rng.normal(size=n) * 0.05
    past, delay, lam = 6, 2, 3.0
    taps = wiener.wiener_taps(
        wiener.autocovariance([s[:, None]], 20), wiener.autocovariance([(z - s)[:, None]], 20), past, delay, lam
    )
    k = past + delay
    x = np.lib.stride_tricks.sliding_window_view(z, k)[:, ::-1]  # row t: z[t], z[t-1], ...
    target = s[k - 1 - delay : n - delay]
    jerk = np.diff(x, 3, axis=0)
    # sum(h) = 1: h = e_0 + B g with B's columns e_i - e_0, g free
    basis = np.eye(k)[:, 1:] - np.eye(k)[:, :1]
    rows = np.vstack([x @ basis, np.sqrt(lam) * jerk @ basis])
    rhs = np.r_[target - x[:, 0], -np.sqrt(lam) * jerk[:, 0]]
    g = np.linalg.lstsq(rows, rhs, rcond=None)[0]
    want = np.eye(k)[0] + basis @ g
    np.testing.assert_allclose(taps, want, atol=0.01)
    assert taps.sum() == pytest.approx(1.0, abs=1e-12)


def test_a_price_on_jerk_trades_error_for_steadiness():
    """More steadiness: less jerk in the output of the learnt leg filter on white noise,
    more weight spread over the past."""
    stats = wiener.motion_stats()["groups"]["leg"]
    sig, noi = np.array(stats["signal"]), np.array(stats["noise"])
    jerks = []
    for lam in (0.0, 10.0, 1000.0):
        h = wiener.wiener_taps(sig, noi, 40, 0, lam)
        jerks.append(np.sum(np.convolve(h, wiener.JERK) ** 2))
    assert jerks[0] > jerks[1] > jerks[2]


def test_group_taps_need_enough_learnt_lags_and_sane_settings():
    with pytest.raises(ArmocapError, match="learned lags"):
        wiener.group_taps("arm", 5.0, 40, 60, 1.0)
    with pytest.raises(ArmocapError, match="needs"):
        wiener.wiener_taps(np.ones(10), np.ones(10), 0, 0, 1.0)
    with pytest.raises(ArmocapError, match="shorter"):
        wiener.autocovariance([np.zeros((3, 1))], 5)
