"""Compiled loops: numba when it is installed, plain Python otherwise.

A kernel is a Python function over numpy arrays written as explicit loops, wrapped by
``compiled``: numba compiles it on its first call (cached on disk, so later processes
load it in milliseconds) with the GIL released, so threads can run it side by side.
Without numba the same function runs as Python - right, but slow - so callers whose
inputs are whole takes check ``COMPILED`` and keep a numpy path for that case.

A ``helper`` is a function kernels call (one home for a formula several kernels use):
numba compiles it into each kernel that calls it; without numba it is called as it is.
Keep helpers in the file of the kernels that call them: numba's disk cache of a kernel
checks that kernel's own file only, so a helper edited in another file would leave the
cached kernels stale.
"""

from __future__ import annotations

import functools
import importlib
import importlib.util
import os
import threading
import time
import types

from .progress import stage

# whether numba is there to compile the kernels (looked up, not imported: importing it
# costs 0.3 s, paid only by the first kernel a process calls)
COMPILED = importlib.util.find_spec("numba") is not None
PREPARING = "preparing compiled kernels (compiled once after an install, then loaded from a cache)"
_MAKING = threading.Lock()  # threads that call a kernel first at once make it once
# the thread compiling the kernels in the background (compile_in_background), or None:
# while it works, every other thread runs every kernel as Python rather than wait for it
_COMPILER: int | None = None
# whether a kernel has been compiled or loaded in this process (numba imported, its
# registries and a cache read): from then on a kernel costs a call, not a load
_LOADED = False
# rows of work from which one call repays loading numba into a process that has none of
# it yet: numba's import and its registries cost about 1 s (0.5 s of it the scipy.linalg
# numba imports), more than numpy's steps cost over fewer rows. The sample take's 480
# frames of 30 joints (14,400 rows a call) convert in 0.07 s of CPU by numpy against
# 0.04 s compiled, plus the load (docs/speed.md, fixed cost of a process).
LOAD_MIN_ROWS = 1 << 18


def worth(rows: int, min_rows: int = 1) -> bool:
    """Whether a call over ``rows`` rows (the kernel's unit of work: a quaternion, a
    matrix, a frame's joint) runs its compiled kernel rather than the numpy steps: numba
    is there and the rows are at least ``min_rows`` (what repays a call); and while this
    process has loaded no kernel, at least ``LOAD_MIN_ROWS`` (what repays the load).
    Both paths give the same results (tests/test_frame_kernels.py), so which one a call
    takes changes its speed only."""
    return COMPILED and rows >= (min_rows if _LOADED else max(min_rows, LOAD_MIN_ROWS))


def load() -> None:
    """Load numba now and count the kernels as loaded, so that ``worth`` picks them from
    their callers' own thresholds on (tests comparing them with the numpy steps on
    inputs smaller than ``LOAD_MIN_ROWS``)."""
    if COMPILED:
        import numba  # noqa: F401  (what the first kernel would load)

        _mark_loaded()


def _mark_loaded() -> None:
    global _LOADED
    _LOADED = True


class compiled:
    """A kernel: the Python function, compiled by numba on its first call (cached on
    disk), or run as it is without numba. ``py_func`` is the Python function."""

    def __init__(self, f):
        self.py_func = f
        self.numpy_func = None  # the same steps as numpy calls, where a kernel has them (``numpy_path``)
        self._run = None
        functools.update_wrapper(self, f)

    def numpy_path(self, g):
        """Decorator: ``g`` does what the kernel does with numpy calls (the same results
        within rounding); it stands in while compile_in_background works, much faster
        than the loops as Python."""
        self.numpy_func = g
        return g

    def __call__(self, *args):
        if _COMPILER is not None and _COMPILER != threading.get_ident():
            # the same results, slower, until the compiler thread is done
            return (self.numpy_func or self.py_func)(*args)
        run = self._run
        if run is None:
            # made once, under a lock: threads whose first calls met (the detection's tests
            # side by side) each compiled it, taking 6 and 14 s instead of 1
            with _MAKING:
                if self._run is None:
                    if COMPILED:
                        # said on the terminal: numba's import takes 0.5 s, a kernel's cache
                        # load milliseconds, its compiling (the first run after an install) seconds
                        with stage(PREPARING, any_thread=True):
                            from numba import njit

                            run = njit(cache=True, nogil=True)(_with_helpers(self.py_func))
                            result = run(*args)  # compiled, or loaded from the cache, here
                        _mark_loaded()
                    else:
                        run = self.py_func
                        result = run(*args)
                    self._run = run
                    return result
                run = self._run
        return run(*args)


