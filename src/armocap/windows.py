"""Statistics over sliding windows of frames.

``windowed_median(x, half)``: the component-wise median of every frame's window
t-half .. t+half, the ends extended by point reflection. Compiled (``armocap.compiled``)
it keeps each series' window sorted and moves one value out and one in per frame -
O(window) a frame with no allocation, some 8x scipy's ``median_filter`` here; without
numba, scipy's filter does it. A median of an odd window is one of its values, so both
give the same numbers (and ``np.median``'s, which a window holding NaN falls back to).
"""

from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from . import compiled as _compiled
from .compiled import compiled
from .machine import map_blocks, worker_pool


def windowed_median(x: np.ndarray, half: int, chunk: int = 4096) -> np.ndarray:
    """(F, ...) -> (F, ...) component-wise median over frames t-half .. t+half. The ends
    are extended by point reflection (2 x[0] - x[k]), which continues a trend, so
    motion at the ends is no outlier. ``chunk``: frames a thread takes at once on the
    numpy path.

    >>> import numpy as np
    >>> windowed_median(np.array([0.0, 1.0, 9.0, 3.0, 4.0]), 1).tolist()  # the 9 is an outlier
    [0.0, 1.0, 3.0, 4.0, 4.0]
    """
    if len(x) > half + 1:
        head = 2 * x[:1] - x[half:0:-1]
        tail = 2 * x[-1:] - x[-2 : -half - 2 : -1]
        pad = np.concatenate([head, x, tail])
    else:
        pad = np.pad(x, ((half, half),) + ((0, 0),) * (x.ndim - 1), mode="edge")
    finite = bool(np.isfinite(pad).all())
    if finite and _compiled.worth(pad.size):
        return _sorted_windows(pad, half).reshape(x.shape)
    out = np.empty_like(x)
    size = (2 * half + 1,) + (1,) * (x.ndim - 1)

    def run(f0: int) -> None:
        seg = pad[f0 : f0 + chunk + 2 * half]
        if finite:
            # scipy's sorted-window median (C, GIL released); the chunk's context rows
            # are cropped, so its own rows never see the filter's edge mode
            out[f0 : f0 + chunk] = _median_filter(seg, size)[half : len(seg) - half]
        else:  # scipy's filter orders NaN arbitrarily; np.median propagates it
            out[f0 : f0 + chunk] = np.median(sliding_window_view(seg, 2 * half + 1, axis=0), axis=-1)

    with worker_pool() as pool:
        list(pool.map(run, range(0, len(x), chunk)))
    return out


def frame_median(x: np.ndarray) -> np.ndarray:
    """(F, ...) -> (...) the median over frames of each series: ``np.median(x, axis=0)``.
    Compiled, each series is copied out and selected in one loop, on the cores (a
    median is one of its values, or the mean of the two middle ones: the same numbers);
    a series holding NaN, or numba absent, goes to ``np.median``.

    >>> import numpy as np
    >>> frame_median(np.array([[1.0, 5.0], [9.0, 6.0], [3.0, 7.0], [4.0, 8.0]])).tolist()
    [3.5, 6.5]
    """
    x = np.asarray(x, dtype=np.float64)
    if not (_compiled.worth(x.size, 1 << 16) and x.ndim > 1 and np.isfinite(x).all()):
        return np.median(x, axis=0)
    series = np.ascontiguousarray(x.reshape(len(x), -1).T)  # (S, F)
    out = np.empty(len(series))
    map_blocks(lambda b: _row_medians(series[b], out[b]), len(series))
    return out.reshape(x.shape[1:])


@compiled
def _row_medians(x, out):
    """out[s] = the median of row s of (S, F) x (numba's np.median: a selection)."""
    for s in range(x.shape[0]):
        out[s] = np.median(x[s])


def _median_filter(seg: np.ndarray, size: tuple) -> np.ndarray:
    from scipy.ndimage import median_filter

    return median_filter(seg, size=size, mode="nearest")


def _sorted_windows(pad: np.ndarray, half: int) -> np.ndarray:
    """(F + 2 half, ...) padded frames -> (F, S) medians, each series' run on a core."""
    series = np.ascontiguousarray(pad.reshape(len(pad), -1).T, dtype=np.float64)  # (S, F + 2 half)
    out = np.empty((series.shape[0], series.shape[1] - 2 * half))

    def run(block: slice) -> None:
        _median_rows(series[block], half, out[block])

    map_blocks(run, len(series))
    return out.T


@compiled
def _median_rows(x, half, out):
    """out[s, t] = median of x[s, t : t + 2 half + 1] for every row s: the window kept
    sorted, the value leaving found by bisection and the one entering slid into place."""
    w = 2 * half + 1
    buf = np.empty(w)
    for s in range(x.shape[0]):
        row = x[s]
        for i in range(w):
            buf[i] = row[i]
        buf.sort()
        out[s, 0] = buf[half]
        for t in range(1, out.shape[1]):
            old = row[t - 1]
            new = row[t - 1 + w]
            lo, hi = 0, w
            while lo < hi:  # the first place holding ``old``
                mid = (lo + hi) // 2
                if buf[mid] < old:
                    lo = mid + 1
                else:
                    hi = mid
            i = lo
            if new >= old:
                while i + 1 < w and buf[i + 1] < new:
                    buf[i] = buf[i + 1]
                    i += 1
            else:
                while i > 0 and buf[i - 1] > new:
                    buf[i] = buf[i - 1]
                    i -= 1
            buf[i] = new
            out[s, t] = buf[half]
