"""Facts about the machine armocap runs on, in one place."""

from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor
from functools import lru_cache

import numpy as np


@lru_cache(maxsize=1)
def cores() -> int:
    """The CPU cores this process may use: its affinity mask (a container's or a
    ``taskset``'s limit), not the machine's count. Thread pools over frame chunks and
    the batch's process pool are sized by it."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


_WORKER = threading.local()  # set in the threads of worker_pool's pools


def _mark_worker() -> None:
    _WORKER.busy = True


def worker_pool(workers: int | None = None) -> ThreadPoolExecutor:
    """A thread pool (default: one thread a core) whose threads run the splits of
    ``map_rows`` and ``map_blocks`` in themselves: work split over the cores inside work
    already split over them would put more threads than cores on the numbers, and
    pay a pool per call."""
    return ThreadPoolExecutor(max_workers=workers or cores(), initializer=_mark_worker)


def in_worker() -> bool:
    """Whether this thread is one of a worker_pool's (its work is already on a core)."""
    return getattr(_WORKER, "busy", False)


_SHARED: list[ThreadPoolExecutor] = []  # map_rows' and map_blocks' pool, made on first use
_SHARED_LOCK = threading.Lock()


def _shared_pool() -> ThreadPoolExecutor:
    """One pool of worker_pool's kind for the splits, kept for the process: starting a
    pool's threads cost 1-2 ms a call here, and cleaning a take makes hundreds of
    splits. Its tasks never wait on it (splits inside a worker run in the worker)."""
    with _SHARED_LOCK:
        if not _SHARED:
            _SHARED.append(worker_pool())
        return _SHARED[0]


def _forget_shared_pool() -> None:
    _SHARED.clear()  # a forked child has none of its parent's threads: it makes its own


os.register_at_fork(after_in_child=_forget_shared_pool)


def _split(kernel, items: list) -> None:
    """``kernel(item)`` for every item: the first in this thread (counted as a worker
    meanwhile, so its own splits stay in it), the others on the shared pool."""
    from concurrent.futures import wait

    futures = [_shared_pool().submit(kernel, item) for item in items[1:]]
    was = in_worker()
    _WORKER.busy = True
    try:
        kernel(items[0])
    finally:
        _WORKER.busy = was
        wait(futures)  # the others use the same arrays: never leave them running
    for f in futures:
        f.result()


ROWS_PER_TASK = 1 << 15  # rows a thread takes at once: fits the caches, amortises the pool


def map_rows(kernel, inputs: np.ndarray, out: np.ndarray, min_rows: int | None = None) -> np.ndarray:
    """``out[a:b] = kernel(inputs[a:b])`` over chunks of rows, on every core.

    For numpy kernels, which release the GIL in their loops, threads split the work;
    inputs shorter than ``min_rows`` (default: four tasks' worth) run in this thread.
    ``inputs`` and ``out`` share their first axis; returns ``out``.

    >>> import numpy as np
    >>> map_rows(np.sqrt, np.arange(6.0), np.empty(6), min_rows=1).tolist()[:3]
    [0.0, 1.0, 1.4142135623730951]
    """
    n = len(inputs)
    if n < (4 * ROWS_PER_TASK if min_rows is None else min_rows) or cores() == 1 or in_worker():
        out[...] = kernel(inputs)
        return out

    def run(a: int) -> None:
        out[a : a + ROWS_PER_TASK] = kernel(inputs[a : a + ROWS_PER_TASK])

    _split(run, list(range(0, n, ROWS_PER_TASK)))
    return out


def map_blocks(kernel, n: int) -> None:
    """``kernel(block)`` for consecutive slices that split range(n) - one a core - in
    threads: for work whose columns (joints) are independent of each other, done by
    numpy kernels, which release the GIL.

    >>> import numpy as np
    >>> x = np.arange(6.0)
    >>> def double(block): x[block] *= 2
    >>> map_blocks(double, 6); x.tolist()
    [0.0, 2.0, 4.0, 6.0, 8.0, 10.0]
    """
    parts = 1 if in_worker() else max(1, min(cores(), n))
    edges = [round(k * n / parts) for k in range(parts + 1)]
    blocks = [slice(a, b) for a, b in zip(edges[:-1], edges[1:])]
    if parts == 1:
        kernel(blocks[0])
        return
    _split(kernel, blocks)


def rows_on_cores(kernel, width: int | None, *rows: np.ndarray) -> np.ndarray:
    """(n, width) - or (n,) for width None - ``kernel(*rows, out)`` over blocks of the
    (n, ...) ``rows`` on the cores: for compiled row kernels, which release the GIL."""
    out = np.empty((len(rows[0]),) if width is None else (len(rows[0]), width))
    map_blocks(lambda r: kernel(*(x[r] for x in rows), out[r]), len(out))
    return out
