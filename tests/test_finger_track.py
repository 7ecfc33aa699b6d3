"""The fingers' filter across images (extremities.fingers) against references computed
here from the definitions: a Kalman update is the precision-weighted mean of two
Gaussians; Rauch-Tung-Striebel over a random walk is the batch MAP of the whole sequence
(a tridiagonal least-squares problem solved with numpy); a coupling's pseudo-observation
is the conditional of a Gaussian on a linear constraint."""

from __future__ import annotations

import numpy as np
import pytest

from armocap.extremities import fingers
from armocap.extremities.fingers import FingerTrack, couple, measurement_var, noise_sd, point_sd, prior_weights


def test_an_update_is_the_precision_weighted_mean():
    track = FingerTrack(coupling=())
    track.update(0.0, np.array([0.1, 0.0, 0.5, 0.3]), np.full(4, 0.04))
    fit, fit_var = np.array([0.2, 0.0, 0.4, 0.35]), np.array([0.01, 0.01, 0.09, 0.02])
    mean, var = track.predict(0.1)
    assert np.allclose(var, 0.04 + fingers.RATE_VAR * 0.1)
    # the fit is a MAP with the prediction as its prior: the posterior is the fit, of the
    # combined variance (1 / (1/a + 1/b))
    got = track.update(0.1, fit, fit_var)
    assert np.allclose(got, fit)
    assert np.allclose(track.var, var * fit_var / (var + fit_var))


def test_an_outlier_widens_the_state_instead_of_moving_it():
    track = FingerTrack(coupling=())
    track.update(0.0, np.zeros(4), np.full(4, 1e-4))
    _, pvar = track.predict(0.05)
    far = fingers.GATE_SD * np.sqrt(pvar[0] + 1e-4) * 1.01
    got = track.update(0.05, np.array([far, 0.0, 0.0, 0.0]), np.full(4, 1e-4))
    assert got[0] == 0.0 and np.isclose(track.var[0], pvar[0] + 1e-4)
    assert np.isclose(track.var[1], 1.0 / (1.0 / pvar[1] + 1e4))


def test_an_old_state_is_forgotten():
    track = FingerTrack(coupling=())
    track.update(0.0, np.ones(4), np.full(4, 1e-4))
    assert np.isfinite(track.predict(fingers.FORGET_S)[1]).all()
    assert np.isinf(track.predict(fingers.FORGET_S + 0.01)[1]).all()
    assert np.isinf(track.predict(-0.01)[1]).all()  # before its last update: no prior


def test_smoothing_is_the_batch_map_of_a_random_walk(monkeypatch):
    """RTS against the MAP of x_1..x_n given z_k ~ N(x_k, r_k) and x_k - x_{k-1} ~
    N(0, q dt_k): the normal equations (tridiagonal), solved directly (no gating)."""
    monkeypatch.setattr(fingers, "GATE_SD", np.inf)
    rng = np.random.default_rng(4)
    n = 40
    t = np.cumsum(rng.uniform(0.03, 0.09, n))
    z = np.cumsum(rng.normal(0, 0.2, n)) + rng.normal(0, 0.1, n)
    r = rng.uniform(0.005, 0.05, n)
    track = FingerTrack(coupling=())
    for k in range(n):
        # the filter's fit is the MAP with the prediction as prior: computed here for a
        # linear measurement
        mean, var = track.predict(t[k])
        fit = z[k] if not np.isfinite(var[0]) else (mean[0] / var[0] + z[k] / r[k]) / (1 / var[0] + 1 / r[k])
        track.update(t[k], np.full(4, fit), np.full(4, r[k]), key=k)
    got = np.array([track.smoothed()[k][0] for k in range(n)])
    a = np.diag(1.0 / r)
    b = z / r
    for k in range(1, n):
        w = 1.0 / (fingers.RATE_VAR * (t[k] - t[k - 1]))
        a[k, k] += w
        a[k - 1, k - 1] += w
        a[k, k - 1] -= w
        a[k - 1, k] -= w
    assert np.allclose(got, np.linalg.solve(a, b), atol=1e-9)


def test_a_coupling_is_the_gaussians_conditional():
    """(a, b) ~ N(m, diag(v)) observed through b - k a = 0 + N(0, s^2): the conditional
    mean by the joint Gaussian's formula, written here with numpy matrices."""
    mean, var = np.array([0.4, 0.0, 0.9, 0.2]), np.array([0.02, 1.0, 0.03, 0.05])
    k, sd = 2.0 / 3.0, np.radians(10.0)
    got_m, got_v = couple(mean, var, ((2, 3, k, sd),))
    cov = np.diag([var[2], var[3]])
    h = np.array([[-k, 1.0]])
    s = h @ cov @ h.T + sd**2
    gain = cov @ h.T / s
    want = np.array([mean[2], mean[3]]) + (gain * (0.0 - (mean[3] - k * mean[2]))).ravel()
    assert np.allclose(got_m[[2, 3]], want)
    assert np.allclose(got_v[[2, 3]], np.diag(cov - gain @ h @ cov))
    assert got_m[0] == mean[0] and got_v[1] == var[1]  # the others untouched


def test_noise_model_and_weights():
    # the docs' model: a tenth of the palm, 40 px floor, in hand sizes
    assert np.isclose(point_sd(300.0, 600.0), 0.1 * np.hypot(300.0, 40.0) / 600.0)
    assert np.isclose(point_sd(5.0, 10.0), 0.1 * np.hypot(5.0, 40.0) / 10.0)  # small hands: the floor
    assert noise_sd(0.05, 0.0, 20) < 0.05 * 0.2  # exact points: trusted
    assert np.isclose(noise_sd(0.05, 20 * 0.05**2, 20), 0.05)  # residuals as the model says: the model
    assert noise_sd(0.05, np.nan, 20) == 0.05
    assert np.allclose(prior_weights(np.array([np.inf, 0.25]), 0.1), [0.0, 0.04])
    # a lever twice as long says four times as much; an unseen angle: infinite variance
    lev = np.zeros((1, 4, 3))
    lev[0, 0] = [0.05, 0.0, 0.0]
    lev[0, 2] = [0.1, 0.0, 0.0]
    v = measurement_var(lev, 0.2, 0.05, np.ones((1, 3)))
    assert np.isclose(v[0, 0] / v[0, 2], 4.0) and np.isinf(v[0, 1]) and np.isinf(v[0, 3])


@pytest.mark.parametrize("gap", [0.0, 2.0])
def test_smoothing_never_crosses_a_forgotten_gap(gap):
    track = FingerTrack(coupling=())
    for k, (t, x) in enumerate([(0.0, 0.0), (0.05, 0.0), (0.1 + gap, 0.3), (0.15 + gap, 0.3)]):
        mean, var = track.predict(t)
        track.update(t, np.full(4, x), np.full(4, 1e-3), key=k)
    s = track.smoothed()
    if gap:
        assert np.allclose(s[1], 0.0) and np.allclose(s[2], 0.3)
    else:
        assert s[0][0] > 0.0 and s[1][0] > s[0][0]  # the later images pull the earlier ones
