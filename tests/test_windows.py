"""The sliding-window median (armocap.windows) against np.median over every window,
on inputs many windows and many chunks long, with ties, NaN and short inputs, by both
of its paths: the compiled sorted window and scipy's filter in threaded chunks."""

import numpy as np
import pytest
from numpy.lib.stride_tricks import sliding_window_view

import armocap.compiled
from armocap import windows
from armocap.windows import windowed_median


def numpy_median(x: np.ndarray, half: int) -> np.ndarray:
    if len(x) > half + 1:
        head, tail = 2 * x[:1] - x[half:0:-1], 2 * x[-1:] - x[-2 : -half - 2 : -1]
        pad = np.concatenate([head, x, tail])
    else:
        pad = np.pad(x, ((half, half),) + ((0, 0),) * (x.ndim - 1), mode="edge")
    return np.median(sliding_window_view(pad, 2 * half + 1, axis=0), axis=-1)


@pytest.fixture(params=["compiled", "scipy"])
def path(request, monkeypatch):
    if request.param == "compiled" and not armocap.compiled.COMPILED:
        pytest.skip("numba is not installed: only the scipy path runs")
    if request.param == "scipy":
        monkeypatch.setattr(armocap.compiled, "COMPILED", False)
    return request.param


@pytest.mark.parametrize("damaged", [False, True])
def test_equals_numpy_over_many_chunks(path, damaged):
    rng = np.random.default_rng(2)
    x = rng.normal(size=(5000, 3, 4))
    x[:, 2, 1] = np.round(x[:, 2, 1] * 2)  # many ties
    x[2000:2300, 1, 3] = 0.5  # a flat stretch: a window of equal values
    if damaged:  # NaN: numpy's propagation, on either path
        x[500, 1, 2] = np.nan
        x[1700:1705, 0] = np.nan
    for half in (2, 7, 9):
        want = numpy_median(x, half)
        for chunk in (97, 4096, 10_000):
            np.testing.assert_array_equal(windowed_median(x, half, chunk), want)


@pytest.mark.parametrize("n", [1, 2, 3, 8, 9, 10, 11])
def test_short_inputs_and_one_series(path, n):
    """Takes shorter than the window (edge padding) and 1-D input."""
    x = np.random.default_rng(n).normal(size=n)
    for half in (1, 4, 9):
        np.testing.assert_array_equal(windowed_median(x, half), numpy_median(x, half))


def test_python_kernel_equals_compiled():
    """The kernel run as Python (an install without numba calls it so) gives the same."""
    rng = np.random.default_rng(5)
    x = np.round(rng.normal(size=(3, 300)) * 3)
    out_py = np.empty((3, 300 - 18))
    windows._median_rows.py_func(x, 9, out_py)
    want = np.median(sliding_window_view(x, 19, axis=1), axis=-1)
    np.testing.assert_array_equal(out_py, want)
    out = np.empty_like(out_py)
    windows._median_rows(x, 9, out)
    np.testing.assert_array_equal(out, want)


def test_first_calls_from_threads_at_once_make_the_kernel_once(monkeypatch):
    """Regression: threads calling a kernel for the first time together each compiled it
    (6 and 14 s instead of 1 s in the detection's threads); now it is made once and every
    thread gets its right result."""
    import threading

    made = []
    if armocap.compiled.COMPILED:
        import numba

        real = numba.njit

        def counting(*a, **k):
            made.append(1)
            return real(*a, **k)

        monkeypatch.setattr(numba, "njit", counting)

    def total(x, out):
        s = 0.0
        for v in x:
            s += v
        out[0] = s

    kernel = armocap.compiled.compiled(total)
    start = threading.Barrier(4)
    results = [None] * 4

    def call(i: int) -> None:
        out = np.zeros(1)
        start.wait()
        kernel(np.arange(10.0 * (i + 1)), out)
        results[i] = out[0]

    threads = [threading.Thread(target=call, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert results == [float(np.arange(10.0 * (i + 1)).sum()) for i in range(4)]
    if armocap.compiled.COMPILED:
        assert len(made) == 1


@pytest.mark.parametrize("n_frames", [20000, 20001])
def test_frame_median_equals_numpys(path, n_frames):
    """The median over frames of each series (compiled: a selection per series on the
    cores) is np.median's to the bit: even and odd lengths (the mean of the two middle
    values), ties, shapes; a series holding NaN gives NaN as numpy's does."""
    rng = np.random.default_rng(19)
    x = rng.normal(size=(n_frames, 3, 2))
    x[:, 1, 0] = np.round(x[:, 1, 0])  # ties
    np.testing.assert_array_equal(windows.frame_median(x), np.median(x, axis=0))
    x[7, 2, 1] = np.nan
    got = windows.frame_median(x)
    assert np.isnan(got[2, 1]) and got.shape == (3, 2)
    np.testing.assert_array_equal(got, np.median(x, axis=0))
