"""Filling lost frames and rejected glitches: SLERP for rotations, a cubic for the root.

Gaps up to ``max_gap`` frames are bridged between the good frames on either side;
longer ones hold the last good value and are reported, not invented.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline

from ..transforms import quat_slerp


def _neighbours(good: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F, K) bools -> the last good frame at or before, and the first at or after,
    each frame (-1 / F where there is none)."""
    n = good.shape[0]
    idx = np.arange(n)[:, None]
    prev = np.maximum.accumulate(np.where(good, idx, -1), axis=0)
    nxt = np.minimum.accumulate(np.where(good, idx, n)[::-1], axis=0)[::-1]
    return prev, nxt


def fill_rotations(q: np.ndarray, bad: np.ndarray, max_gap: int) -> tuple[np.ndarray, np.ndarray]:
    """(F, J, 4) quats with (F, J) ``bad`` entries replaced. Returns the filled quats and
    the (F, J) mask of entries held (in a gap longer than ``max_gap`` or at an end)."""
    out = q.copy()
    prev, nxt = _neighbours(~bad)
    n = q.shape[0]
    f, j = np.nonzero(bad)
    p, x = prev[f, j], nxt[f, j]
    bridge = (p >= 0) & (x < n) & (x - p - 1 <= max_gap)
    held = np.zeros(bad.shape, bool)
    if bridge.any():
        fb, jb, pb, xb = f[bridge], j[bridge], p[bridge], x[bridge]
        out[fb, jb] = quat_slerp(q[pb, jb], q[xb, jb], (fb - pb) / (xb - pb))
    hold = ~bridge
    if hold.any():
        fh, jh, ph, xh = f[hold], j[hold], p[hold], x[hold]
        src = np.where(ph >= 0, ph, np.minimum(xh, n - 1))
        ok = (src >= 0) & (src < n) & ~bad[np.clip(src, 0, n - 1), jh]
        out[fh[ok], jh[ok]] = q[src[ok], jh[ok]]
        held[fh, jh] = True
    return out, held


def fill_positions(x: np.ndarray, bad: np.ndarray, max_gap: int) -> tuple[np.ndarray, np.ndarray]:
    """(F, 3) positions with ``bad`` (F,) frames replaced by a cubic spline through the
    good frames (gaps up to ``max_gap``), else held. Returns (filled, held mask)."""
    out = x.copy()
    good = ~bad
    held = np.zeros(len(x), bool)
    if good.sum() < 2 or not bad.any():
        if good.any() and bad.any():
            out[bad] = x[good][0]
            held[bad] = True
        return out, held
    prev, nxt = _neighbours(good[:, None])
    prev, nxt = prev[:, 0], nxt[:, 0]
    n = len(x)
    frames = np.flatnonzero(bad)
    bridge = (prev[frames] >= 0) & (nxt[frames] < n) & (nxt[frames] - prev[frames] - 1 <= max_gap)
    if bridge.any():
        spline = CubicSpline(np.flatnonzero(good), x[good], axis=0)
        out[frames[bridge]] = spline(frames[bridge])
    hf = frames[~bridge]
    if len(hf):
        src = np.where(prev[hf] >= 0, prev[hf], nxt[hf])
        out[hf] = x[src]
        held[hf] = True
    return out, held
