"""Compiled loops: numba when it is installed, plain Python otherwise.

A kernel is a Python function over numpy arrays written as explicit loops, wrapped by
``compiled``: numba compiles it on its first call (cached on disk, so later processes
load it in milliseconds) with the GIL released, so threads can run it side by side.
Without numba the same function runs as Python - right, but slow - so callers whose
inputs are whole takes check ``COMPILED`` and keep a numpy path for that case.
"""

from __future__ import annotations

import functools
import importlib.util
import threading

# whether numba is there to compile the kernels (looked up, not imported: importing it
# costs 0.3 s, paid only by the first kernel a process calls)
COMPILED = importlib.util.find_spec("numba") is not None
_MAKING = threading.Lock()  # threads that call a kernel first at once make it once


class compiled:
    """A kernel: the Python function, compiled by numba on its first call (cached on
    disk), or run as it is without numba. ``py_func`` is the Python function."""

    def __init__(self, f):
        self.py_func = f
        self._run = None
        functools.update_wrapper(self, f)

    def __call__(self, *args):
        run = self._run
        if run is None:
            # made once, under a lock: threads whose first calls met (the detection's tests
            # side by side) each compiled it, taking 6 and 14 s instead of 1
            with _MAKING:
                if self._run is None:
                    if COMPILED:
                        from numba import njit

                        run = njit(cache=True, nogil=True)(self.py_func)
                    else:
                        run = self.py_func
                    result = run(*args)  # compiled, or loaded from the cache, here
                    self._run = run
                    return result
                run = self._run
        return run(*args)