class helper:
    """A function kernels call: compiled by numba into the kernels that call it (see
    ``_with_helpers``), or called as it is without numba."""

    def __init__(self, f):
        self.py_func = f
        self._jitted = None
        functools.update_wrapper(self, f)

    def __call__(self, *args):
        return self.py_func(*args)

    def jitted(self):
        """numba's version (made by a kernel's first call, under the kernels' lock)."""
        if self._jitted is None:
            from numba import njit

            # inlined by numba: a fused kernel ran 1.7x as fast as with calls
            self._jitted = njit(nogil=True, inline="always")(_with_helpers(self.py_func))
        return self._jitted


def _with_helpers(f):
    """``f`` seeing numba's versions of the helpers it calls: a copy of the function
    with its own globals (the module keeps the Python helpers, which Python callers and
    the kernels run without numba use)."""
    found = {name: g for name in f.__code__.co_names if isinstance(g := f.__globals__.get(name), helper)}
    if not found:
        return f
    own = dict(f.__globals__)
    own.update({name: h.jitted() for name, h in found.items()})
    g = types.FunctionType(f.__code__, own, f.__name__, f.__defaults__, f.__closure__)
    g.__qualname__, g.__module__ = f.__qualname__, f.__module__
    return g


def compile_in_background(warm_up, done=None) -> threading.Thread:
    """Run ``warm_up`` (a function calling the kernels to compile, or load from numba's
    cache) in a thread of its own, and meanwhile run every kernel as Python (or its numpy
    path) in the other threads (the same results: tests/test_frame_kernels.py), so that a server answers at
    once and becomes fast when the compiling is done (tens of seconds on an empty cache);
    then ``done(seconds)``. Returns the thread (started; a daemon)."""

    started = threading.Event()

    def work() -> None:
        global _COMPILER
        _COMPILER = threading.get_ident()
        started.set()
        t0 = time.perf_counter()
        try:
            warm_up()
        finally:
            _COMPILER = None
        if done is not None:
            done(time.perf_counter() - t0)

    thread = threading.Thread(target=work, name="armocap kernels", daemon=True)
    thread.start()
    started.wait()  # from here on, the other threads run the kernels as Python until it is done
    return thread


def compile_in_process(module: str) -> bool:
    """Compile ``module``'s kernels (its ``warm_up()``) in a Python process of its own,
    which leaves them in numba's disk cache for this process to load in milliseconds:
    numba's compiler holds the GIL, and compiling in a thread of this process slowed
    everything else it ran tenfold. Waits for it (call from a background thread);
    True when it succeeded. The child ends itself if this process dies first."""
    import subprocess
    import sys

    code = f"import armocap.compiled as c; c._child({module!r}, {os.getpid()})"
    done = subprocess.run([sys.executable, "-c", code], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return done.returncode == 0


def _child(module: str, parent: int) -> None:
    """compile_in_process' child: ``module.warm_up()``, watched by a thread that ends the
    process as soon as ``parent`` is gone (a kill -9 of a server leaves no compiler behind)."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.2)
        os._exit(1)

    threading.Thread(target=watch, daemon=True).start()
    importlib.import_module(module).warm_up()
