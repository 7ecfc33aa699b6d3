"""Fixed-lag Wiener filters from how people move: the live cleaner's smoothing.

A captured track z = s + n (s the motion, n ARKit's error; one axis of a joint's
rotation in radians, or of the root's position in metres) is smoothed by a finite
impulse response y[t - D] = sum_k h[k] z[t - k], k = 0 .. past + D - 1, whose taps
minimise

    E[(y - s)^2] + steadiness * E[(third difference of y)^2]    subject to sum(h) = 1

- the mean squared error plus a price on jerk, which is what shows as shaking on an
avatar; the constraint passes a still pose unchanged. The expectations need only the
autocovariances of s and of n, so a filter group is described by two sequences,
measured on the lab's clips and their ARKit-like captures (``MOTION_STATS``, written by
``tools/learn_live_filter.py``); the taps for any look-ahead D and steadiness are
solved from them when a cleaner starts. The constraint makes the error blind to a
constant offset, so the sequences are those of each track with its mean removed.
"""

from __future__ import annotations

import json
from functools import lru_cache
from importlib import resources

import numpy as np

from ..errors import ArmocapError

MOTION_STATS = "motion_stats.json"  # package data of armocap.clean
JERK = np.array([1.0, -3.0, 3.0, -1.0])  # the third difference


def autocovariance(tracks: list[np.ndarray], max_lag: int) -> np.ndarray:
    """(max_lag + 1,) autocovariance at lags 0..max_lag, pooled over ``tracks`` - each
    (F, C) (frames, axes), its mean removed - and over their axes; a lag counts the
    frame pairs the tracks have at it.

    >>> x = np.array([[1.0], [-1.0], [1.0], [-1.0]])
    >>> autocovariance([x], 2).tolist()
    [1.0, -1.0, 1.0]
    """
    num = np.zeros(max_lag + 1)
    count = np.zeros(max_lag + 1)
    for track in tracks:
        x = np.asarray(track, float)
        x = x - x.mean(axis=0)
        for lag in range(min(max_lag + 1, len(x))):
            num[lag] += float(np.sum(x[lag:] * x[: len(x) - lag]))
            count[lag] += (len(x) - lag) * x.shape[1]
    if not count[-1]:
        raise ArmocapError(f"autocovariance: the tracks are shorter than {max_lag + 1} frames")
    return num / count


def wiener_taps(signal: np.ndarray, noise: np.ndarray, past: int, delay: int, steadiness: float) -> np.ndarray:
    """(past + delay,) taps h, h[k] weighing the sample k frames before the newest, that
    estimate the motion ``delay`` frames back (module doc). ``signal``, ``noise``: the
    autocovariances of s and n at lags 0, 1, ... (at least past + delay + 3 of them).

    White noise on a constant, no price on jerk: the mean of the window.

    >>> np.round(wiener_taps(np.ones(10), np.r_[1.0, np.zeros(9)], 4, 0, 0.0), 6).tolist()
    [0.25, 0.25, 0.25, 0.25]
    """
    n = past + delay
    if n < 1 or delay < 0 or steadiness < 0:
        raise ArmocapError(f"wiener_taps: needs past + delay >= 1, delay, steadiness >= 0: {past, delay, steadiness}")
    if len(signal) < n + 3 or len(noise) < n + 3:
        raise ArmocapError(f"wiener_taps: {n} taps need autocovariances at {n + 3} lags")
    r_z = np.asarray(signal[: n + 3], float) + np.asarray(noise[: n + 3], float)
    offset = np.subtract.outer(np.arange(n), np.arange(n))  # i - j
    a = r_z[np.abs(offset)]
    # E[(jerk of y)^2] = h' J h, J[i, j] = sum over a, b of c[a] c[b] r_z(|i - j + a - b|)
    jerk = np.zeros((n, n))
    for ka, ca in enumerate(JERK):
        for kb, cb in enumerate(JERK):
            jerk += ca * cb * r_z[np.abs(offset + ka - kb)]
    b = np.asarray(signal, float)[np.abs(np.arange(n) - delay)]
    kkt = np.zeros((n + 1, n + 1))
    kkt[:n, :n] = a + steadiness * jerk
    kkt[:n, n] = kkt[n, :n] = 1.0
    return np.linalg.solve(kkt, np.r_[b, 1.0])[:n]


@lru_cache(maxsize=1)
def motion_stats() -> dict:
    """The learned autocovariances (``MOTION_STATS``): {"fps", "groups": {group:
    {"signal": [...], "noise": [...]}}, "position": {...}, "source": {...}}."""
    text = resources.files("armocap.clean").joinpath(MOTION_STATS).read_text()
    return json.loads(text)


@lru_cache(maxsize=256)
def group_taps(group: str, fps: float, past: int, delay: int, steadiness: float) -> np.ndarray:
    """(past + delay,) taps for a filter group (arkit.FILTER_GROUPS) or "position" (the
    root's), for a take at ``fps``: the motion's autocovariance is read at the same
    times (it was measured at the stats' rate), ARKit's noise at the same frames (each
    frame is solved anew, so it is nearly white whatever the rate)."""
    stats = motion_stats()
    entry = stats["position"] if group == "position" else stats["groups"][group]
    signal, noise = np.asarray(entry["signal"]), np.asarray(entry["noise"])
    n = past + delay + 3
    at = np.arange(n) * stats["fps"] / fps
    if at[-1] > len(signal) - 1:
        raise ArmocapError(f"live cleaning: {past + delay} taps at {fps:g} fps reach past the learned lags")
    return wiener_taps(np.interp(at, np.arange(len(signal)), signal), noise[:n], past, delay, steadiness)
